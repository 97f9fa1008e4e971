"""Load and validate scenario files; every user mistake becomes one ``UserError`` line:

``<file>:<line>: <field.path>: <what was expected>``

and a file's every mistake is reported at once, one line each (``ScenarioError.errors``): all the
schema's, or, once the schema holds, all the checks across fields (duration, commands, faults,
overrides, base motion).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_common.names import CHANNELS, LOOPS, loops_of
from gimbal_common.timebase import period_s
from gimbal_plant.base import BaseMotion, CommandProfile, DisturbanceTorque
from gimbal_plant.kinematics import stabilized_joint_rates
from gimbal_plant.params import PlantParams
from gimbal_plant.profiles import Constant

from gimbal_ws.common import memo
from gimbal_ws.common.catalog import PAPER_SCENARIOS, REPO, SCENARIO_DIR  # noqa: F401 (re-exported)
from gimbal_ws.common.errors import UserError
from gimbal_ws.scenario import overrides as ovr
from gimbal_ws.scenario import replay, units
from gimbal_ws.scenario import settings as st
from gimbal_ws.scenario.events import timed_events
from gimbal_ws.scenario.schema import GYRO_AXES, SCHEMA_VERSION, ScenarioSpec
from gimbal_ws.scenario.strict import FieldError, parse_yaml, raise_all, read_text, validate
from gimbal_ws.scenario.yamlsrc import format_path, line_of


class ScenarioError(FieldError):
    """A scenario file refused: ``file``, ``line`` (or None), ``field`` (dotted path), ``expected``;
    ``errors``: every mistake found in it, one line each."""


@dataclass
class Scenario:
    """A validated scenario: the schema model, the raw text, resolved SI core objects."""

    spec: ScenarioSpec
    text: str
    path: Path | None
    overrides: dict[str, dict[str, Any]]  # section -> {flat name: value}, as written
    _base: BaseMotion = field(repr=False)
    # the parameters ``delays:`` sets, in samples: section -> {flat name: count} (DELAY_PARAMETERS)
    delays: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def duration(self) -> float:
        return self.spec.duration

    @property
    def dt(self) -> float:
        return period_s(self.spec.control_rate)

    @property
    def n_steps(self) -> int:
        return round(self.spec.duration * self.spec.control_rate)

    @property
    def loops(self) -> list[str]:
        """Loops to run: ['traditional', 'cascade'] for ``loop: both``."""
        return loops_of(self.spec.loop)

    @property
    def kind(self) -> str:
        """``rate`` (stabilization runs) or ``angle`` (tracking runs): what the metrics judge."""
        return "angle" if self.spec.mode == "tracking" else "rate"

    def base_motion(self) -> BaseMotion:
        return self._base

    def commands(self) -> CommandProfile:
        """Per channel: the given profile, or zero when the channel has no command."""
        c = self.spec.commands
        if self.spec.mode == "tracking":
            el = c.elevation.angle.signal() if c.elevation.angle else Constant(0.0)
            az = c.azimuth.angle.signal() if c.azimuth.angle else Constant(0.0)
            return CommandProfile(angle_el=el, angle_az=az)
        el = c.elevation.rate.signal() if c.elevation.rate else Constant(0.0)
        az = c.azimuth.rate.signal() if c.azimuth.rate else Constant(0.0)
        return CommandProfile(rate_el=el, rate_az=az)

    def disturbance_torque(self) -> DisturbanceTorque:
        """The external disturbance torques on the joints (none unless ``disturbance_torque:``)."""
        d = self.spec.disturbance_torque
        return DisturbanceTorque(
            d.azimuth.signal() if d.azimuth else None, d.elevation.signal() if d.elevation else None
        )

    def resolved_overrides(self, loop: str) -> dict[str, dict[str, Any]]:
        """Overrides plus what the scenario's own fields set (loop, mode, inner feedback, seeds)."""
        if loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
        out = {k: dict(v) for k, v in self.overrides.items()}
        for section, values in self.delays.items():
            out[section].update(values)
        out["controller"].update(structure=loop, mode=self.spec.mode)
        if self.spec.inner_feedback is not None:
            out["controller"]["inner_feedback"] = self.spec.inner_feedback
            out["pickoff"]["source"] = self.spec.inner_feedback
        return out

    def fault_specs(self) -> list[dict[str, Any]]:
        """The scenario's faults as gimbal_common.faults specs (SI): RunConfig.faults."""
        return [f.to_spec() for f in self.spec.faults]

    def motion_spec(self) -> dict[str, Any]:
        """JSON-able {base, commands} in SI: the base_motion_node's ``motion`` parameter."""
        return {"base": self._base.to_spec(), "commands": self.commands().to_spec()}


