"""Study files (version 1): a base scenario, what varies (``grid:`` or ``samples:`` + ``vary:``), a
seed, optional fixed ``set:`` and pass/fail ``spec:``; validated like scenarios (file:line: field:
expected). Format: docs/studies.md. Keys are the scenario settings' (gimbal_ws.scenario.settings).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from gimbal_common.names import CHANNELS, LOOP_CHOICES, loops_of
from pydantic import BeforeValidator, Field, model_validator

from gimbal_ws.analysis.metrics import CHANNEL_METRICS
from gimbal_ws.common.errors import UserError
from gimbal_ws.scenario import settings as st
from gimbal_ws.scenario import units
from gimbal_ws.scenario.strict import (
    FieldError,
    Strict,
    integer,
    load_file,
    nearest,
    raise_all,
)
from gimbal_ws.scenario.yamlsrc import line_of

STUDY_VERSION = 1
SI_UNITS = {
    units.ANGLE: "rad",
    units.ANGULAR_RATE: "rad/s",
    units.ANGULAR_ACCEL: "rad/s^2",
    units.LINEAR_ACCEL: "m/s^2",
    units.LENGTH: "m",
    units.TIME: "s",
    units.FREQUENCY: "Hz",
    ("length", -3): "m/s^3",
}


class StudyError(FieldError):
    """A study file refused: file, line, field, what was expected; ``errors``: every mistake in it."""


def quantity(raw: Any) -> tuple[float, units.Dim | None]:
    """A number (dimension None) or a quantity with any known unit, in SI."""
    if isinstance(raw, bool):
        raise units.UnitError(f"expected a number or a quantity with a unit; got {raw!r}")
    if isinstance(raw, int | float):
        if not math.isfinite(raw):
            raise units.UnitError(f"expected a finite number; got {raw!r}")
        return float(raw), None
    if isinstance(raw, str):
        m = units._QUANTITY.match(raw)
        if m and m.group(2) is None:
            return float(m.group(1)), None
        if m:
            dim, factor = units.parse_unit(m.group(2))
            return float(m.group(1)) * factor, dim
    if isinstance(raw, dict) and set(raw) == {"value", "unit"} and isinstance(raw["unit"], str):
        dim, _ = units.parse_unit(raw["unit"])
        return units.to_si(raw, dim), dim
    raise units.UnitError(f'expected a number or a quantity with a unit (e.g. "0.8 mm"); got {raw!r}')


def _quantity_field(v: Any) -> tuple[float, Any]:
    try:
        return quantity(v)
    except units.UnitError as exc:
        raise ValueError(str(exc)) from None


Q = Annotated[tuple[float, Any], BeforeValidator(_quantity_field)]


class Normal(Strict):
    mean: Q
    std: Q


class Uniform(Strict):
    low: Q
    high: Q


class LogNormal(Strict):
    median: Q
    sigma: Annotated[float, Field(gt=0)]  # standard deviation of ln(x)


class Distribution(Strict):
    """Exactly one of normal, uniform, lognormal; optionally truncated to [min, max]."""

    normal: Normal | None = None
    uniform: Uniform | None = None
    lognormal: LogNormal | None = None
    min: Q | None = None
    max: Q | None = None

    @model_validator(mode="after")
    def _one(self) -> Self:
        kinds = [k for k in ("normal", "uniform", "lognormal") if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError(
                f"expected exactly one of normal, uniform, lognormal; got {', '.join(kinds) or 'none'}"
            )
        dims = {q[1] for q in self._quantities()}
        if len(dims) > 1:
            names = sorted(units.dimension_name(d) if d else "a bare number" for d in dims)
            raise ValueError(f"mixed dimensions: {', '.join(names)}: give every value in one dimension")
        if self.normal is not None and not self.normal.std[0] > 0:
            raise ValueError("normal: std must be > 0")
        if self.uniform is not None and not self.uniform.high[0] > self.uniform.low[0]:
            raise ValueError("uniform: high must be above low")
        if self.lognormal is not None and not self.lognormal.median[0] > 0:
            raise ValueError("lognormal: median must be > 0")
        lo, hi = self.bounds()
        if not hi > lo:
            raise ValueError(f"the truncation leaves nothing to sample (min {lo:g} >= max {hi:g}, SI)")
        return self

    def _quantities(self) -> list[tuple[float, Any]]:
        qs = [self.min, self.max]
        if self.normal is not None:
            qs += [self.normal.mean, self.normal.std]
        if self.uniform is not None:
            qs += [self.uniform.low, self.uniform.high]
        if self.lognormal is not None:
            qs += [self.lognormal.median]
        return [q for q in qs if q is not None]

    @property
    def dim(self) -> Any:
        return self._quantities()[0][1]

    def bounds(self) -> tuple[float, float]:
        lo = self.min[0] if self.min is not None else -math.inf
        hi = self.max[0] if self.max is not None else math.inf
        if self.uniform is not None:
            lo, hi = max(lo, self.uniform.low[0]), min(hi, self.uniform.high[0])
        if self.lognormal is not None:
            lo = max(lo, 0.0)
        return lo, hi

    def center(self) -> float:
        """A representative value (mean, middle or median, clipped to the bounds) for validation."""
        if self.normal is not None:
            c = self.normal.mean[0]
        elif self.uniform is not None:
            lo, hi = self.bounds()
            c = 0.5 * (lo + hi)
        else:
            c = self.lognormal.median[0]
        lo, hi = self.bounds()
        return min(max(c, lo), hi)

    def ppf(self, u: float) -> float:
        """The value at quantile ``u`` in (0, 1) of the truncated distribution (inverse CDF)."""
        from scipy.special import ndtr, ndtri

        lo, hi = self.bounds()
        if self.uniform is not None:
            return lo + u * (hi - lo)
        if self.normal is not None:
            m, s = self.normal.mean[0], self.normal.std[0]
            to_z, from_z = (lambda x: (x - m) / s), (lambda z: m + s * z)
        else:
            m, s = math.log(self.lognormal.median[0]), self.lognormal.sigma
            to_z = lambda x: (math.log(x) - m) / s if x > 0 else -math.inf  # noqa: E731
            from_z = lambda z: math.exp(m + s * z)  # noqa: E731
        f_lo = float(ndtr(to_z(lo))) if math.isfinite(lo) and (lo > 0 or self.normal is not None) else 0.0
        f_hi = float(ndtr(to_z(hi))) if math.isfinite(hi) else 1.0
        x = from_z(float(ndtri(f_lo + u * (f_hi - f_lo))))
        return min(max(x, lo), hi)


class Limit(Strict):
    min: Annotated[float, BeforeValidator(lambda v: _number(v))] | None = None
    max: Annotated[float, BeforeValidator(lambda v: _number(v))] | None = None

    @model_validator(mode="after")
    def _some(self) -> Self:
        if self.min is None and self.max is None:
            raise ValueError("a limit needs min, max or both (in the metric's unit: %, s, deg/s, deg, µrad)")
        if self.min is not None and self.max is not None and not self.max >= self.min:
            raise ValueError("max must not be below min")
        return self


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"expected a finite number (in the metric's unit); got {v!r}")
    return float(v)


class StudySpec(Strict):
    version: Literal[1]
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=100)]
    description: str = ""
    scenario: str
    loop: Literal[LOOP_CHOICES] | None = None
    seed: Annotated[int, BeforeValidator(integer), Field(ge=0)]
    samples: Annotated[int, BeforeValidator(integer), Field(ge=1, le=10_000_000)] | None = None
    vary: dict[str, Distribution] | None = None
    sampling: Literal["random", "sobol"] = "random"  # sobol: Saltelli's design (gimbal_ws.study.sobol)
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] | None = None
    set: dict[str, Any] = {}
    spec: dict[str, Limit] = {}

    @model_validator(mode="after")
    def _design(self) -> Self:
        if self.grid is not None and (self.vary is not None or self.samples is not None):
            raise ValueError("give either grid: (full factorial) or samples: + vary: (Monte Carlo), not both")
        if self.grid is None and (self.vary is None or self.samples is None):
            raise ValueError("expected grid: (full factorial) or samples: + vary: (Monte Carlo)")
        if self.sampling == "sobol":
            from gimbal_ws.study.saltelli import check_design

            check_design(self.grid is not None, self.samples or 0)
        return self


@dataclass
class Study:
    """A validated study: the base scenario's text, the design, and what a run of index i is."""

    name: str
    path: Path
    text: str
    scenario_path: Path
    scenario_text: str
    loops: list[str]
    seed: int
    fixed: list[st.Setting]
    vary: dict[str, Distribution] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    samples: int = 0
    spec: dict[str, Limit] = field(default_factory=dict)
    sampling: str = "random"  # "sobol": run i is row i of Saltelli's design (gimbal_ws.study.sobol)
    lines: dict = field(default_factory=dict, repr=False)

    @property
    def n_runs(self) -> int:
        if self.sampling == "sobol":
            return self.samples * (len(self.vary) + 2)
        return self.samples if self.vary else math.prod(len(v) for v in self.grid.values())

    @property
    def keys(self) -> list[str]:
        return list(self.vary or self.grid)

    @property
    def fingerprint(self) -> str:
        """Identifies the study's inputs (its file and its base scenario's text)."""
        h = hashlib.sha256(self.text.encode())
        h.update(b"\0" + self.scenario_text.encode())
        if self.sampling != "random":  # gimbal-ws sensitivity runs a plain study's file as a design
            h.update(f"\0{self.sampling}:{self.samples}".encode())
        return h.hexdigest()[:16]

    def line(self, *path: str | int) -> int | None:
        return line_of(self.lines, tuple(path))

    def run_seed(self, index: int) -> tuple[int, int, int, Any]:
        """(run seed, gyro seed, pick-off seed, generator for the varied values) of run ``index``:
        from numpy's SeedSequence(study seed, spawn_key=(index,)), the index-th child of the study
        seed, so a run's numbers depend on the study seed and its index only."""
        import numpy as np

        ss = np.random.SeedSequence(self.seed, spawn_key=(index,))
        run_seed, gyro_seed, pickoff_seed = (int(x) for x in ss.generate_state(3))
        return run_seed, gyro_seed, pickoff_seed, np.random.default_rng(ss)

    def run_settings(self, index: int) -> tuple[int, list[st.Setting], dict[str, Any]]:
        """(run seed, settings over the base scenario, {key: value in SI}) of run ``index``."""
        if not 0 <= index < self.n_runs:
            raise UserError(f"--only {index}: the study has runs 0..{self.n_runs - 1}")
        run_seed, gyro_seed, pickoff_seed, rng = self.run_seed(index)
        if self.sampling == "sobol":  # one noise realization for every run: f(inputs) is deterministic
            _, gyro_seed, pickoff_seed, _ = self.run_seed(0)
        src = str(self.path)
        out = list(self.fixed)
        keys = {s.key for s in self.fixed} | set(self.keys)
        if "seeds.gyro" not in keys:
            out.append(st.Setting("seeds.gyro", gyro_seed, src, None))
        if "seeds.pickoff" not in keys:
            out.append(st.Setting("seeds.pickoff", pickoff_seed, src, None))
        values: dict[str, Any] = {}
        if self.vary:
            if self.sampling == "sobol":
                from gimbal_ws.study.saltelli import design_row

                us = design_row(self.samples, len(self.vary), self.seed, index)
            else:
                us = rng.random(len(self.vary))
            for (key, dist), u in zip(self.vary.items(), us, strict=True):
                x = dist.ppf(float(u))
                values[key] = x
                out.append(st.Setting(key, written(key, x, dist.dim), src, self.line("vary", key)))
        else:
            sizes = [len(v) for v in self.grid.values()]
            combo = next(itertools.islice(itertools.product(*(range(n) for n in sizes)), index, None))
            for (key, options), j in zip(self.grid.items(), combo, strict=True):
                raw = options[j]
                values[key] = grid_value(key, raw)
                out.append(st.Setting(key, grid_written(key, raw), src, self.line("grid", key, j)))
        return run_seed, out, values


