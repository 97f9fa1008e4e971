"""A node given a parameter it does not declare, or a params file that is missing, malformed or has
nothing for it, stops before it starts: one line on stderr naming the problem, exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gimbal_ws.graph.isolation import isolated_env

VENV_BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.ros


def _run(node: str, *ros_args: str, ros_domain: int) -> tuple[int, list[str]]:
    proc = subprocess.run(
        [str(VENV_BIN / node), "--ros-args", *ros_args],
        env=isolated_env(ros_domain), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    return proc.returncode, proc.stderr.strip().splitlines()


def test_misspelled_parameter_names_the_closest_declared_one(ros_domain):
    code, err = _run("controller_node", "-p", "structur:=traditional", ros_domain=ros_domain)
    assert code == 2 and len(err) == 1, err
    assert "unknown parameter 'structur'" in err[0] and "did you mean structure?" in err[0]


def test_wrong_key_in_a_params_file(ros_domain, tmp_path):
    f = tmp_path / "gyro.yaml"
    f.write_text("/**:\n  ros__parameters:\n    sample_rate: 500.0\n    bias_instabilty_dps: 0.1\n")
    code, err = _run("gyro_node", "--params-file", str(f), ros_domain=ros_domain)
    assert code == 2 and len(err) == 1, err
    assert "unknown parameter 'bias_instabilty_dps'" in err[0]


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        (None, "no such file"),
        ("a: [\n", "not valid YAML"),
        ("just a string\n", "expected a ROS 2 parameter file"),
        ("/gyrox:\n  ros__parameters:\n    seed: 1\n", "nothing for node /gyro or /**"),
    ],
    ids=["missing", "not-yaml", "not-a-params-file", "other-node"],
)
def test_unusable_params_file_is_one_line(ros_domain, tmp_path, text, expect):
    f = tmp_path / "p.yaml"
    if text is not None:
        f.write_text(text)
    code, err = _run("gyro_node", "--params-file", str(f), ros_domain=ros_domain)
    assert code == 2, err
    assert len(err) == 1 and expect in err[0] and str(f) in err[0], err


def test_shipped_params_files_are_accepted(ros_domain):
    # Every parameter of plant.yaml + plant_node.yaml is declared: no false alarm (the node then
    # runs; a bad 'mode' stops it right after the check with the usual one line).
    cfg = REPO / "src" / "gimbal_plant" / "config"
    code, err = _run(
        "plant_node", "--params-file", str(cfg / "plant.yaml"), "--params-file", str(cfg / "plant_node.yaml"),
        "-p", "mode:=nonsense", ros_domain=ros_domain,
    )  # fmt: skip
    assert code == 2 and len(err) == 1 and "parameter mode must be" in err[0], err


@pytest.mark.parametrize(
    ("node", "given", "expect"),
    [
        (
            "controller_node",
            "gyro_timeout_periods:=-1",
            "parameter gyro_timeout_periods must be an integer >= 0",
        ),
        ("gyro_node", "rate_timeout_periods:=2.5", "parameter rate_timeout_periods must be an integer >= 0"),
        ("base_motion_node", "lookahead_steps:=0", "parameter lookahead_steps must be an integer >= 1"),
        ("gyro_node", "sample_rate:=0.0", "parameter sample_rate must be a finite rate > 0 Hz"),
        ("controller_node", "executor:=fast", "parameter executor must be 'events' or 'single_threaded'"),
        ("controller_node", "max_input_rate:=-1.0", "parameter max_input_rate must be a limit > 0 rad/s"),
        ("gyro_node", "seed:=-3", "parameter seed must be an integer >= 0"),
        ("plant_node", "voltage_joints:=[roll]", "parameter voltage_joints must be a list of joints"),
        ("plant_node", "mode:=7", "parameter mode must be 'realtime' or 'lockstep', got 7"),
    ],
)
def test_a_runtime_parameter_out_of_range_is_one_line(ros_domain, node, given, expect):
    # One declaration and one range check per runtime parameter, whichever node has it; a value
    # of the wrong type gets the same line as one out of range.
    code, err = _run(node, "-p", given, ros_domain=ros_domain)
    assert code == 2 and len(err) == 1 and expect in err[0], err


STIFF_STOP = "limits.elevation.stop_stiffness:=100000.0"


@pytest.mark.parametrize(
    ("node", "given", "expect"),
    [
        # a stop too stiff for the control period stops the plant
        (
            "plant_node",
            (STIFF_STOP, "control_rate:=200.0"),
            ("limits.elevation: stop too stiff", "integrator.substeps >="),
        ),
        # control_rate:=200 (an integer) runs at 200 Hz: the refusal names its period
        ("plant_node", (STIFF_STOP, "control_rate:=200"), ("stop too stiff for the substep 0.005 s",)),
        # a loop filter the control rate cannot run stops the controller
        (
            "controller_node",
            ("elevation.notch.enabled:=true", "elevation.notch.frequency_hz:=600.0"),
            ("notch", "Nyquist"),
        ),
    ],
)
def test_settings_the_control_period_cannot_run_stop_the_node_with_one_line(ros_domain, node, given, expect):
    code, err = _run(node, *(a for g in given for a in ("-p", g)), ros_domain=ros_domain)
    assert code == 2 and len(err) == 1, err
    assert all(e in err[0] for e in expect), err


@pytest.mark.parametrize(
    ("node", "given", "expect"),
    [
        ("gyro_node", "delay_samples.e:=-1", "delay_samples.e: must be >= 0, got -1"),
        (
            "plant_node",
            "motor.elevation.voltage_delay_samples:=1.5",
            "motor.elevation.voltage_delay_samples: must be an int, got 1.5",
        ),
        (
            "controller_node",
            "pickoff_delay_samples.azimuth:=-2",
            "pickoff_delay_samples.azimuth: must be >= 0",
        ),
    ],
)
def test_a_bad_transport_delay_stops_its_node_with_one_line(ros_domain, node, given, expect):
    # a delay is a whole number of samples >= 0, held by the node whose model has it
    code, err = _run(node, "-p", given, ros_domain=ros_domain)
    assert code == 2 and len(err) == 1 and expect in err[0], err