def load_scenario(path: str | Path, settings: list[st.Setting] | None = None) -> Scenario:
    """Load and validate a scenario file, with ``settings`` (``--set KEY=VALUE``) applied."""
    path = Path(path)
    text = read_text(path, ScenarioError)
    return load_scenario_text(text, source=str(path), base_dir=path.parent, path=path, settings=settings)


def parse_scenario_text(text: str, source: str = "<text>") -> tuple[Any, dict]:
    """The YAML data of a scenario and its {field path: line} map (a YAML error is a ScenarioError)."""
    return parse_yaml(text, source, ScenarioError)


def load_scenario_text(
    text: str,
    source: str = "<text>",
    base_dir: Path | None = None,
    path: Path | None = None,
    settings: list[st.Setting] | None = None,
) -> Scenario:
    """Validate scenario YAML ``text``; relative replay paths resolve against ``base_dir``."""
    data, lines = parse_scenario_text(text, source)
    return load_scenario_data(data, lines, text, source, base_dir, path, settings)


def load_scenario_data(
    data: Any,
    lines: dict,
    text: str,
    source: str = "<text>",
    base_dir: Path | None = None,
    path: Path | None = None,
    settings: list[st.Setting] | None = None,
) -> Scenario:
    """Validate parsed scenario ``data`` (from ``parse_scenario_text``) with ``settings`` applied;
    a mistake in a setting names the setting (its file and line, or ``--set KEY=VALUE``)."""
    origins: dict = {}
    if settings:
        data, origins = st.apply(data, settings)
        text = _effective_text(data, source, settings)

    def fail(loc: tuple, message: str) -> ScenarioError:
        s = st.origin_of(origins, loc)
        if s is not None:
            exact = tuple(loc) == st.data_path(s.key)[: len(loc)]
            return ScenarioError(s.source, s.line, s.key if exact else format_path(loc), message)
        inside = [o for path, o in origins.items() if tuple(path[: len(loc)]) == tuple(loc)]
        if inside:  # a rule over a whole section that a setting took part in
            message += " (with " + ", ".join(f"{o.key} = {o.value!r} from {o.source}" + (
                f":{o.line}" if o.line else "") for o in inside) + ")"  # fmt: skip
        return ScenarioError(source, line_of(lines, loc), format_path(loc), message)

    if data is None:
        raise ScenarioError(source, None, "", "empty file: expected a mapping with 'version: 1', name, ...")
    if not isinstance(data, dict):
        raise ScenarioError(
            source, 1, "", f"the top level must be a mapping (version: 1, ...); got a {type(data).__name__}"
        )
    spec = validate(ScenarioSpec, data, lines, SCHEMA_VERSION, fail)

    found = _semantic_checks(spec, fail)
    found += _events_after_end(spec, fail, origins, lambda loc: f"{source}:{line_of(lines, loc)}")
    resolved: dict[str, dict[str, Any]] = {}
    for section in ovr.SECTIONS:
        tree = getattr(spec.overrides, section)
        try:
            resolved[section] = ovr.check_section(section, ovr.with_paths(section, tree))
        except ovr.OverrideError as exc:
            found.append(fail(exc.path, exc.message))
    if "controller" in resolved:
        found += _controller_rate_checks(spec, resolved["controller"], fail)
    delays, refused = _delay_samples(spec, resolved, fail)
    found += refused
    plant = _plant_params(resolved, delays) if "plant" in resolved and not refused else None
    if plant is not None:
        found += _plant_rate_checks(spec, plant, fail)
    try:
        base = _base_motion(spec, base_dir or Path.cwd(), fail)
        if spec.start == "stabilized" and plant is not None:
            _check_stabilized_start(plant, base, fail)
    except ScenarioError as exc:
        found.append(exc)
    if found:  # in file order (a setting's own file or --set first)
        raise_all(sorted(found, key=lambda e: (e.file == source, e.line or 0)))
    return Scenario(spec=spec, text=text, path=path, overrides=resolved, _base=base, delays=delays)


