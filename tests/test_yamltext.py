"""The YAML of the files people write: floats in exponent form (``1e-3``, ``2.5e3``) are numbers, as
in YAML 1.2 and in ROS 2's parameter-file parser; everything PyYAML's safe loader reads otherwise
is read the same; what is written reads back as it was, here and in ROS 2."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gimbal_common import yamltext

EXPONENT_FORMS = {
    "1e-3": 1e-3,
    "2.5e3": 2500.0,
    "1E6": 1e6,
    "-1e9": -1e9,
    "+.5e2": 50.0,
    "1.e3": 1000.0,
    "1_000e-3": 1.0,
}
# forms YAML 1.1 already reads (as numbers, dates, text, ...): read the same
OTHER_FORMS = [
    "1.0e-05", "1.5", "-2.", "1", "0x10", "0o17", "017", "1_000", ".inf", "-.inf", ".nan", "12:30",
    "2025-01-01", "true", "no", "~", "abc", "1e", "e5", "1e3.5", "1e-3 s", "'1e-3'", '"2.5e3"',
    "20 s", "[1.5, x]", "{a: 1}",
]  # fmt: skip


@pytest.mark.parametrize("text", EXPONENT_FORMS)
def test_an_exponent_form_is_a_float(text: str) -> None:
    assert isinstance(yaml.safe_load(text), str)  # what PyYAML alone makes of it
    value = yamltext.load(text)
    assert isinstance(value, float) and value == EXPONENT_FORMS[text]


@pytest.mark.parametrize("text", OTHER_FORMS)
def test_every_other_form_reads_as_pyyaml_reads_it(text: str) -> None:
    want, got = yaml.safe_load(text), yamltext.load(text)
    if isinstance(want, float) and math.isnan(want):
        assert math.isnan(got)
    else:
        assert got == want and type(got) is type(want)


def test_text_that_would_read_as_a_number_is_written_quoted_and_reads_back_as_text() -> None:
    data = {"a": "1e9", "b": "2.5e3", "c": "1.5", "d": "x", "e": 1e-5, "f": 1e20, "g": [0.001, "1E6"]}
    text = yamltext.dump(data, sort_keys=False)
    assert "a: '1e9'" in text and "b: '2.5e3'" in text
    assert yamltext.load(text) == data


def test_a_scenario_takes_an_exponent_form_in_its_file_and_on_the_command_line(tmp_path: Path) -> None:
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario
    from gimbal_ws.scenario.settings import parse_assignment

    repo = Path(__file__).resolve().parents[1]
    text = (repo / "scenarios" / "test2_a1.yaml").read_text()
    assert "inner.cg_offset: 0.00076" in text
    path = tmp_path / "s.yaml"
    path.write_text(text.replace("inner.cg_offset: 0.00076", "inner.cg_offset: 7.6e-4"))
    setting = parse_assignment("plant.motor.elevation.rotor_inertia=2e-5")
    assert setting.value == 2e-5
    scenario = load_scenario(path, settings=[setting])
    plant = scenario.overrides["plant"]
    assert plant["inner.cg_offset"] == 7.6e-4 and plant["motor.elevation.rotor_inertia"] == 2e-5
    plant_params, _, _ = from_scenario(scenario, "cascade").core_objects()  # the run's parameters
    assert plant_params.inner.cg_offset == 7.6e-4
    assert plant_params.motor_elevation.rotor_inertia == 2e-5


def test_ros_reads_a_written_parameter_file_as_it_was_written(tmp_path: Path, ros_domain: int) -> None:
    """A parameter file from ``yamltext.dump``, given to a node with ``--params-file``: rcl's own
    parser (not Python's YAML) makes the parameters; each has the type and value written, and a
    hand-written exponent form is a double there as here."""
    path = tmp_path / "p.yaml"
    params = {"gain": 2.5e3, "text": "1e9", "small": 1e-5}
    path.write_text(yamltext.dump({"/probe": {"ros__parameters": params}}) + "    by_hand: 1e-3\n")
    code = (
        "import sys, rclpy\n"
        "from rclpy.node import Node\n"
        "ctx = rclpy.Context(); rclpy.init(args=sys.argv, context=ctx)\n"
        "n = Node('probe', context=ctx, automatically_declare_parameters_from_overrides=True)\n"
        "for p in sorted(n.get_parameters(['gain', 'text', 'small', 'by_hand']), key=lambda p: p.name):\n"
        "    print(p.name, p.type_.name, repr(p.value))\n"
        "n.destroy_node(); rclpy.shutdown(context=ctx)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, "--ros-args", "--params-file", str(path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    got = dict(line.split(" ", 1) for line in out.stdout.splitlines())
    assert got == {
        "by_hand": "DOUBLE 0.001",
        "gain": "DOUBLE 2500.0",
        "small": "DOUBLE 1e-05",
        "text": "STRING '1e9'",
    }
    assert yamltext.load(path.read_text())["/probe"]["ros__parameters"] == {**params, "by_hand": 1e-3}
