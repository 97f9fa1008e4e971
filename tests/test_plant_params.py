"""Plant parameter validation, the flat ROS 2 mapping, and config/plant.yaml == defaults."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from gimbal_control.params import load_controller_params
from gimbal_plant.params import ParameterError, PlantParams, load_plant_params
from gimbal_sensors.params import load_gyro_params

CONFIG = Path(__file__).resolve().parents[1] / "src" / "gimbal_plant" / "config" / "plant.yaml"


def test_config_file_equals_defaults() -> None:
    assert load_plant_params(CONFIG) == PlantParams()
    assert load_plant_params(CONFIG).to_flat() == PlantParams().to_flat()


def test_flat_round_trip_and_types() -> None:
    flat = PlantParams().to_flat()
    for name, value in flat.items():
        assert isinstance(value, float | int | bool | str | list), name
        if isinstance(value, list):
            assert all(isinstance(v, float) for v in value), name
    assert PlantParams.from_flat(flat) == PlantParams()
    assert PlantParams.from_dict(PlantParams().to_dict()) == PlantParams()
    assert PlantParams.from_flat({}) == PlantParams()


def test_defaults_reproduce_j_star() -> None:
    a, b = PlantParams().body_inertias()
    assert a[1, 1] == pytest.approx(0.0115, abs=1e-15)  # A_e + J_m
    assert b[2, 2] + a[2, 2] == pytest.approx(0.0115, abs=1e-15)  # J_eq(0) (A.6)
    assert a[0, 1] != 0 and a[0, 2] != 0 and b[0, 1] != 0 and b[0, 2] != 0 and b[1, 2] != 0
    assert a[1, 2] == 0.0


BAD = [
    ({"inner.inertia": [0.006, 0.0098, 0.006, 0.0, 0.0, 0.1]}, "inner.inertia", "positive definite"),
    ({"inner.inertia": [0.001, 0.0098, 0.001, 0, 0, 0]}, "inner.inertia", "triangle"),
    ({"outer.inertia": [0.004, 0.0, 0.0, 0.0, 0.004, 0.0, 0.0, 0.001, 0.004]}, "outer.inertia", "symmetric"),
    ({"outer.inertia": [0.004, 0.003]}, "outer.inertia", "list of 6"),
    ({"inner.inertia": [0.006, "x", 0.006, 0, 0, 0]}, "inner.inertia[1]", "number"),
    ({"motor.azimuth.resistance": 0.0}, "motor.azimuth.resistance", "> 0"),
    ({"motor.elevation.inductance": -1e-3}, "motor.elevation.inductance", "> 0"),
    ({"motor.azimuth.torque_constant": 0.0}, "motor.azimuth.torque_constant", "> 0"),
    ({"motor.elevation.back_emf_constant": 0.0}, "motor.elevation.back_emf_constant", "> 0"),
    ({"motor.azimuth.voltage_limit": float("inf")}, "motor.azimuth.voltage_limit", "finite"),
    ({"motor.azimuth.resistance": float("nan")}, "motor.azimuth.resistance", "finite"),
    ({"inner.mass": -1.0}, "inner.mass", ">= 0"),
    ({"outer.cg_offset": "0.00076"}, "outer.cg_offset", "number"),
    ({"outer.cg_angle": 45.0}, "outer.cg_angle", "degrees"),
    ({"initial.elevation": True}, "initial.elevation", "number"),
    ({"integrator.substeps": 0}, "integrator.substeps", "integer >= 1"),
    ({"integrator.substeps": 1.5}, "integrator.substeps", "integer >= 1"),
    ({"motor.azimuth.resistence": 4.5}, "motor.azimuth.resistence", "unknown parameter"),
    # rotor inertia makes the combined body tensor unphysical (A_e + J_m > A_r + A_d)
    ({"motor.elevation.rotor_inertia": 0.01}, "inner.inertia", "triangle"),
]


@pytest.mark.parametrize(("override", "field", "rule"), BAD)
def test_refused_with_field_and_rule(override: dict, field: str, rule: str) -> None:
    with pytest.raises(ParameterError) as info:
        PlantParams.from_flat(override, source="test.yaml")
    err = info.value
    assert err.field.startswith(field), err
    assert rule in err.rule, err
    assert str(err).startswith("test.yaml: " + field)
    assert isinstance(err, ValueError)


# an earlier plant that the cases below change (as a study's run changes the one before it)
EARLIER = {"inner.cg_offset": 0.0007, "motor.elevation.resistance": 4.7, "initial.elevation_rate": 0.1}


@pytest.mark.parametrize(("override", "field", "rule"), BAD)
def test_with_flat_refuses_what_from_flat_refuses(override: dict, field: str, rule: str) -> None:
    """Changing an earlier object's names (only their sections built again) refuses exactly what
    building the whole from its merged names refuses, with the same message."""
    earlier = PlantParams.from_flat(EARLIER)
    with pytest.raises(ParameterError) as whole:
        PlantParams.from_flat({**EARLIER, **override}, source="test.yaml")
    with pytest.raises(ParameterError) as changed:
        earlier.with_flat(override, source="test.yaml")
    assert str(changed.value) == str(whole.value)
    assert (changed.value.field, changed.value.rule) == (whole.value.field, whole.value.rule)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"inner.cg_offset": 0.0009},
        {"inner.inertia": [0.0062, 0.0104, 0.0062, 2.0e-4, 1.0e-4, 0.0], "motor.azimuth.resistance": 4.4},
        {"initial.elevation": 0.2, "limits.elevation.travel": 1.0, "integrator.substeps": 2},
        {"motor.elevation.resistance": 4.5, "structure.elevation.frequency": 80.0},
        # two refusals: the first section in field order is the one reported, either way
        {"motor.elevation.resistance": -1.0, "inner.mass": -1.0},
        {"initial.elevation": 1.5, "limits.elevation.travel": 1.0},
    ],
)
def test_with_flat_equals_from_flat(changes: dict) -> None:
    earlier = PlantParams.from_flat(EARLIER)
    try:
        whole = PlantParams.from_flat({**EARLIER, **changes}, source="s")
    except ParameterError as exc:
        with pytest.raises(ParameterError, match="^" + re.escape(str(exc)) + "$"):
            earlier.with_flat(changes, source="s")
        return
    changed = earlier.with_flat(changes, source="s")
    assert changed == whole and changed.to_flat() == whole.to_flat()
    assert (changed is earlier) == (not changes)


def test_yaml_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant_node:\n  ros__parameters:\n    motor:\n      azimuth:\n        resistance: -1.0\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml: motor\.azimuth\.resistance: must be > 0"):
        load_plant_params(bad)
    ok = tmp_path / "ok.yaml"
    ok.write_text("plant_node:\n  ros__parameters:\n    integrator: {substeps: 2}\n")
    assert load_plant_params(ok).integrator.substeps == 2


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("plant_node:\n  parameters: {}\n", "ros__parameters"),
        ("natural_frequency: 50\n", "ros__parameters"),
        ("a: [1, 2\n", "not valid YAML"),
        (None, "cannot read"),
    ],
)
@pytest.mark.parametrize("load", [load_plant_params, load_gyro_params, load_controller_params])
def test_every_core_package_refuses_an_unusable_file(tmp_path: Path, load, text, expect) -> None:
    path = tmp_path / "bad.yaml"
    if text is not None:  # None: the file is missing
        path.write_text(text)
    with pytest.raises(ParameterError, match=expect):
        load(path)


def test_one_parameter_error_and_one_file_reader_for_every_core_package(tmp_path: Path) -> None:
    """Plant, sensor and controller parameters refuse with the same error type and read files the
    same way (gimbal_common.params): an empty file is the defaults for the plant."""
    from gimbal_control.params import ParameterError as ControlError
    from gimbal_sensors.params import ParameterError as SensorError

    assert ParameterError is SensorError is ControlError
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert load_plant_params(empty) == PlantParams()
    two = tmp_path / "two.yaml"
    two.write_text("a:\n  ros__parameters: {}\nb:\n  ros__parameters: {}\n")
    with pytest.raises(ParameterError, match=r"two\.yaml: <file>: must have exactly one"):
        load_plant_params(two)