def load_scenario_set(paths: Iterable[str | Path]) -> list[Scenario]:
    """Load files and directories (every ``*.yaml`` in a directory, sorted); names must be unique."""
    out: list[Scenario] = []
    for p in paths:
        p = Path(p)
        files = list_scenarios(p) if p.is_dir() else [p]
        out.extend(load_scenario(f) for f in files)
    seen: dict[str, Path | None] = {}
    for sc in out:
        if sc.name in seen:
            raise UserError(f"{sc.path}: name: scenario name '{sc.name}' is also used by {seen[sc.name]}")
        seen[sc.name] = sc.path
    return out


def list_scenarios(directory: str | Path = SCENARIO_DIR) -> list[Path]:
    directory = Path(directory)
    if not directory.is_dir():
        raise UserError(f"{directory}: not a directory of scenarios")
    return sorted(directory.glob("*.yaml"))


def paper_scenario_paths(directory: str | Path = SCENARIO_DIR) -> list[Path]:
    """The paper's runs (DESIGN names), in order; a missing one is a UserError."""
    paths = [Path(directory) / f"{name}.yaml" for name in PAPER_SCENARIOS]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        raise UserError(f"{directory}: missing paper scenarios: {', '.join(missing)}")
    return paths


def _effective_text(data: Any, source: str, settings: list[st.Setting]) -> str:
    """The scenario as run: the file's data with the settings applied, as YAML (recorded as the
    run's scenario text, so a recording says exactly what ran)."""
    from gimbal_common import yamltext

    head = f"# {source}, with settings:\n" + "".join(f"#   {s.key} = {s.value!r}\n" for s in settings)
    return head + yamltext.dump(data, sort_keys=False, allow_unicode=True)


# --- semantic checks and resolution ---------------------------------------------------------------


def _controller_rate_checks(
    spec: ScenarioSpec, controller: dict[str, Any], fail: Callable[[tuple, str], ScenarioError]
) -> list[ScenarioError]:
    """The controller's loop filters against the control rate (a centre or cutoff at or above the
    Nyquist frequency is refused where it is written, else at control_rate)."""
    if not any(".notch." in k or ".lowpass." in k for k in controller):
        return []
    try:
        from gimbal_control.controller import GimbalController
        from gimbal_control.params import ControllerParams
    except ImportError:  # the core package is missing: only the value types are checked
        return []
    controller_params = ControllerParams.from_flat({**memo.flat_defaults(ControllerParams), **controller})
    try:
        GimbalController(controller_params, 1.0 / spec.control_rate)
    except ValueError as exc:
        return [_rate_refusal("controller", exc, spec, fail)]
    return []


def _rate_refusal(
    section: str, exc: ValueError, spec: ScenarioSpec, fail: Callable[[tuple, str], ScenarioError]
) -> ScenarioError:
    """A ``section`` parameter refused against the control rate (``exc``: a ParameterError of its
    field and rule), where the file writes it: at the override of that parameter, or of the part it
    names (``limits.elevation``: its first override written), else at control_rate."""
    field, rule = getattr(exc, "field", ""), getattr(exc, "rule", str(exc))
    paths = ovr.with_paths(section, getattr(spec.overrides, section))
    if field in paths:
        return fail(paths[field][1], rule)
    within = [path for name, (_, path) in paths.items() if name.startswith(f"{field}.")]
    if within:
        return fail(within[0], f"{field}: {rule}")
    return fail(("control_rate",), f"overrides.{section}.{field}: {rule}")


