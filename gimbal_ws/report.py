"""report.md of a paper run: setup and timing, linear analysis, a metrics table per figure, and each
claim of the paper's Sections 6.1, 6.2 and 7 beside what the runs show.

Every verdict is computed from the metrics rows (the content of metrics.json) by the numeric criterion
written next to it; nothing here knows the expected outcome. Verdicts: ``holds`` (every judged case
meets the criterion), ``partly`` (some do), ``does not hold`` (none do), ``not judged`` (no data, e.g.
the runs failed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from gimbal_ws.paper_figures import FigureSpec, caption

BAND = 0.02  # the 2 % settling band: a steady-state error within it counts as none
DRAMATIC = 0.5  # "dramatically reduces": to at most half
FIXED_OS_SPREAD_PP = 5.0  # "fixed overshoot": S1-S4 within 5 percentage points
ACCEPTABLE_OS_PCT = 25.0  # "acceptable overshoot": at most 25 %
ZERO_OS_PCT = 1.0  # "zero overshoot": below 1 % of the step
CHANNELS = ("elevation", "azimuth")
LOOPS = ("traditional", "cascade")
TEST1 = tuple(f"test1_S{i}" for i in range(1, 5))
TEST2 = tuple(f"test2_a{i}" for i in range(1, 5))
TRACK = tuple(f"tracking_a{i}" for i in range(1, 5))
_SHORT = {**{s: f"S{i}" for i, s in enumerate(TEST1, 1)}, **{s: f"a{i}" for i, s in enumerate(TEST2, 1)}}
_SHORT.update({s: f"a{i}" for i, s in enumerate(TRACK, 1)})
_CH = {"elevation": "el", "azimuth": "az"}


@dataclass
class Claim:
    key: str
    section: str
    paper: str  # the paper's words (quoted or closely paraphrased)
    criterion: str
    verdict: str = "not judged"
    evidence: str = ""
    why: str = ""


@dataclass
class Index:
    """Metrics rows by (scenario, loop, channel); only rows of runs that completed."""

    rows: dict[tuple[str, str, str], dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def of(cls, rows: Iterable[dict[str, Any]]) -> Index:
        return cls(
            {(r["scenario"], r["loop"], r["channel"]): r for r in rows if r.get("status", "ok") == "ok"}
        )

    def get(self, scenario: str, loop: str, channel: str, key: str) -> float | None:
        row = self.rows.get((scenario, loop, channel))
        v = None if row is None else row.get(key)
        return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v)

    def present(self, scenario: str, loop: str, channel: str) -> bool:
        return (scenario, loop, channel) in self.rows

    def settling(self, scenario: str, loop: str, channel: str) -> float | None:
        """Settling time; inf when the run never settled (metric null while the step metrics exist)."""
        if not self.present(scenario, loop, channel):
            return None
        ts = self.get(scenario, loop, channel, "settling_time_s")
        if ts is None and self.get(scenario, loop, channel, "overshoot_pct") is not None:
            return math.inf
        return ts

    def tol(self, scenario: str, loop: str, channel: str) -> float | None:
        r = self.get(scenario, loop, channel, "command_final")
        return None if r is None else BAND * abs(r)

    def abs_sse(self, scenario: str, loop: str, channel: str) -> float | None:
        v = self.get(scenario, loop, channel, "steady_state_error")
        return None if v is None else abs(v)


def _f(v: float | None, digits: int = 3) -> str:
    if v is None:
        return "—"
    if math.isinf(v):
        return "never"
    return f"{v:.{digits}g}"


def _cell(text: str) -> str:
    """Markdown table cell: a literal | would end the cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def verdict(results: Sequence[bool | None]) -> str:
    judged = [r for r in results if r is not None]
    if not judged:
        return "not judged"
    if all(judged):
        return "holds"
    return "partly" if any(judged) else "does not hold"


def _count(results: Sequence[bool | None]) -> str:
    judged = [r for r in results if r is not None]
    missing = len(results) - len(judged)
    return f"{sum(judged)} of {len(judged)} cases" + (f" ({missing} not judged: no data)" if missing else "")