def written(key: str, si: float, dim: Any) -> Any:
    """How a value in SI is written into the scenario: parameters take bare SI numbers (but those
    declared with a unit, ``st.parameter_unit``), scenario quantities a string with the SI unit of
    the distribution's dimension."""
    if dim is None or (st.is_parameter(key) and st.parameter_unit(key) is None):
        return si
    return f"{si!r} {SI_UNITS.get(dim, '')}".strip()


def grid_value(key: str, raw: Any) -> Any:
    """A grid value for the results table: SI number when it is a number or quantity, else as written."""
    try:
        return quantity(raw)[0]
    except units.UnitError:
        return raw if isinstance(raw, str | bool | int | float) else str(raw)


def grid_written(key: str, raw: Any) -> Any:
    if st.is_parameter(key) and st.parameter_unit(key) is None:
        try:
            return quantity(raw)[0]
        except units.UnitError:
            return raw
    return raw


# --- loading ----------------------------------------------------------------------------------


def load_study(path: str | Path) -> Study:
    """Load and validate a study file and its base scenario; each mistake is a StudyError line, all
    of a file's at once."""
    from gimbal_ws.scenario.loader import parse_scenario_text

    path = Path(path)
    src = str(path)
    loaded = load_file(
        path, StudySpec, STUDY_VERSION, StudyError, "version: 1, name, scenario, seed, samples + vary or grid"
    )
    spec, text, lines, fail = loaded.spec, loaded.text, loaded.lines, loaded.fail

    scenario_path = (path.parent / spec.scenario).resolve()
    if not scenario_path.is_file():
        raise fail(("scenario",), f"no such scenario file: {scenario_path}")
    fixed = [_setting(k, v, src, line_of(lines, ("set", k))) for k, v in spec.set.items()]
    keys = list(spec.vary or spec.grid or {})
    found: list[StudyError] = []
    for key in keys:
        section = "vary" if spec.vary else "grid"
        st.check_key(key, src, line_of(lines, (section, key)))
        if key in spec.set:
            found.append(fail((section, key), f"'{key}' is also in set: give it in one place"))
    for key in spec.spec:
        channel, _, metric = key.partition(".")
        if channel not in CHANNELS or metric not in CHANNEL_METRICS:
            close = nearest(key, [f"{c}.{m}" for c in CHANNELS for m in CHANNEL_METRICS])
            hint = f"; did you mean '{close[0]}'?" if close else ""
            found.append(fail(("spec", key), f"expected <channel>.<metric> (channel {'|'.join(CHANNELS)}, "
                              f"metric {'|'.join(CHANNEL_METRICS)}){hint}"))  # fmt: skip
    if found:
        raise_all(found)
    scenario_text = scenario_path.read_text(encoding="utf-8")
    study = Study(
        name=spec.name, path=path, text=text, scenario_path=scenario_path, scenario_text=scenario_text,
        loops=[], seed=spec.seed, fixed=fixed, vary=dict(spec.vary or {}), grid=dict(spec.grid or {}),
        samples=spec.samples or 0, spec=dict(spec.spec), lines=lines, sampling=spec.sampling,
    )  # fmt: skip
    # Validate each varied key with representative values on the base scenario: its mistakes point
    # at the study's line. (The base scenario's own mistakes point at its file.)
    data0, lines0 = parse_scenario_text(scenario_text, str(scenario_path))
    base = _validate(study, data0, lines0, [])
    study.loops = base.loops if spec.loop is None else loops_of(spec.loop)
    for key, dist in study.vary.items():
        value = written(key, dist.center(), dist.dim)
        _validate(study, data0, lines0, [st.Setting(key, value, src, line_of(lines, ("vary", key)))])
    for key, options in study.grid.items():
        for j, raw in enumerate(options):
            value = grid_written(key, raw)
            _validate(study, data0, lines0, [st.Setting(key, value, src, line_of(lines, ("grid", key, j)))])
    return study


def _validate(study: Study, data: Any, lines: dict, extra: list[st.Setting]) -> Any:
    from gimbal_ws.scenario.loader import load_scenario_data

    return load_scenario_data(
        data, lines, study.scenario_text, str(study.scenario_path), study.scenario_path.parent,
        study.scenario_path, settings=[*study.fixed, *extra],
    )  # fmt: skip


def _setting(key: str, value: Any, src: str, line: int | None) -> st.Setting:
    st.check_key(key, src, line)
    if st.is_parameter(key) and isinstance(value, str):
        with contextlib.suppress(units.UnitError):
            value = quantity(value)[0]
    return st.Setting(key, value, src, line)
