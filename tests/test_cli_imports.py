"""``gimbal-ws --help`` and every verb's ``--help`` parse without importing the heavy stack: the
argument definitions import only the standard library (the verb's module imports the rest when it
runs), so the CLI answers in a fraction of a second."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "matplotlib", "rclpy", "mcap", "yaml", "pydantic", "pandas", "scipy", "numba")
HEAVY += ("gimbal_plant", "gimbal_common", "gimbal_control", "gimbal_sensors")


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
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout[-500:]