def _series(ix: Index, scenarios: Sequence[str], loop: str, ch: str, key: str, fn=None) -> list[float | None]:
    vals = [ix.get(s, loop, ch, key) for s in scenarios]
    return [None if v is None else (fn(v) if fn else v) for v in vals]


def _increasing(vals: Sequence[float | None]) -> bool | None:
    if any(v is None for v in vals):
        return None
    return all(b > a for a, b in zip(vals, vals[1:], strict=False))


def _arrow(vals: Sequence[float | None], unit: str = "") -> str:
    return " → ".join(_f(v) for v in vals) + (f" {unit}" if unit else "")


# --- the claims ---------------------------------------------------------------------------------


def _per_channel_trend(ix: Index, c: Claim, scenarios, loop, key, fn=None, unit="", extra=None) -> None:
    results, parts = [], []
    for ch in CHANNELS:
        vals = _series(ix, scenarios, loop, ch, key, fn)
        ok = _increasing(vals)
        if ok is not None and extra is not None:
            ok = ok and extra(ch, vals)
        results.append(ok)
        parts.append(f"{_CH[ch]}: {_arrow(vals, unit)}")
    c.verdict = verdict(results)
    c.evidence = "; ".join(parts)


def _pairs(
    ix: Index, c: Claim, scenarios: Sequence[str], test: Callable[[str, str], tuple[bool | None, str]]
) -> list[bool | None]:
    """Apply ``test(scenario, channel) -> (ok, text)``; evidence lists every case."""
    results, parts = [], []
    for s in scenarios:
        for ch in CHANNELS:
            ok, text = test(s, ch)
            results.append(ok)
            mark = "" if ok is None else ("✓" if ok else "✗")
            parts.append(f"{_SHORT.get(s, s)} {_CH[ch]}: {text} {mark}".rstrip())
    c.verdict = verdict(results)
    c.evidence = f"{_count(results)} meet it. " + "; ".join(parts)
    return results


def _sse_within(ix: Index, s: str, loop: str, ch: str) -> tuple[bool | None, str]:
    e, tol = ix.abs_sse(s, loop, ch), ix.tol(s, loop, ch)
    if e is None or tol is None:
        return None, "—"
    return e <= tol, f"|e_ss| {_f(e)}"


def _ratio_test(ix: Index, key: str) -> Callable[[str, str], tuple[bool | None, str]]:
    def test(s: str, ch: str) -> tuple[bool | None, str]:
        if key == "settling_time_s":
            c, t = ix.settling(s, "cascade", ch), ix.settling(s, "traditional", ch)
        else:
            c, t = ix.get(s, "cascade", ch, key), ix.get(s, "traditional", ch, key)
        if c is None or t is None:
            return None, "—"
        ok = math.isfinite(c) and (math.isinf(t) or c <= DRAMATIC * t)
        return ok, f"{_f(c)} vs {_f(t)}"

    return test


def _better(ix: Index, s: str, ch: str) -> tuple[bool | None, str]:
    """Cascade no worse than traditional in overshoot, settling and |e_ss| (within the band = none),
    and strictly better in at least one."""
    vals = {}
    for loop in LOOPS:
        os_ = ix.get(s, loop, ch, "overshoot_pct")
        ts = ix.settling(s, loop, ch)
        e, tol = ix.abs_sse(s, loop, ch), ix.tol(s, loop, ch)
        if os_ is None or ts is None or e is None or tol is None:
            return None, "—"
        vals[loop] = (os_, ts, max(e, tol))
    c, t = vals["cascade"], vals["traditional"]
    no_worse = all(a <= b for a, b in zip(c, t, strict=True))
    strictly = any(a < b for a, b in zip(c, t, strict=True))
    worse = [n for n, a, b in zip(("OS", "t_s", "e_ss"), c, t, strict=True) if a > b]
    text = f"OS {_f(c[0])}/{_f(t[0])} %, t_s {_f(c[1])}/{_f(t[1])} s" + (
        f" (worse: {', '.join(worse)})" if worse else ""
    )
    return no_worse and strictly, text


