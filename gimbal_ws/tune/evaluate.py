"""One trial of a tuning: the searched parameters' values on every scenario of the tune file, run on
the in-process engine (metrics of gimbal_ws.analysis.metrics), scored by the objective and checked
against the constraints: spec limits on the metrics and the stability margins of the tuned loop
(gimbal_ws.analysis.linear at the control period, per channel, outer and inner loop)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from gimbal_common.names import CHANNELS

from gimbal_ws.common.errors import UserError
from gimbal_ws.study.spec import Limit
from gimbal_ws.tune.spec import Tune

RUNS_OK = "runs_ok"  # the constraint every trial has: each of its runs finished with the metrics asked


@dataclass
class TrialResult:
    objective: float  # the weighted sum; NaN when a run failed or a metric is undefined
    metrics: dict[str, dict[str, float]]  # scenario name -> {<channel>.<metric>: value}
    margins: dict[str, float | None]  # <channel>.<outer|inner>.<margin>: worst over scenarios
    violations: dict[str, float]  # constraint -> amount by which it is broken (<= 0: met)
    params: dict[str, Any] = field(default_factory=dict)
    error: str = ""

    @property
    def feasible(self) -> bool:
        return all(v <= 0 for v in self.violations.values())


def violation(value: float | None, limit: Limit, missing: float) -> float:
    """How far ``value`` is outside ``limit`` (<= 0 inside); ``missing`` for None (a margin: infinite,
    a metric: undefined)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return missing
    worst = -math.inf
    if limit.min is not None:
        worst = max(worst, limit.min - value)
    if limit.max is not None:
        worst = max(worst, value - limit.max)
    return worst


def evaluate(tune: Tune, params: dict[str, Any]) -> TrialResult:
    """Run ``params`` on every scenario; the objective, each scenario's metrics, the margins and the
    constraints' violations. A run that fails or is refused gives a result with ``error`` set."""
    from gimbal_ws.analysis.metrics import compute_metrics
    from gimbal_ws.engine.run import run_engine
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.study.execute import metric_row

    metrics: dict[str, dict[str, float]] = {}
    margins: dict[str, float | None] = {}
    violations: dict[str, float] = {RUNS_OK: 0.0}
    objective, errors = 0.0, []
    for sc in tune.scenarios:
        try:
            scenario = sc.load(tune.settings(params))
            config = from_scenario(scenario, tune.loop)
            row = metric_row(compute_metrics(run_engine(config)))
        except UserError as exc:
            errors.append(f"{sc.name}: refused: {exc}")
            continue
        except (ArithmeticError, ValueError, RuntimeError) as exc:  # a run that blew up
            errors.append(f"{sc.name}: run failed: {type(exc).__name__}: {exc}")
            continue
        metrics[sc.name] = row
        for key, weight in tune.terms.items():
            objective += sc.weight * weight * row[key]
        prefix = f"{sc.name}:" if len(tune.scenarios) > 1 else ""
        for key, lim in tune.spec.items():
            violations[f"{prefix}{key}"] = violation(row[key], lim, missing=1.0)
        if tune.margins:
            for name, value in _margins(config, tune.loop).items():
                margins[name] = min(margins.get(name, math.inf), math.inf if value is None else value)
    for name, value in margins.items():
        margins[name] = None if value == math.inf else value
        lim = tune.margins.get(name.rsplit(".", 1)[1])
        if lim is not None:
            violations[f"margin.{name}"] = violation(margins[name], lim, missing=-math.inf)
    if not errors and not math.isfinite(objective):
        undefined = [f"{s}:{k}" for s, r in metrics.items() for k in tune.terms if not math.isfinite(r[k])]
        errors.append(f"the objective is not defined: {', '.join(undefined) or 'not finite'}")
    if errors:
        violations[RUNS_OK] = 1.0
        objective = math.nan
    violations = {k: (v if math.isfinite(v) else (-1.0 if v < 0 else 1.0)) for k, v in violations.items()}
    return TrialResult(objective, metrics, margins, violations, dict(params), "; ".join(errors))


def starting_values(tune: Tune) -> dict[str, Any]:
    """The searched parameters' values in the first scenario as written (with ``set:``)."""
    from gimbal_ws.rundata.runconfig import PICKOFF_TO_CONTROLLER, from_scenario

    sc = tune.scenarios[0]
    config = from_scenario(sc.load(tune.fixed), tune.loop)
    out = {}
    for key in tune.parameters:
        section, name = key.split(".", 1)
        if section == "pickoff":
            section, name = "controller", PICKOFF_TO_CONTROLLER.get(name, name)
        out[key] = getattr(config, section)[name]
    return out


_MARGINS: dict[str, dict[str, float | None]] = {}  # per process: parameters -> margins


def _margins(config: Any, loop: str) -> dict[str, float | None]:
    """{<channel>.<outer|inner>.<gain_margin_db|phase_margin_deg>: value (None: infinite)}."""
    from gimbal_ws.analysis import linear

    key = repr((loop, config.dt, sorted(config.plant.items()), sorted(config.gyro.items()),
                sorted(config.controller.items())))  # fmt: skip
    got = _MARGINS.get(key)
    if got is None:
        plant, gyro, controllers = config.core_objects()
        model = linear.default_model(controllers[0], gyro, plant, config.dt)
        got = {}
        for ch in CHANNELS:
            for which, m in linear.loop_margins(ch, loop, model, discrete=True).items():
                got[f"{ch}.{which}.gain_margin_db"] = m["gain_margin_db"]
                got[f"{ch}.{which}.phase_margin_deg"] = m["phase_margin_deg"]
        if len(_MARGINS) > 4096:
            _MARGINS.clear()
        _MARGINS[key] = got
    return got
