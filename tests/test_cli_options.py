"""CLI option values are checked: a bad one is one error line and exit 2, before anything runs."""

from __future__ import annotations

import pytest

from gimbal_ws.cli import main

REPO_SCENARIO = "scenarios/test1_S1.yaml"


@pytest.mark.parametrize(
    "argv",
    [
        ["run", REPO_SCENARIO, "--timeout", "-1"],
        ["run", REPO_SCENARIO, "--timeout", "0"],
        ["run", REPO_SCENARIO, "--timeout", "nan"],
        ["run", REPO_SCENARIO, "--jobs", "0"],
        ["run", REPO_SCENARIO, "--jobs", "two"],
        ["paper", "--jobs", "-3"],
        ["paper", "--timeout", "inf"],
        ["paper", "--duration", "-2"],
        ["param", "get", "controller", "x", "--timeout", "-5"],
    ],
)
def test_bad_option_value_is_one_line_and_exit_2(argv, capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "error: argument --" in err[-1] and "expected" in err[-1], err
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "runs").exists()
