"""Errors that a worker process sends back (pickled) arrive as themselves: a ParameterError raised
in an engine worker of `run --jobs 2` is reported as itself, not as a pool whose worker "terminated
abruptly" (unpickling an exception whose __init__ takes a field and a rule raised in the parent)."""

from __future__ import annotations

import pickle

import pytest
from gimbal_common.params import ParameterError

from gimbal_ws.scenario.overrides import OverrideError
from gimbal_ws.scenario.strict import FieldError
from gimbal_ws.scenario.yamlsrc import YamlSourceError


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


def test_a_parameter_error_raised_in_a_run_worker_arrives_as_itself() -> None:
    """Raised in a worker of the pool `run --jobs N` runs its engine runs in (the same start and
    initializer), it comes back as the ParameterError it was, not as a broken pool."""
    from concurrent.futures import ProcessPoolExecutor

    from gimbal_plant.params import PlantParams

    from gimbal_ws.batch.runs import worker_init

    with ProcessPoolExecutor(max_workers=1, initializer=worker_init) as pool:
        future = pool.submit(PlantParams.from_flat, {"motor.azimuth.resistance": -1.0}, "plant.yaml")
        with pytest.raises(ParameterError) as info:
            future.result(timeout=120)
    assert str(info.value) == "plant.yaml: motor.azimuth.resistance: must be > 0, got -1.0"
