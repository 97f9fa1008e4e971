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


def test_an_in_process_engine_run_imports_no_ros_library(tmp_path) -> None:
    """``run --engine core`` loads no ROS library, so the venv's ros_wheels_bootstrapper need not
    re-execute Python for it (gimbal_ws.live.ros_libraries)."""
    code = (
        "import sys\n"
        "from gimbal_ws.cli import main\n"
        "rc = main(['run', 'scenarios/test1_S1.yaml', '--engine', 'core', '--no-progress',"
        f" '--loop', 'cascade', '--set', 'duration=\"0.05 s\"', '--out', {str(tmp_path / 'run')!r}])\n"
        "ros = ('rclpy', 'rosidl_parser', 'rpyutils')\n"
        "print(rc, sorted(m for m in sys.modules if m.split('.')[0] in ros))\n"
    )
    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root)
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout[-800:] + out.stderr[-800:]


@pytest.mark.parametrize(
    "words",
    [
        ["validate", "scenarios/test1_S1.yaml", "scenarios/vehicle_replay.yaml"],
        [
            "paper",
            "--engine",
            "core",
            "--only",
            "test1_S1,tracking_a1",
            "--duration",
            "0.05",
            "--no-progress",
        ],
    ],
    ids=["validate", "paper"],
)
def test_validate_and_an_engine_paper_import_no_ros_library(words, tmp_path) -> None:
    """``validate`` and ``paper --engine core`` load no ROS library either (the bootstrapper passes
    over them too)."""
    if words[0] == "paper":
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