def judge_claims(rows: Iterable[dict[str, Any]], analysis: dict[str, Any] | None = None) -> list[Claim]:
    """Each claim of Sections 6.1, 6.2 and 7 with its verdict, criterion and numbers."""
    ix = Index.of(rows)
    analysis = analysis or {}
    out: list[Claim] = []

    # ---- 6.1 Test 1
    c = Claim(
        "6.1a", "6.1 (Figs 8, 9)",
        "With the traditional loop, the overshoot of the elevation and azimuth responses increases "
        "whenever the base rate increases.",
        "traditional overshoot strictly increasing S1 → S4, per channel",
    )  # fmt: skip
    _per_channel_trend(ix, c, TEST1, "traditional", "overshoot_pct", unit="%")
    out.append(c)

    c = Claim(
        "6.1b", "6.1 (Figs 8, 9)",
        "With the traditional loop, a steady-state error appears and increases more and more as the "
        "base rate increases.",
        f"traditional |e_ss| strictly increasing S1 → S4 and |e_ss(S4)| > {BAND:.0%} of the command, "
        "per channel",
    )  # fmt: skip

    def appears(ch: str, vals: Sequence[float | None]) -> bool:
        tol = ix.tol(TEST1[-1], "traditional", ch)
        return tol is not None and vals[-1] is not None and vals[-1] > tol

    _per_channel_trend(ix, c, TEST1, "traditional", "steady_state_error", abs, "deg/s", appears)
    if c.verdict in ("does not hold", "partly"):
        worst = [
            v for ch in CHANNELS for v in _series(ix, TEST1, "traditional", ch, "steady_state_error", abs)
        ]
        worst = [v for v in worst if v is not None]
        c.why = _integral_action_note(analysis) + (
            f" The largest |e_ss| we measure in Test 1 is {max(worst):.3g} deg/s." if worst else ""
        )
    out.append(c)

    c = Claim(
        "6.1c", "6.1 (Figs 8, 9)",
        "The cascade loop maintains a good response with a fixed acceptable overshoot (S1-S4).",
        f"cascade overshoot S1-S4 within {FIXED_OS_SPREAD_PP:g} percentage points and at most "
        f"{ACCEPTABLE_OS_PCT:g} %, per channel",
    )  # fmt: skip
    res, parts = [], []
    for ch in CHANNELS:
        vals = _series(ix, TEST1, "cascade", ch, "overshoot_pct")
        if any(v is None for v in vals):
            res.append(None)
        else:
            res.append(max(vals) - min(vals) <= FIXED_OS_SPREAD_PP and max(vals) <= ACCEPTABLE_OS_PCT)
        parts.append(f"{_CH[ch]}: {_arrow(vals, '%')}")
    c.verdict, c.evidence = verdict(res), "; ".join(parts)
    out.append(c)

    c = Claim(
        "6.1d", "6.1 (Figs 8, 9)",
        "The cascade loop has no steady-state error (S1-S4).",
        f"cascade |e_ss| ≤ {BAND:.0%} of the command (deg/s) for every scenario and channel",
    )  # fmt: skip
    _pairs(ix, c, TEST1, lambda s, ch: _sse_within(ix, s, "cascade", ch))
    out.append(c)

    # ---- 6.2 Test 2
    c = Claim(
        "6.2a", "6.2 (eq 15)",
        "The torque disturbances due to static mass unbalance increase sharply when the base "
        "acceleration increases.",
        "peak |static-unbalance torque| strictly increasing a1 → a4, per channel and loop",
    )  # fmt: skip
    res, parts = [], []
    for loop in LOOPS:
        for ch in CHANNELS:
            vals = _series(ix, TEST2, loop, ch, "peak_static_disturbance_Nm")
            res.append(_increasing(vals))
            parts.append(f"{loop} {_CH[ch]}: {_arrow(vals, 'N m')}")
    c.verdict, c.evidence = verdict(res), "; ".join(parts)
    out.append(c)

    c = Claim(
        "6.2b", "6.2 (Figs 10, 11)",
        "The cascade technique can dramatically reduce the overshoot.",
        f"cascade overshoot ≤ {DRAMATIC:g} × traditional's, every acceleration and channel "
        "(cascade vs traditional, %)",
    )  # fmt: skip
    _pairs(ix, c, TEST2, _ratio_test(ix, "overshoot_pct"))
    out.append(c)

    c = Claim(
        "6.2c", "6.2 (Figs 10, 11)",
        "The cascade technique can dramatically reduce the settling time.",
        f"cascade settles (2 % band) and in ≤ {DRAMATIC:g} × traditional's time (never settled = ∞), "
        "every acceleration and channel (cascade vs traditional, s)",
    )  # fmt: skip
    _pairs(ix, c, TEST2, _ratio_test(ix, "settling_time_s"))
    out.append(c)

    c = Claim(
        "6.2d", "6.2 (Figs 10, 11)",
        "The cascade technique eliminates the steady-state error (under base acceleration).",
        f"cascade |e_ss| ≤ {BAND:.0%} of the command everywhere, while the traditional loop's exceeds "
        "it somewhere (else there was nothing to eliminate: partly)",
    )  # fmt: skip
    res = _pairs(ix, c, TEST2, lambda s, ch: _sse_within(ix, s, "cascade", ch))
    trad = [_sse_within(ix, s, "traditional", ch)[0] for s in TEST2 for ch in CHANNELS]
    trad_exceeds = [s for s in trad if s is False]
    c.evidence += "; traditional |e_ss|: " + ", ".join(
        f"{_SHORT[s]} {_CH[ch]} {_f(ix.abs_sse(s, 'traditional', ch))}" for s in TEST2 for ch in CHANNELS
    )
    if c.verdict == "holds" and not trad_exceeds:
        c.verdict = "partly"
        c.why = "The traditional loop has no steady-state error beyond the band either."
    out.append(c)

    c = Claim(
        "6.2e", "6.2 (Figs 13, 14)",
        "Tracking: the cascade approach achieves the transient response in less settling time than "
        "the traditional loop.",
        "cascade tracking settling time < traditional's (never settled = ∞), every acceleration and "
        "channel (cascade vs traditional, s)",
    )  # fmt: skip

    def less_settling(s: str, ch: str) -> tuple[bool | None, str]:
        cc, t = ix.settling(s, "cascade", ch), ix.settling(s, "traditional", ch)
        if cc is None or t is None:
            return None, "—"
        return math.isfinite(cc) and cc < t, f"{_f(cc)} vs {_f(t)}"

    _pairs(ix, c, TRACK, less_settling)
    c.why = _tracking_note(analysis, "traditional")
    out.append(c)

    c = Claim(
        "6.2f", "6.2 (Figs 13, 14)",
        "Tracking: the cascade approach responds with zero overshoot.",
        f"cascade tracking overshoot < {ZERO_OS_PCT:g} % of the angle step, every acceleration and "
        "channel (%)",
    )  # fmt: skip

    def zero_os(s: str, ch: str) -> tuple[bool | None, str]:
        v = ix.get(s, "cascade", ch, "overshoot_pct")
        return (None, "—") if v is None else (v < ZERO_OS_PCT, f"{_f(v)} %")

    _pairs(ix, c, TRACK, zero_os)
    if c.verdict != "holds":
        c.why = _tracking_note(analysis, "cascade")
    out.append(c)

    c = Claim(
        "6.2g", "6.2 (Figs 13, 14)",
        "Tracking: the steady state is achieved with the cascade technique with zero steady-state error.",
        f"cascade tracking |e_ss| ≤ {BAND:.0%} of the angle command (deg), every acceleration and channel",
    )  # fmt: skip
    _pairs(ix, c, TRACK, lambda s, ch: _sse_within(ix, s, "cascade", ch))
    out.append(c)

    # ---- 7 conclusions
    crit = (
        "per case, cascade no worse than traditional in overshoot, settling time and |e_ss| "
        f"(|e_ss| within {BAND:.0%} counts as none) and strictly better in one; cascade/traditional"
    )
    c = Claim(
        "7a", "7",
        "The cascade control has highly improved the transient and steady-state response of the "
        "stabilization system against variable base rates.",
        crit + " (Test 1)",
    )  # fmt: skip
    _pairs(ix, c, TEST1, lambda s, ch: _better(ix, s, ch))
    out.append(c)
    c = Claim(
        "7b", "7",
        "The cascade control has highly improved the transient and steady-state response of the "
        "stabilization system against variable accelerations.",
        crit + " (Test 2)",
    )  # fmt: skip
    _pairs(ix, c, TEST2, lambda s, ch: _better(ix, s, ch))
    out.append(c)
    c = Claim(
        "7c", "7",
        "With the cascade control, the performance of the tracking system has been dramatically "
        "enhanced against the base acceleration change.",
        f"cascade tracking RMS error ≤ {DRAMATIC:g} × traditional's, every acceleration and channel "
        "(cascade vs traditional, deg)",
    )  # fmt: skip
    _pairs(ix, c, TRACK, _ratio_test(ix, "rms_error"))
    c.why = _tracking_note(analysis, "traditional")
    out.append(c)
    return out


