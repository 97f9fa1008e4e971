"""CLI conventions (issue 13): --version, a help text for every option of every verb, and a verb's
--help that does not import the heavy modules (matplotlib, rclpy)."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from gimbal_ws import cli


def _parsers(parser: argparse.ArgumentParser, name: str = "gimbal-ws"):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for verb, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {verb}")


def test_every_option_has_help() -> None:
    missing = [
        f"{name} {'/'.join(a.option_strings) or a.dest}"
        for name, parser in _parsers(cli.build_parser())
        for a in parser._actions
        if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)) and not a.help
    ]
    assert not missing, f"options without help: {missing}"


def test_version() -> None:
    out = subprocess.run([sys.executable, "-m", "gimbal_ws.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("gimbal-ws ")


@pytest.mark.parametrize("verb", ["topic", "node", "param", "record", "up", "daemon"])
def test_help_of_a_live_verb_imports_neither_rclpy_nor_matplotlib(verb: str) -> None:
    code = (
        "import sys; from gimbal_ws import cli\n"
        f"try:\n    cli.main([{verb!r}, '--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('rclpy', 'matplotlib', 'numpy') if m in sys.modules]\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "HEAVY []" in out.stdout, out.stdout + out.stderr
