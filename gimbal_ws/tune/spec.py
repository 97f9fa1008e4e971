"""Tune files (version 1): the scenario(s) to tune on, the parameters to search with their ranges,
the objective and the constraints; validated like scenarios and studies (file:line: field:
expected). Format: docs/tuning.md. Parameter keys are the scenario settings' parameter keys
(gimbal_ws.scenario.settings: ``controller.elevation.outer.kp``, ``controller.anti_windup``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from gimbal_common.names import CHANNELS
from pydantic import Field, model_validator

from gimbal_ws.analysis.metrics import CHANNEL_METRICS as METRICS
from gimbal_ws.scenario import settings as st
from gimbal_ws.scenario.schema import Number, Seed
from gimbal_ws.scenario.strict import Strict, load_file, nearest
from gimbal_ws.scenario.yamlsrc import line_of
from gimbal_ws.study.spec import Limit, StudyError

TUNE_VERSION = 1
MARGINS = ("gain_margin_db", "phase_margin_deg")
METRIC_KEYS = [f"{c}.{m}" for c in CHANNELS for m in METRICS]


class TuneError(StudyError):
    """One line: ``file:line: field: expected``."""


class Range(Strict):
    """A number in [low, high] (``log``: searched on a log scale, ``step``: on a grid, ``int``: an
    integer), or one of ``choices``."""

    low: Number | None = None
    high: Number | None = None
    log: bool = False
    step: Annotated[Number, Field(gt=0)] | None = None
    int: bool = False
    choices: Annotated[list[str | float | bool], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _kind(self) -> Self:
        if self.choices is not None:
            if self.low is not None or self.high is not None or self.log or self.step or self.int:
                raise ValueError("give either choices: or low: + high: (with log, step, int), not both")
            if len(set(map(repr, self.choices))) != len(self.choices):
                raise ValueError("choices: each value once")
            return self
        if self.low is None or self.high is None:
            raise ValueError("expected low: and high: (a range) or choices: (a list)")
        if not self.high > self.low:
            raise ValueError(f"high must be above low (got low {self.low:g}, high {self.high:g})")
        if self.log and self.low <= 0:
            raise ValueError("log: the range must be above 0")
        if self.log and self.step is not None:
            raise ValueError("give log or step, not both")
        if self.int and not (self.low.is_integer() and self.high.is_integer()):
            raise ValueError("int: low and high must be integers")
        return self

    def holds(self, value: Any) -> bool:
        """Whether ``value`` is one the search can propose."""
        if self.choices is not None:
            return value in self.choices
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not self.low <= value <= self.high
        ):
            return False
        if self.int and not float(value).is_integer():
            return False
        return (
            self.step is None
            or abs((value - self.low) / self.step - round((value - self.low) / self.step)) < 1e-9
        )

    def values_to_check(self) -> list[Any]:
        """The values validated on the scenario before a trial runs (ends of a range, every choice)."""
        if self.choices is not None:
            return list(self.choices)
        return [int(self.low), int(self.high)] if self.int else [self.low, self.high]


class ScenarioRef(Strict):
    file: str
    weight: Annotated[Number, Field(gt=0)] = 1.0


class Objective(Strict):
    """``minimize:`` or ``maximize:`` a metric key, or a weighted sum {metric key: weight}."""

    minimize: str | dict[str, Number] | None = None
    maximize: str | dict[str, Number] | None = None

    @model_validator(mode="after")
    def _one(self) -> Self:
        if (self.minimize is None) == (self.maximize is None):
            raise ValueError("expected exactly one of minimize:, maximize:")
        terms = self.terms
        if not terms:
            raise ValueError("the sum needs at least one metric")
        return self

    @property
    def direction(self) -> str:
        return "minimize" if self.minimize is not None else "maximize"

    @property
    def terms(self) -> dict[str, float]:
        raw = self.minimize if self.minimize is not None else self.maximize
        return {raw: 1.0} if isinstance(raw, str) else dict(raw or {})


class Margins(Strict):
    gain_margin_db: Limit | None = None
    phase_margin_deg: Limit | None = None


class Constraints(Strict):
    spec: dict[str, Limit] = {}
    margins: Margins = Margins()


class TuneSpec(Strict):
    version: Literal[1]
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=100)]
    description: str = ""
    scenario: str | None = None
    scenarios: Annotated[list[ScenarioRef], Field(min_length=1)] | None = None
    loop: Literal["cascade", "traditional"] = "cascade"
    seed: Seed = 0
    trials: Annotated[Seed, Field(ge=1, le=1_000_000)] = 100
    sampler: Literal["tpe", "cmaes"] = "tpe"
    start_trial: bool = True  # trial 0 runs the starting values (those in the ranges)
    set: dict[str, Any] = {}
    parameters: Annotated[dict[str, Range], Field(min_length=1)]
    objective: Objective
    constraints: Constraints = Constraints()

    @model_validator(mode="after")
    def _scenarios(self) -> Self:
        if (self.scenario is None) == (self.scenarios is None):
            raise ValueError("expected scenario: FILE or scenarios: [{file: FILE, weight: W}, ...] (one)")
        return self


@dataclass
class TuneScenario:
    """One scenario of a tuning: its file, text, parsed data and weight in the objective."""

    path: Path
    text: str
    data: Any
    lines: dict
    weight: float
    name: str = ""

    def load(self, settings: list[st.Setting]) -> Any:
        """The scenario with ``settings`` applied, validated (a refused value is a UserError)."""
        from gimbal_ws.scenario.loader import load_scenario_data

        return load_scenario_data(self.data, self.lines, self.text, str(self.path), self.path.parent,
                                  self.path, settings=settings)  # fmt: skip


@dataclass
class Tune:
    """A validated tune file."""

    name: str
    path: Path
    text: str
    loop: str
    seed: int
    trials: int
    sampler: str
    scenarios: list[TuneScenario]
    fixed: list[st.Setting]
    parameters: dict[str, Range]
    direction: str
    terms: dict[str, float]
    spec: dict[str, Limit]
    margins: dict[str, Limit]
    start_trial: bool = True
    lines: dict = field(default_factory=dict, repr=False)

    @property
    def fingerprint(self) -> str:
        """Identifies the tuning's inputs (its file and its scenarios' texts): a resume checks it."""
        h = hashlib.sha256(self.text.encode())
        for sc in self.scenarios:
            h.update(b"\0" + sc.text.encode())
        return h.hexdigest()[:16]

    def line(self, *path: str | int) -> int | None:
        return line_of(self.lines, tuple(path))

    def settings(self, params: dict[str, Any]) -> list[st.Setting]:
        """The fixed settings plus one per searched parameter (their lines in the tune file)."""
        src = str(self.path)
        return [*self.fixed, *(st.Setting(k, v, src, self.line("parameters", k)) for k, v in params.items())]


def load_tune(path: str | Path) -> Tune:
    """Load and validate a tune file and its scenarios; every mistake is one TuneError line."""
    from gimbal_ws.scenario.loader import parse_scenario_text

    path = Path(path)
    src = str(path)
    loaded = load_file(
        path, TuneSpec, TUNE_VERSION, TuneError, "version: 1, name, scenario, parameters, objective"
    )
    spec, text, lines, fail = loaded.spec, loaded.text, loaded.lines, loaded.fail

    refs = spec.scenarios or [ScenarioRef(file=spec.scenario or "")]
    scenarios = []
    for i, ref in enumerate(refs):
        loc = ("scenario",) if spec.scenario is not None else ("scenarios", i, "file")
        sc_path = (path.parent / ref.file).resolve()
        if not sc_path.is_file():
            raise fail(loc, f"no such scenario file: {sc_path}")
        sc_text = sc_path.read_text(encoding="utf-8")
        sc_data, sc_lines = parse_scenario_text(sc_text, str(sc_path))
        scenarios.append(TuneScenario(sc_path, sc_text, sc_data, sc_lines, ref.weight))
    fixed = []
    for key, value in spec.set.items():
        st.check_key(key, src, line_of(lines, ("set", key)))
        fixed.append(st.Setting(key, value, src, line_of(lines, ("set", key))))
    for key in spec.parameters:
        loc = ("parameters", key)
        st.check_key(key, src, line_of(lines, loc))
        if not st.is_parameter(key):
            raise fail(loc, "expected a parameter key (controller.<name>, plant.<name>, gyro.<name>, "
                       "pickoff.<name>; e.g. controller.elevation.outer.kp)")  # fmt: skip
        if st.split_index(key)[1] is not None:
            raise fail(loc, "a list element cannot be tuned: tune a scalar parameter")
        if key in spec.set:
            raise fail(loc, f"'{key}' is also in set: give it in one place")
    for key, loc in [*((k, ("objective", spec.objective.direction, k)) for k in spec.objective.terms),
                     *((k, ("constraints", "spec", k)) for k in spec.constraints.spec)]:  # fmt: skip
        if key not in METRIC_KEYS:
            close = nearest(key, METRIC_KEYS)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise fail(loc, f"expected <channel>.<metric> (channel {'|'.join(CHANNELS)}, metric "
                       f"{'|'.join(METRICS)}){hint}")  # fmt: skip
    margins = {k: v for k, v in spec.constraints.margins.model_dump(exclude_none=True).items()}
    tune = Tune(
        name=spec.name, path=path, text=text, loop=spec.loop, seed=spec.seed, trials=spec.trials,
        sampler=spec.sampler, scenarios=scenarios, fixed=fixed, parameters=dict(spec.parameters),
        direction=spec.objective.direction, terms=spec.objective.terms, spec=dict(spec.constraints.spec),
        margins={k: Limit(**v) for k, v in margins.items()}, start_trial=spec.start_trial, lines=lines,
    )  # fmt: skip
    # Every scenario with the fixed settings, then each end of each range and each choice: a value the
    # scenario refuses is reported at the tune file's line before any trial runs.
    for sc in scenarios:
        base = sc.load(fixed)
        sc.name = base.name  # the tuned loop runs whatever the scenario's own loop: says
        for key, rng in tune.parameters.items():
            for value in rng.values_to_check():
                sc.load(tune.settings({key: value}))
    return tune