# --- notes from the linear analysis -------------------------------------------------------------


def _integral_action_note(analysis: dict[str, Any]) -> str:
    rate = analysis.get("rate_loops", [])
    trad = [r for r in rate if r["loop"] == "traditional"]
    if not trad:
        return ""
    dc = ", ".join(f"{r['channel']} {r['disturbance_dc_gain']:.2g}" for r in trad)
    return (
        "K_EL and K_AZ (eq 16) are PI controllers: the traditional rate loop has integral action, so a "
        "constant base rate (a constant back-EMF and cross-coupling torque in Test 1) leaves no "
        "steady-state error. Linear analysis, DC gain of disturbance torque → LOS rate in the "
        f"traditional loop: {dc} (rad/s per N m)."
    )


def _tracking_note(analysis: dict[str, Any], loop: str) -> str:
    rows = [r for r in analysis.get("tracking", []) if r["loop"] == loop]
    if not rows:
        return ""
    if loop == "traditional":
        unstable = [r for r in rows if not r["stable"]]
        if not unstable:
            return ""
        return " ".join(
            f"By linear analysis the tracking loop (T = {r['time_constant_s']:g} s) around the "
            f"traditional {r['channel']} loop is UNSTABLE (poles {r['dominant']}): its 'overshoot' and "
            "missing settling are divergence, not a transient, so this comparison is against a loop "
            "that does not work."
            for r in unstable
        )
    parts = []
    for r in rows:
        if r.get("damping") is not None:
            parts.append(
                f"{r['channel']}: dominant poles {r['dominant']}, ζ = {r['damping']:.3f}, a second-order "
                f"pair with this ζ overshoots {r['second_order_os_pct']:.1f} %"
            )
    if not parts:
        return ""
    return (
        "The linear analysis predicts overshoot: the cascade tracking loop (Fig 12 around Fig 6) has an "
        "underdamped dominant pole pair — " + "; ".join(parts) + ". Zero overshoot would need a "
        "different T or rate-loop tuning; we do not tune."
    )


