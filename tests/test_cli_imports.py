"""``gimbal-ws --help`` and every verb's ``--help`` parse without importing the heavy stack: the
argument definitions import only the standard library and gimbal_common.names (plain constants: the
channel and loop names their choices list), the verb's module imports the rest when it runs, so the
CLI answers in a fraction of a second."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("numpy", "matplotlib", "rclpy", "mcap", "yaml", "pydantic", "pandas", "scipy", "numba")
HEAVY += ("gimbal_plant", "gimbal_common", "gimbal_control", "gimbal_sensors")
PLAIN = ("gimbal_common", "gimbal_common.names")  # no imports of their own


def test_building_the_parser_imports_nothing_heavy() -> None:
    code = (
        "import sys\n"
        "from gimbal_ws.cli import VERBS, build_parser\n"
        "parser = build_parser()\n"
        "for verb in VERBS:\n"
        "    try:\n"
        "        parser.parse_args([verb, '--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r} and m not in {PLAIN!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout[-500:]


NO_ROS_COMMANDS = {
    # an in-process engine run: the venv's ros_wheels_bootstrapper need not re-execute Python for it
    "run": [
        "run",
        "scenarios/test1_S1.yaml",
        "--engine",
        "core",
        "--no-progress",
        "--loop",
        "cascade",
        "--set",
        'duration="0.05 s"',
        "--out",
        "{tmp}/run",
    ],
    "validate": ["validate", "scenarios/test1_S1.yaml", "scenarios/vehicle_replay.yaml"],
    "paper": [
        "paper",
        "--engine",
        "core",
        "--only",
        "test1_S1,tracking_a1",
        "--duration",
        "0.05",
        "--no-progress",
    ],
    "inspect": ["inspect", "{bag}", "--json"],
    "export": ["export", "{bag}", "--csv", "{tmp}/csv"],
    "plot": ["plot", "{bag}", "-o", "{tmp}/plot.png"],
    "allan": ["allan", "{bag}", "--out", "{tmp}/allan"],
    "analyze": ["analyze", "--out", "{tmp}/analysis"],
}


@pytest.fixture(scope="module")
def engine_bag(tmp_path_factory) -> Path:
    """A short engine run's recording (for the verbs that read one)."""
    from gimbal_ws.cli import main

    out = tmp_path_factory.mktemp("bag")
    root = Path(__file__).resolve().parent.parent
    args = ["run", str(root / "scenarios/test1_S1.yaml"), "--engine", "core", "--loop", "cascade"]
    assert main([*args, "--set", 'duration="0.2 s"', "--no-progress", "--out", str(out)]) == 0
    return next(out.glob("*/*.mcap"))


@pytest.mark.parametrize("verb", sorted(NO_ROS_COMMANDS))
def test_the_verbs_that_pass_over_the_ros_libraries_import_none(verb, engine_bag, tmp_path) -> None:
    """``run --engine core``, ``paper --engine core`` and every verb of ``ros_libraries.NO_ROS_VERBS``
    load no ROS library (gimbal_ws.live.ros_libraries: the bootstrapper passes over them)."""
    from gimbal_ws.live.ros_libraries import NO_ROS_VERBS

    assert set(NO_ROS_VERBS) <= set(NO_ROS_COMMANDS)
    words = [w.format(bag=engine_bag, tmp=tmp_path) for w in NO_ROS_COMMANDS[verb]]
    if verb == "paper":
        words = [*words, "--out", str(tmp_path / "paper")]
    code = (
        "import sys\n"
        "from gimbal_ws.cli import main\n"
        f"rc = main({words!r})\n"
        "ros = ('rclpy', 'rosidl_parser', 'rpyutils')\n"
        "print(rc, sorted(m for m in sys.modules if m.split('.')[0] in ros))\n"
    )
    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root)
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout[-800:] + out.stderr[-800:]
