"""Errors that a worker process sends back (pickled) arrive as themselves: a run refused in an
engine worker of `run --jobs 2` reports its ParameterError, not a pool whose worker "terminated
abruptly" (unpickling an exception whose __init__ takes a field and a rule raised in the parent)."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest
from gimbal_common.params import ParameterError

from gimbal_ws.cli import main
from gimbal_ws.scenario.overrides import OverrideError
from gimbal_ws.scenario.strict import FieldError
from gimbal_ws.scenario.yamlsrc import YamlSourceError

REPO = Path(__file__).resolve().parents[1]


def _fields_error() -> FieldError:
    first = FieldError("s.yaml", 3, "plant.mass", "a mass, e.g. 0.2 kg")
    first.errors.append(FieldError("s.yaml", None, "duration", "a time"))
    return first


@pytest.mark.parametrize(
    "make",
    [
        lambda: ParameterError("motor.resistance", "must be > 0", source="plant.yaml"),
        lambda: ParameterError("motor.resistance", "must be > 0").within("plant"),
        lambda: YamlSourceError(7, "duplicate key 'a'", ("base", "a")),
        lambda: OverrideError(("plant", "x"), "unknown plant parameter 'x'"),
        _fields_error,
    ],
)
def test_an_error_pickles_to_itself(make) -> None:
    exc = make()
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc)
    assert str(back) == str(exc) and back.args == exc.args
    state = {k: v for k, v in vars(exc).items() if k != "errors"}
    assert {k: v for k, v in vars(back).items() if k != "errors"} == state
    if isinstance(exc, FieldError):  # the list of every mistake holds the error itself first
        assert back.errors[0] is back and [str(e) for e in back.errors] == [str(e) for e in exc.errors]


def test_a_run_refused_in_a_worker_process_reports_its_error(tmp_path, capsys) -> None:
    # a structural mode too fast for the substep: refused as each run builds its plant
    args = ["run", str(REPO / "scenarios" / "tracking_a2.yaml"), "--engine", "core", "--no-progress"]
    args += ["--loop", "both", "--jobs", "2", "--out", str(tmp_path / "out")]
    args += ["--set", "plant.structure.elevation.frequency=60 Hz", "--set", 'duration="0.05 s"']
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "BrokenProcessPool" not in out
    assert out.count("FAILED: ParameterError: structure.elevation: two-inertia plant") == 2
    assert "set integrator.substeps >= 2" in out