def _plant_params(resolved: dict[str, dict[str, Any]], delays: dict[str, dict[str, int]]) -> PlantParams:
    """The run's plant parameters: the defaults, the overrides and the drive delays ``delays:`` sets
    (as gimbal_ws.rundata.runconfig.from_scenario gives the plant, but a stabilized start's rates)."""
    return memo.params(
        PlantParams,
        {**memo.flat_defaults(PlantParams), **resolved["plant"], **delays.get("plant", {})},
        "plant",
    )


def _plant_rate_checks(
    spec: ScenarioSpec, plant: PlantParams, fail: Callable[[tuple, str], ScenarioError]
) -> list[ScenarioError]:
    """The plant's substep against its stiffest spring-damper (gimbal_plant.plant.checked_substep,
    the check the plant makes as it is built): refused where the part it names is written in the
    overrides (``limits.elevation``, ``cable.azimuth``, ``structure.elevation``), else at
    control_rate."""
    from gimbal_plant.plant import checked_substep

    try:
        checked_substep(plant, period_s(spec.control_rate))
    except ValueError as exc:
        return [_rate_refusal("plant", exc, spec, fail)]
    return []


def _check_stabilized_start(
    plant: PlantParams, base: BaseMotion, fail: Callable[[tuple, str], ScenarioError]
) -> None:
    """``start: stabilized`` needs joint rates that hold the LOS still from the plant's initial angles
    on the base's rate at t = 0 (gimbal_plant.kinematics.stabilized_joint_rates, which the run's
    configuration then computes: gimbal_ws.rundata.runconfig.from_scenario); refused at ``start``
    where they are undefined (gimbal lock)."""
    ini = plant.initial
    try:
        stabilized_joint_rates(ini.azimuth, ini.elevation, base.sample(0.0).omega)
    except ValueError as exc:
        raise fail(("start",), f"stabilized: {exc}: initial.elevation is {ini.elevation:g} rad") from None


# What each field of ``delays:`` sets, per axis: (overrides section, flat parameter name), in samples
DELAY_PARAMETERS: dict[str, dict[str, tuple[str, str]]] = {
    "gyro": {a: ("gyro", f"delay_samples.{a}") for a in GYRO_AXES},
    "pickoff": {j: ("pickoff", f"delay_samples.{j}") for j in CHANNELS},
    "voltage": {j: ("plant", f"motor.{j}.voltage_delay_samples") for j in CHANNELS},
}


def _delay_samples(
    spec: ScenarioSpec, resolved: dict[str, dict[str, Any]], fail: Callable[[tuple, str], ScenarioError]
) -> tuple[dict[str, dict[str, int]], list[ScenarioError]]:
    """The parameters ``delays:`` sets ({section: {name: samples}}) and its mistakes, one line per
    field: a delay must be a whole number of samples of the control rate (a delay between samples
    would interpolate: a filter, not a delay) and set no parameter the overrides set too."""
    out: dict[str, dict[str, int]] = {}
    found: list[ScenarioError] = []
    rate = spec.control_rate
    for name, params in DELAY_PARAMETERS.items():
        given = getattr(spec.delays, name) or {}
        wrong = {}
        for axis, (value, unit) in given.items():
            count = value if unit == units.SAMPLES else value * rate
            n = round(count)
            if abs(count - n) > 1e-9 * max(1.0, count):
                wrong.setdefault((value, unit), []).append(axis)
                continue
            section, key = params[axis]
            if key in resolved.get(section, {}):
                twice = f"overrides.{section}.{key} sets this delay too: give it once, here"
                found.append(fail(("delays", name), twice))
                continue
            out.setdefault(section, {})[key] = n
        for (value, unit), axes in wrong.items():
            where = "" if len(axes) == len(params) else f"{', '.join(axes)}: "
            found.append(fail(("delays", name), where + _not_whole(value, unit, rate)))
    return out, found


