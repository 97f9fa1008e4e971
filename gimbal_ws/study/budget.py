"""The LOS jitter budget of a scenario (docs/budget.md): its error sources, one run with every source
on, one with each source alone and one with none, on the study machinery (gimbal_ws.study.execute:
in-process or on Dask), and the table of what each contributes.

``error_sources(scenario)`` is the one list of a scenario's sources: derived from what the scenario
turns on (base motion, unbalance, friction, cable restraint, structural mode, external torques,
the gyro's and the pick-off's errors), each with the settings that switch it off. A source's
alone-run switches every other source off. The loop elements (the loop filters) are not sources
(alone they make no jitter): their effect is the all-on run's jitter with the element off
(``loop_elements``).

The jitter is the metrics' ``los_jitter_urad`` per channel (gimbal_ws.analysis.metrics): the RMS
about its mean of the LOS angle error over the last ``metrics.jitter_window`` of the run.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_common.names import CHANNELS

from gimbal_ws.common.errors import UserError
from gimbal_ws.scenario import settings as st
from gimbal_ws.scenario import units
from gimbal_ws.study.spec import Study

JITTER = "los_jitter_urad"
ALL, NONE = "all sources", "no source"
_PRODUCTS = (3, 4, 5)  # the products of inertia in a flat tensor (xx, yy, zz, xy, xz, yz)


@dataclass(frozen=True)
class Source:
    """One error source: its ``name`` (a budget's row), what it is, the settings (key, value) that
    switch it off, and ``via``: the source whose motion it transmits (a path such as friction or
    the cable restraint makes no jitter without the base turning the joints), kept on in its
    alone-run and subtracted in power from it (``table``)."""

    name: str
    what: str
    off: tuple[tuple[str, Any], ...]
    via: str | None = None


def _nonzero(values: Any) -> bool:
    seq = values if isinstance(values, list | tuple) else [values]
    return any(float(v) != 0.0 for v in seq)


def _moves(profiles: Any, scenario: Any) -> bool:
    """Whether any of ``profiles`` (base-motion signals) is non-zero at a control step of the run:
    an axis given as 0 deg/s, or a profile that stays at 0, moves nothing and is no error source."""
    from gimbal_common.timebase import step_time

    times = [step_time(k, scenario.dt) for k in range(scenario.n_steps + 1)]
    return any(p.value(t) != 0.0 for p in profiles for t in times)


def error_sources(scenario: Any) -> list[Source]:
    """The error sources the scenario turns on, in the budget's order, each with its off settings."""
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.overrides import params_class

    spec = scenario.spec
    config = from_scenario(scenario, scenario.loops[0])
    plant, gyro = config.plant, config.gyro
    from gimbal_ws.common.memo import flat_defaults

    pickoff = {**flat_defaults(params_class("pickoff")), **scenario.overrides.get("pickoff", {})}
    base = spec.base
    motion_profiles = scenario.base_motion()
    turning = base.replay is not None or _moves(motion_profiles.omega_profiles, scenario)
    commanded = any(
        getattr(getattr(spec.commands, ch), k) is not None for ch in CHANNELS for k in ("rate", "angle")
    )
    out: list[Source] = []
    motion = (
        "base_motion_replay" if base.replay is not None else "base_angular_vibration" if turning else None
    )
    if base.replay is not None:
        out.append(Source("base_motion_replay", "the replayed base motion (rates and accelerations)",
                          (("base.replay", None),)))  # fmt: skip
    elif turning:
        out.append(Source("base_angular_vibration", "base angular rate (base.angular_rate)",
                          (("base.angular_rate", {}),)))  # fmt: skip
    linear = base.replay is not None or _moves(motion_profiles.linear_accel_profiles, scenario)
    unbalanced = [
        b for b in ("inner", "outer") if _nonzero(plant[f"{b}.cg_offset"]) and _nonzero(plant[f"{b}.mass"])
    ]
    if linear and unbalanced:
        out.append(Source("static_unbalance", "base linear vibration through the static unbalance (eq 15)",
                          tuple((f"plant.{b}.cg_offset", 0.0) for b in unbalanced)))  # fmt: skip
    products = [b for b in ("inner", "outer") if _nonzero([plant[f"{b}.inertia"][i] for i in _PRODUCTS])]
    if products and (turning or commanded):
        off = []
        for b in products:
            tensor = list(plant[f"{b}.inertia"])
            for i in _PRODUCTS:
                tensor[i] = 0.0
            off.append((f"plant.{b}.inertia", tensor))
        out.append(Source("dynamic_unbalance", "the products of inertia (cross-coupling torques)", tuple(off),
                          motion))  # fmt: skip
    friction = [
        (f"plant.motor.{j}.{kind}", 0.0)
        for j in CHANNELS for kind in ("viscous_friction", "coulomb_friction")
        if _nonzero(plant[f"motor.{j}.{kind}"])
    ]  # fmt: skip
    if friction:
        out.append(Source("friction", "the joints' viscous and Coulomb friction", tuple(friction), motion))
    cable = [
        (f"plant.cable.{j}.{kind}", 0.0) for j in CHANNELS for kind in ("stiffness", "damping")
        if _nonzero(plant[f"cable.{j}.{kind}"])
    ]  # fmt: skip
    if cable:
        out.append(Source("cable_restraint", "the cable restraint's spring and damper", tuple(cable), motion))
    structure = [
        (f"plant.structure.{j}.{kind}", "0 Hz" if kind == "frequency" else 0.0)
        for j in CHANNELS for kind in ("frequency", "damping_ratio", "stiffness", "damping")
        if _nonzero(plant[f"structure.{j}.{kind}"])
    ]  # fmt: skip
    if structure:
        out.append(Source("structural_mode", "the structural mode (payload on a torsional shaft)",
                          tuple(structure), motion))  # fmt: skip
    if spec.disturbance_torque.azimuth is not None or spec.disturbance_torque.elevation is not None:
        out.append(Source("external_torque", "the external disturbance torques (disturbance_torque)",
                          (("disturbance_torque", {}),)))  # fmt: skip
    for name, key, what, off in (
        ("gyro_arw", "arw_deg_per_sqrt_h", "the gyro's angle random walk", 0.0),
        ("gyro_bias_instability", "bias_instability.sigma_dps", "the gyro's bias instability", 0.0),
        ("gyro_bias", "bias_dps", "the gyro's constant bias", [0.0, 0.0, 0.0]),
        ("gyro_scale_factor", "scale_factor_error", "the gyro's scale-factor error", [0.0, 0.0, 0.0]),
        ("gyro_quantization", "quantization_dps", "the gyro's output quantization", 0.0),
    ):
        on = _nonzero(gyro[key]) and (
            name != "gyro_bias_instability" or gyro["bias_instability.model"] != "none"
        )
        if on:
            out.append(Source(name, what, ((f"gyro.{key}", off),)))
    if "cascade" in scenario.loops:
        for name, key, what in (
            ("pickoff_noise", "noise_dps", "the rate pick-off's noise (cascade inner loop)"),
            ("pickoff_quantization", "quantization_dps", "the rate pick-off's quantization"),
        ):
            if _nonzero(pickoff[key]):
                out.append(Source(name, what, ((f"pickoff.{key}", 0.0),)))
    out += delay_sources(scenario, motion)
    return out


def delay_sources(scenario: Any, motion: str | None) -> list[Source]:
    """The transport delays the scenario sets (``delays:`` or the overrides; the pick-off's in cascade
    runs only), each off with ``delays.<field>`` removed and its parameters 0. A delay is a path, as
    friction is: it makes no jitter alone but lets the base motion reach the LOS (``via``)."""
    from gimbal_ws.scenario.loader import DELAY_PARAMETERS

    resolved = scenario.resolved_overrides(scenario.loops[0])
    out = []
    for name, what in (
        ("gyro", "the gyro output's transport delay"),
        ("pickoff", "the rate pick-off's transport delay (cascade inner loop)"),
        ("voltage", "the drive's transport delay of the voltage command"),
    ):
        if name == "pickoff" and "cascade" not in scenario.loops:
            continue
        keys = [(section, key) for section, key in DELAY_PARAMETERS[name].values()]
        on = [(section, key) for section, key in keys if _nonzero(resolved[section].get(key, 0))]
        if on:
            off = ((f"delays.{name}", None), *((f"{section}.{key}", 0) for section, key in on))
            out.append(Source(f"{name}_delay", what, off, motion))
    return out


def loop_elements(scenario: Any) -> list[Source]:
    """The loop elements the scenario turns on (the loop filters, per channel), each with the
    settings that switch it off."""
    from gimbal_ws.rundata.runconfig import from_scenario

    controller = from_scenario(scenario, scenario.loops[0]).controller
    out = []
    for ch in CHANNELS:
        for kind, what in (("notch", "notch"), ("lowpass", "low-pass")):
            key = f"{ch}.{kind}.enabled"
            if controller.get(key):
                out.append(Source(f"{ch}_{kind}", f"the {ch} {what} filter", ((f"controller.{key}", False),)))
    return out


def select(sources: list[Source], names: list[str] | None) -> list[Source]:
    """The sources named (all when None); an unknown name is a UserError naming the known ones."""
    if not names:
        return sources
    known = {s.name: s for s in sources}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UserError(
            f"--sources: unknown source {', '.join(map(repr, unknown))} (this scenario's: "
            f"{', '.join(known) or 'none'})"
        )
    return [known[n] for n in names]


def parse_requirement(text: Any, where: str) -> float:
    """A jitter requirement (an angle with its unit, > 0) in µrad; UserError otherwise."""
    return units.positive(text, units.ANGLE, where, 'an RMS jitter, e.g. "50 urad"') * 1e6


@dataclass(frozen=True)
class Case:
    """One run of the budget: ``label`` (a source's name, ALL, NONE or ``without <element>``),
    ``kind`` (total, source, floor, loop_element, or motion: a path's motion alone, not itself
    budgeted), its settings (key, value), and ``minus``: the label of the case whose power is
    subtracted from this one's (a path's motion)."""

    label: str
    kind: str
    settings: tuple[tuple[str, Any], ...]
    minus: str | None = None


def cases(sources: list[Source], elements: list[Source], every: list[Source]) -> list[Case]:
    """All on; each of ``sources`` alone (every other of ``every`` off, but for the motion a path
    transmits: ``Source.via``); the motions of paths not budgeted themselves, alone; none; each
    loop element off."""
    off = {s.name: s.off for s in every}

    def alone(*names: str | None) -> tuple[tuple[str, Any], ...]:
        return tuple(kv for n, o in off.items() if n not in names for kv in o)

    out = [Case(ALL, "total", ())]
    for s in sources:
        out.append(Case(s.name, "source", alone(s.name, s.via), s.via))
    budgeted = {s.name for s in sources}
    for via in dict.fromkeys(s.via for s in sources if s.via is not None and s.via not in budgeted):
        out.append(Case(via, "motion", alone(via)))
    out.append(Case(NONE, "floor", alone()))
    out += [Case(f"without {e.name}", "loop_element", e.off) for e in elements]
    return out


@dataclass
class BudgetStudy(Study):
    """A study whose run i is ``cases[i]`` over the scenario (its own seeds: every case draws the
    same noise), for gimbal_ws.study.execute (run_study: in-process or on Dask)."""

    cases: list[Case] = field(default_factory=list)

    @property
    def n_runs(self) -> int:
        return len(self.cases)

    @property
    def keys(self) -> list[str]:
        return []

    @property
    def fingerprint(self) -> str:
        h = hashlib.sha256(self.scenario_text.encode())
        h.update(json.dumps([(c.label, c.settings) for c in self.cases], default=str).encode())
        h.update(json.dumps(self.loops).encode())
        return h.hexdigest()[:16]

    def run_settings(self, index: int) -> tuple[int, list[st.Setting], dict[str, Any]]:
        src = f"budget case {self.cases[index].label}"
        return 0, [*self.fixed, *(st.Setting(k, v, src) for k, v in self.cases[index].settings)], {}


def budget_study(scenario: Any, loops: list[str], sources: list[Source], every: list[Source]) -> BudgetStudy:
    """The budget's runs of ``scenario`` (loaded from its file) over ``loops``."""
    path = Path(scenario.path)
    elements = loop_elements(scenario)
    return BudgetStudy(
        name=f"budget_{scenario.name}", path=path, text=scenario.text, scenario_path=path,
        scenario_text=path.read_text(encoding="utf-8"), loops=loops, seed=0, fixed=[],
        cases=cases(sources, elements, every),
    )  # fmt: skip


# --- the table -----------------------------------------------------------------------------------


def table(frame: Any, study: BudgetStudy, channels: list[str]) -> dict[str, list[dict[str, Any]]]:
    """Per loop, the budget's rows: each case's jitter per channel (µrad RMS), the root sum square of
    the alone-runs, and each source's shares: ``<ch>_of_total_pct`` (its jitter over the all-on
    run's), ``<ch>_share_pct`` (its µrad² over the alone-runs' sum of squares) and ``share_pct``
    (the same over both channels)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for loop in study.loops:
        sub = frame[frame["loop"] == loop].set_index("run")
        rows = []
        for i, case in enumerate(study.cases):
            row: dict[str, Any] = {"source": case.label, "kind": case.kind}
            for ch in channels:
                row[f"{ch}_jitter_urad"] = float(sub.loc[i, f"{ch}.{JITTER}"]) if i in sub.index else math.nan
            row["status"] = str(sub.loc[i, "status"]) if i in sub.index else "missing"
            row["error"] = str(sub.loc[i, "error"]) if i in sub.index else ""
            rows.append(row)
        by_label = {c.label: r for c, r in zip(study.cases, rows, strict=True)}
        for r in rows:
            for ch in channels:
                r[f"{ch}_run_jitter_urad"] = r[f"{ch}_jitter_urad"]
        for case, r in zip(study.cases, rows, strict=True):
            for ch in channels:  # a path: its run's power less its motion's alone
                run = r[f"{ch}_run_jitter_urad"]
                if case.minus is not None:
                    base = by_label[case.minus][f"{ch}_run_jitter_urad"]
                    r[f"{ch}_jitter_urad"] = math.sqrt(max(0.0, run * run - base * base))
        alone = [r for r in rows if r["kind"] == "source"]
        total = rows[0]
        rss = {"source": "root sum square of the alone-runs", "kind": "rss", "status": "ok", "error": ""}
        for ch in channels:
            rss[f"{ch}_jitter_urad"] = rss[f"{ch}_run_jitter_urad"] = math.sqrt(
                sum(r[f"{ch}_jitter_urad"] ** 2 for r in alone)
            )
        both = sum(rss[f"{ch}_jitter_urad"] ** 2 for ch in channels)
        for r in rows + [rss]:
            for ch in channels:
                j = r[f"{ch}_jitter_urad"]
                t, s2 = total[f"{ch}_jitter_urad"], rss[f"{ch}_jitter_urad"] ** 2
                r[f"{ch}_of_total_pct"] = 100.0 * j / t if t > 0 else math.nan
                r[f"{ch}_share_pct"] = (
                    100.0 * j * j / s2 if r["kind"] in ("source", "rss") and s2 > 0 else math.nan
                )
            r["share_pct"] = (
                100.0 * sum(r[f"{ch}_jitter_urad"] ** 2 for ch in channels) / both
                if r["kind"] in ("source", "rss") and both > 0 else math.nan
            )  # fmt: skip
        rows.insert(1 + len(alone), rss)
        out[loop] = rows
    return out


def verdicts(rows: list[dict[str, Any]], channels: list[str], requirement: float | None) -> list[str]:
    """The requirement's verdict per channel on the all-on run (and on the RSS): lines of text."""
    if requirement is None:
        return []
    total = next(r for r in rows if r["kind"] == "total")
    rss = next(r for r in rows if r["kind"] == "rss")
    lines = []
    for ch in channels:
        j, s = total[f"{ch}_jitter_urad"], rss[f"{ch}_jitter_urad"]
        word = "PASS" if j <= requirement else "FAIL"
        lines.append(f"{ch}: {word}: {j:.3g} µrad RMS (all sources on) against {requirement:.3g} µrad "
                     f"(root sum square of the alone-runs {s:.3g} µrad)")  # fmt: skip
    return lines


def dependence_note(rows: list[dict[str, Any]], channels: list[str], tolerance: float = 0.05) -> list[str]:
    """Where the RSS of the alone-runs differs from the all-on run by more than ``tolerance``
    (relative), a line saying so and why."""
    total = next(r for r in rows if r["kind"] == "total")
    rss = next(r for r in rows if r["kind"] == "rss")
    out = []
    for ch in channels:
        j, s = total[f"{ch}_jitter_urad"], rss[f"{ch}_jitter_urad"]
        if j > 0 and abs(s - j) > tolerance * j:
            out.append(
                f"{ch}: the root sum square ({s:.3g} µrad) differs from the all-on run ({j:.3g} µrad) by "
                f"{100 * (s - j) / j:+.0f} %: the sources are not independent through the loops (they "
                "share the loop's nonlinearities, friction and saturation, and correlated base motion "
                "reaches the LOS through several of them at once), so their powers do not simply add."
            )
    return out


def markdown(rows: list[dict[str, Any]], channels: list[str], loop: str, scenario: str,
             requirement: float | None, sources: list[Source], elements: list[Source]) -> str:  # fmt: skip
    """budget.md's section of one loop: the table, the RSS beside the all-on run, the verdict."""
    head = ["source", *(f"{ch} µrad RMS" for ch in channels), *(f"{ch} % of total" for ch in channels),
            "µrad² share %"]  # fmt: skip
    lines = [f"## {scenario}, {loop} loop", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def num(x: float, fmt: str) -> str:
        return "–" if not math.isfinite(x) else format(x, fmt)

    vias = {s.name: s.via for s in sources}
    for r in rows:
        if r["kind"] == "loop_element":
            continue
        name = f"**{r['source']}**" if r["kind"] in ("total", "rss") else r["source"]
        via = vias.get(r["source"])
        if via:
            name += f" (through {via})"
        if r["kind"] == "motion":
            name += " (the motion alone, for its paths)"
        if r["status"] != "ok":
            name += f" ({r['status']})"
        cells = [
            name, *(num(r[f"{ch}_jitter_urad"], ".3g") for ch in channels),
            *(num(r[f"{ch}_of_total_pct"], ".1f") for ch in channels), num(r["share_pct"], ".1f"),
        ]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    what = {s.name: s.what for s in sources}
    lines += [f"- {n}: {w}" for n, w in what.items()]
    if any(vias.values()):
        lines.append(
            "- a path (through a motion): its run keeps that motion on; its row is the run's power "
            "less the motion's alone, sqrt(J_run² − J_motion²)"
        )
    lines.append(f"- {NONE}: every listed source off (the floor: what the loop does with none of them)")
    loop_rows = [r for r in rows if r["kind"] == "loop_element"]
    if loop_rows:
        lines += [
            "",
            "Loop elements (not sources: alone they make no jitter), the all-on run without each:",
            "",
        ]
        for r, e in zip(loop_rows, elements, strict=True):
            vals = ", ".join(f"{ch} {num(r[f'{ch}_jitter_urad'], '.3g')} µrad" for ch in channels)
            lines.append(f"- {r['source']} ({e.what} off): {vals}")
    notes = dependence_note(rows, channels)
    if not notes:
        notes = ["The root sum square of the alone-runs matches the all-on run within 5 % on every channel: "
                 "the sources add as independent powers."]  # fmt: skip
    lines += ["", *notes]
    verdict = verdicts(rows, channels, requirement)
    if verdict:
        lines += ["", "Requirement:", "", *(f"- {v}" for v in verdict)]
    return "\n".join(lines) + "\n"


def chart(rows: list[dict[str, Any]], channels: list[str], path: Path, title: str,
          requirement: float | None) -> None:  # fmt: skip
    """A horizontal bar chart of each source's jitter per channel, the all-on run and the RSS."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    shown = [r for r in rows if r["kind"] in ("total", "rss", "source")]
    y = np.arange(len(shown))
    height = 0.8 / max(1, len(channels))
    fig, ax = plt.subplots(figsize=(8, 1.2 + 0.45 * len(shown)))
    for k, ch in enumerate(channels):
        ax.barh(y + k * height, [r[f"{ch}_jitter_urad"] for r in shown], height, label=ch)
    if requirement is not None:
        ax.axvline(requirement, color="k", linestyle="--", label=f"requirement {requirement:.3g} µrad")
    ax.set_yticks(y + 0.4 - height / 2, [r["source"] for r in shown])
    ax.invert_yaxis()
    ax.set_xlabel("LOS jitter, µrad RMS")
    ax.set_title(title)
    ax.legend(loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