def linear_analysis(config: Any) -> dict[str, Any]:
    """Rate-loop DC gains and tracking-loop poles per channel and loop, from a run config's parameters."""
    import control
    import numpy as np

    from gimbal_ws import analysis as la

    plant_p, gyro_p, ctl_ps = config.core_objects()
    ctl = ctl_ps[0]
    model = la.default_model(ctl, gyro_p, plant_p, config.dt)
    feedback = ctl.inner_feedback
    out: dict[str, Any] = {"feedback": feedback, "rate_loops": [], "tracking": []}
    for ch in CHANNELS:
        for loop in LOOPS:
            dist = la.disturbance_response(ch, loop, feedback, model)
            cl = la.closed_loop_rate_response(ch, loop, feedback, model)
            out["rate_loops"].append(
                {
                    "channel": ch,
                    "loop": loop,
                    "command_dc_gain": float(np.real(control.dcgain(cl))),
                    "disturbance_dc_gain": float(np.real(control.dcgain(dist))),
                }
            )
            poles = la.tracking_closed_loop(ch, loop, feedback, model).poles()
            dom = sorted(poles, key=lambda p: -p.real)
            cplx = [p for p in dom if abs(p.imag) > 1e-9]
            damping = second = None
            if cplx:
                p = cplx[0]
                damping = float(-p.real / abs(p))
                if 0 < damping < 1:
                    second = 100 * math.exp(-math.pi * damping / math.sqrt(1 - damping**2))
            shown = []
            for p in dom[:4]:
                if p.imag < -1e-9 and any(abs(q - p.conjugate()) < 1e-9 for q in shown):
                    continue
                shown.append(p)
            out["tracking"].append(
                {
                    "channel": ch,
                    "loop": loop,
                    "time_constant_s": float(ctl.tracking.time_constant),
                    "stable": bool(np.all(poles.real < 0)),
                    "poles": [[float(p.real), float(p.imag)] for p in dom],
                    "dominant": ", ".join(
                        f"{p.real:.3g} ± {abs(p.imag):.3g}j" if abs(p.imag) > 1e-9 else f"{p.real:.3g}"
                        for p in shown[:3]
                    ),
                    "damping": damping,
                    "second_order_os_pct": second,
                }
            )
    return out