def _not_whole(value: float, unit: str, rate: float) -> str:
    """Why a delay that is not a whole number of samples at ``rate`` is refused, with the nearest."""
    if unit == units.SAMPLES:
        lo = math.floor(value)
        return f"{value:g} samples is not a whole number of samples: {lo} or {lo + 1}"
    lo, dt_ms = math.floor(value * rate), 1e3 / rate
    return (
        f"{value * 1e3:g} ms is not a whole number of samples at {rate:g} Hz ({dt_ms:g} ms a sample):"
        f" the nearest are {lo} sample{'' if lo == 1 else 's'} ({lo * dt_ms:g} ms) and {lo + 1}"
        f" ({(lo + 1) * dt_ms:g} ms); a"
        " delay between samples would interpolate, a filter, not a delay"
    )


def _semantic_checks(spec: ScenarioSpec, fail: Callable[[tuple, str], ScenarioError]) -> list[ScenarioError]:
    """The rules across fields, every one broken (the schema holds)."""
    found: list[ScenarioError] = []
    steps = spec.duration * spec.control_rate
    if not 10 <= steps <= 10_000_000:
        found.append(
            fail(("duration",), f"duration x control_rate = {steps:g} steps; must be between 10 and 1e7")
        )
    elif abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        found.append(fail(("duration",), f"{spec.duration:g} s is not a whole number of control periods"))
    for name in CHANNELS:
        ch = getattr(spec.commands, name)
        if spec.mode == "stabilization" and ch.angle is not None:
            found.append(fail(("commands", name, "angle"), "angle commands need 'mode: tracking'"))
        if spec.mode == "tracking" and ch.rate is not None:
            found.append(
                fail(("commands", name, "rate"), "a tracking run ('mode: tracking') takes angle commands")
            )
    if spec.inner_feedback is not None and spec.loop == "traditional":
        found.append(fail(("inner_feedback",), "only the cascade loop has an inner loop: remove it"))
    killed = False
    for i, f in enumerate(spec.faults):
        if f.kind == "node_kill":
            if killed:
                found.append(
                    fail(("faults", i, "kind"), "one node_kill per scenario (the run fails at the first)")
                )
            killed = True
    return found


def _events_after_end(
    spec: ScenarioSpec,
    fail: Callable[[tuple, str], ScenarioError],
    origins: dict,
    where: Callable[[tuple], str],
) -> list[ScenarioError]:
    """Every timed event starting at or after the run's end (it would never happen), at its line; the
    duration's setting's mistake where a setting (``origins``) moved the end before an event of the
    file (``where``: the file and line of a field path)."""
    end = spec.duration
    moved = st.origin_of(origins, ("duration",)) is not None
    found = []
    for loc, t in timed_events(spec):
        if t < end:
            continue
        if moved and st.origin_of(origins, loc) is None:
            path = format_path(loc)
            found.append(
                fail(("duration",), f"{end:g} s ends the run before {path} ({t:g} s at {where(loc)})")
            )
        else:
            found.append(
                fail(loc, f"{t:g} s is not before the run's end (duration {end:g} s): it would never happen")
            )
    return found


def _base_motion(spec: ScenarioSpec, base_dir: Path, fail) -> BaseMotion:
    b = spec.base
    if b.replay is None:
        return BaseMotion(
            [p.signal() if p else None for p in (b.angular_rate.i, b.angular_rate.j, b.angular_rate.k)],
            [p.signal() if p else None for p in (b.linear_accel.i, b.linear_accel.j, b.linear_accel.k)],
        )
    r = b.replay
    key = "csv" if r.csv is not None else "mcap"
    file = base_dir / (r.csv or r.mcap or "")
    try:
        if r.csv is not None:
            log = replay.read_imu_csv(file)
            omega_scale = units.parse_unit(r.angular_velocity_unit)[1]
            accel_scale = units.parse_unit(r.linear_acceleration_unit)[1]
        else:
            log = replay.read_imu_mcap(file, r.topic or "")
            omega_scale = accel_scale = 1.0
        return replay.motion_from_log(
            log,
            omega_scale=omega_scale,
            accel_scale=accel_scale,
            frame=r.frame,
            start=r.start,
            duration=spec.duration,
            source=str(file),
        )
    except replay.ReplayError as exc:
        raise fail(("base", "replay", key), str(exc)) from None