# --- the markdown -------------------------------------------------------------------------------


def _metrics_table(spec: FigureSpec, ix: Index, failed: dict[tuple[str, str], str]) -> list[str]:
    unit = "deg/s" if spec.kind == "rate" else "deg"
    lines = [
        f"| run | loop | overshoot (%) | rise 10-90 % (s) | settling 2 % (s) | e_ss ({unit}) | "
        f"RMS error ({unit}) | peak V | peak I (A) | peak static torque (N m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s, label in zip(spec.scenarios, spec.labels, strict=True):
        for loop in LOOPS:
            if (s, loop) in failed:
                lines.append(f"| {label} | {loop} | **FAILED** | | | | | | | |")
                continue
            if not ix.present(s, loop, spec.channel):
                continue

            def g(k: str, d: int = 3, s=s, loop=loop) -> str:
                return _f(ix.get(s, loop, spec.channel, k), d)

            ts = ix.settling(s, loop, spec.channel)
            lines.append(
                f"| {label} | {loop} | {g('overshoot_pct')} | {g('rise_time_s')} | {_f(ts)} | "
                f"{g('steady_state_error')} | {g('rms_error')} | {g('peak_voltage_V')} | "
                f"{g('peak_current_A')} | {g('peak_static_disturbance_Nm')} |"
            )
    return lines


def markdown(
    *,
    rows: list[dict[str, Any]],
    runs: list[dict[str, Any]],
    figures: list[tuple[FigureSpec, str]],
    analysis: dict[str, Any] | None,
    setup: dict[str, Any],
    claims: list[Claim],
) -> str:
    """The whole report. ``runs``: one dict per run (run, scenario, loop, duration_s, wall_s,
    real_time_factor, load_s, error); ``setup``: engine, jobs, shortened, timings, machine."""
    ix = Index.of(rows)
    failed = {(r["scenario"], r["loop"]): r["error"] for r in runs if r.get("error")}
    n_ok = len(runs) - len(failed)
    L = ["# The paper's experiments: what it claims and what our runs show", ""]
    if setup.get("shortened"):
        L += [
            f"> **SHORTENED RUN** ({setup['shortened']}): the durations or the set of runs differ from "
            "the paper's experiments; the numbers and verdicts below are not the paper reproduction. "
            "Run `gimbal-ws paper` without `--quick`/`--only` for that.",
            "",
        ]
    if failed:
        L += [
            f"> **{len(failed)} of {len(runs)} runs FAILED** (listed below); their cases are not judged.",
            "",
        ]
    L += [
        "Paper: *Cascade Control System for Two Axes Gimbal System with Mass Unbalance*, Sections 6 and 7.",
        "",
        "## Setup",
        "",
        f"- Runs: {len(runs)} ({n_ok} completed), each scenario with the traditional loop (Fig 2) and the "
        f"cascade loop (Fig 6); scenarios from `{setup.get('scenario_dir', 'scenarios')}`.",
        f"- Engine: **{setup['engine']}**"
        + (
            (
                " — the ROS 2 node graph (plant, base motion, gyro, controller and recorder nodes composed "
                "in one process on one executor, lockstep, each run in its own private domain)"
                if setup.get("composed")
                else " — the ROS 2 node graph (plant, base motion, gyro, controller and recorder nodes as "
                "separate processes, lockstep, each run in its own private domain)"
            )
            if setup["engine"] == "graph"
            else " — the in-process engine (the same core step functions without ROS)"
        )
        + f", {setup['jobs']} run(s) in parallel on {setup.get('cpus', '?')} CPU core(s).",
        "- Every figure, table and verdict below is computed from the recordings (MCAP bags in this "
        "directory), each loaded once; metrics definitions: docs/scenarios.md#metrics.",
        f"- Machine: {setup.get('machine', '?')}.",
        "",
        "Wall time of this command, measured:",
        "",
        "| stage | wall time (s) |",
        "|---|---|",
    ]
    for name, value in setup.get("timings", {}).items():
        L.append(f"| {name} | {value:.1f} |")
    L += [
        "",
        "Per run (the real-time factor is simulated time / the run's wall time, with the other parallel "
        "runs competing for the cores):",
        "",
        "| run | simulated (s) | wall (s) | real-time factor | load recording (s) | status |",
        "|---|---|---|---|---|---|",
    ]
    for r in runs:
        status = f"**FAILED**: {r['error'].splitlines()[0]}" if r.get("error") else "ok"
        L.append(
            f"| {r['run']} | {r['duration_s']:g} | {_f(r.get('wall_s'))} | "
            f"{_f(r.get('real_time_factor'))} | {_f(r.get('load_s'))} | {status} |"
        )
    if analysis:
        L += [
            "",
            "## Linear analysis (gimbal_ws.analysis, at rest, balanced gimbal, no saturation)",
            "",
            f"Parameters of the tracking scenarios; cascade pick-off: {analysis['feedback']}.",
            "",
            "| channel | loop | rate loop DC gain (command → LOS rate) | DC gain disturbance torque → "
            "LOS rate (rad/s per N m) | tracking loop T (s) | tracking loop stable | dominant tracking "
            "poles (1/s) | ζ of dominant pair |",
            "|---|---|---|---|---|---|---|---|",
        ]
        trk = {(t["channel"], t["loop"]): t for t in analysis["tracking"]}
        for r in analysis["rate_loops"]:
            t = trk[(r["channel"], r["loop"])]
            L.append(
                f"| {r['channel']} | {r['loop']} | {r['command_dc_gain']:.6g} | "
                f"{r['disturbance_dc_gain']:.3g} | {t['time_constant_s']:g} | "
                f"{'yes' if t['stable'] else '**NO — UNSTABLE**'} | {t['dominant']} | "
                f"{_f(t['damping'])} |"
            )
        unstable = [t for t in analysis["tracking"] if not t["stable"]]
        for t in unstable:
            L += [
                "",
                f"**The tracking loop around the {t['loop']} {t['channel']} loop is unstable** with "
                f"T = {t['time_constant_s']:g} s (poles {t['dominant']}): in Figs 13/14 its response "
                "diverges (growing oscillation); its overshoot and settling numbers measure that divergence.",
            ]
    L += [
        "",
        "Test 2 and the tracking runs start stabilized (LOS inertially still) with the base acceleration "
        "acting from t = 0, so the static-unbalance torque (eq 15) is a step at t = 0 together with the "
        "command step: their step metrics measure the command response and the disturbance-rejection "
        "transient together.",
        "",
    ]
    for spec, path in figures:
        L += [
            f"## Fig {spec.number}: {spec.title}",
            "",
            f"![Fig {spec.number}]({path})",
            "",
            caption(spec),
            "",
        ]
        L += _metrics_table(spec, ix, failed)
        L.append("")
    L += [
        "## The paper's claims against our runs",
        "",
        'Criteria are fixed numbers chosen from the metric definitions (2 % band, "dramatically" = at '
        "most half), not from the results. Cases: scenario × channel (el, az); ✓ meets, ✗ does not.",
        "",
        "| # | section | the paper says | criterion | our runs | verdict | why (as far as the model tells) |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        cells = (c.key, c.section, c.paper, c.criterion, c.evidence, f"**{c.verdict}**", c.why)
        L.append("| " + " | ".join(_cell(x) for x in cells) + " |")
    counts = {
        v: sum(c.verdict == v for c in claims) for v in ("holds", "partly", "does not hold", "not judged")
    }
    L += ["", "Summary: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n) + ".", ""]
    if failed:
        L += ["## Failed runs", ""]
        for (s, loop), err in failed.items():
            L += [
                f"- **{s} {loop}**: FAILED",
                "",
                "  ```",
                *("  " + ln for ln in err.splitlines()[:20]),
                "  ```",
            ]
        L.append("")
    return "\n".join(L)
