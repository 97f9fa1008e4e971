"""Faults as scenario features (docs/scenarios.md#faults): what fails, from when, for how long.

The one home of a fault's timing and of the per-step *fault row* (F_* layout) that the engine's loop
(gimbal_ws.engine.steploop, a row per step) and the nodes (each computing the row of the step it is at)
apply through the same kernels (gimbal_sensors.kernels.faulty_gyro_output,
gimbal_plant.kernels.faulty_voltage, the pick-off's zero in steploop and the controller node), so the
engine and the lockstep graph agree bit for bit. No rclpy.

Kinds:
  gyro_stuck       the gyro's output holds its last value (the filter runs on underneath)
  gyro_bias        a bias step ``bias`` [r, e, d] rad/s added to the gyro's output
  gyro_noise       a noise burst: white noise of ``sigma`` rad/s added to the gyro's output, drawn
                   per sample from (seed, step) so every process draws the same numbers
  gyro_dropout     the gyro sends no samples (its filter runs on underneath): the controller holds
                   the last sample it had, and once that is older than its timeout it skips the
                   step (integrators held, no command sent: the plant holds the last voltage, then
                   its watchdog applies 0 V; gimbal_common.timeouts)
  pickoff_failure  the rate pick-off reads 0 (the cascade's inner loop loses its feedback)
  motor_open       the ``joints``' armature circuits open: no current, no torque
  command_loss     the ``joints``' voltage commands are lost: the drive applies 0 V
  stuck_rotor      the ``joints`` are held at the angle they had when the fault began: a two-sided
                   spring-damper (the joint's hard-stop stiffness and damping) about that angle
                   reacts the torque (gimbal_plant.kernels.clamp_torque, docs/model.md)
  node_kill        ``node`` is killed (SIGKILL) at ``start`` (graph only: the engine has no nodes)
A fault is active for start <= t_k < start + duration (duration None: to the end of the run).
"""

from __future__ import annotations

import json
import math
import random
from dataclasses import dataclass
from typing import Any

from gimbal_common.timebase import step_time
from gimbal_common.timeouts import GYRO_TIMEOUT_PERIODS, WATCHDOG_PERIODS, command_starved, input_stale

KINDS = (
    "gyro_stuck",
    "gyro_bias",
    "gyro_noise",
    "pickoff_failure",
    "motor_open",
    "command_loss",
    "gyro_dropout",
    "stuck_rotor",
    "node_kill",
)
JOINTS = ("azimuth", "elevation")
APPLIED_BY = {  # which node of the graph applies each kind (and says so on /diagnostics)
    "gyro": ("gyro_stuck", "gyro_bias", "gyro_noise", "gyro_dropout"),
    "controller": ("pickoff_failure",),
    "plant": ("motor_open", "command_loss", "stuck_rotor"),
}
KILLABLE = ("plant", "base_motion", "gyro", "controller", "recorder")

# the fault row of one step
F_GYRO_STUCK = 0  # 1.0: the gyro's output holds its previous value
F_GYRO_ADD = 1  # 3 floats (r, e, d), rad/s: added to the gyro's output (bias steps, noise bursts)
F_PICKOFF_FAIL = 4  # 1.0: the pick-off reads 0 on both joints
F_OPEN_AZ, F_OPEN_EL = 5, 6  # 1.0: the joint's armature circuit is open
F_LOSS_AZ, F_LOSS_EL = 7, 8  # 1.0: the joint's voltage command is lost
F_GYRO_DROP = 9  # 1.0: the gyro's sample of this step is not sent
F_STUCK_AZ, F_STUCK_EL = 10, 11  # 1.0: the joint's rotor is stuck (held at its angle)
N_FAULT = 12
NO_FAULT = (0.0,) * N_FAULT
JOINT_FLAGS = {  # the per-joint kinds: their (azimuth, elevation) columns
    "motor_open": (F_OPEN_AZ, F_OPEN_EL),
    "command_loss": (F_LOSS_AZ, F_LOSS_EL),
    "stuck_rotor": (F_STUCK_AZ, F_STUCK_EL),
}


@dataclass(frozen=True)
class Fault:
    kind: str
    start: float  # s
    duration: float | None = None  # s; None: to the end of the run
    joints: tuple[str, ...] = JOINTS  # motor_open, command_loss, stuck_rotor
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # gyro_bias, rad/s (r, e, d)
    sigma: float = 0.0  # gyro_noise, rad/s
    seed: int = 0  # gyro_noise
    node: str = ""  # node_kill

    def active(self, t: float) -> bool:
        return self.start <= t and (self.duration is None or t < self.start + self.duration)

    def window(self) -> str:
        """When it is active, for people: "0.5 s to 0.6 s" (or "from 0.5 s")."""
        if self.duration is None:
            return f"from {self.start:g} s"
        return f"{self.start:g} s to {self.start + self.duration:g} s"

    def describe(self) -> str:
        """The fault and its window, with the joints of a per-joint kind: /diagnostics' value."""
        joints = f" on {', '.join(self.joints)}" if self.kind in JOINT_FLAGS else ""
        return f"{self.window()}{joints}"

    def to_spec(self) -> dict[str, Any]:
        return {
            "kind": self.kind, "start": self.start, "duration": self.duration, "joints": list(self.joints),
            "bias": list(self.bias), "sigma": self.sigma, "seed": self.seed, "node": self.node,
        }  # fmt: skip

    @classmethod
    def from_spec(cls, d: dict[str, Any]) -> Fault:
        return cls(
            str(d["kind"]), float(d["start"]), None if d.get("duration") is None else float(d["duration"]),
            tuple(d.get("joints", JOINTS)), tuple(float(v) for v in d.get("bias", (0.0, 0.0, 0.0))),
            float(d.get("sigma", 0.0)), int(d.get("seed", 0)), str(d.get("node", "")),
        )  # fmt: skip


def dumps(faults: list[Fault]) -> str:
    """The ``faults`` node parameter: a JSON list of fault specs ("" for none)."""
    return json.dumps([f.to_spec() for f in faults]) if faults else ""


def loads(text: str) -> list[Fault]:
    """Faults from the ``faults`` node parameter; ValueError naming what is wrong."""
    if not text:
        return []
    try:
        faults = [Fault.from_spec(d) for d in json.loads(text)]
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"not a fault list (JSON [{{kind, start, duration, ...}}]): {exc}") from None
    for f in faults:
        if f.kind not in KINDS:
            raise ValueError(f"unknown fault kind {f.kind!r}; expected one of {', '.join(KINDS)}")
    return faults


def noise(seed: int, k: int, sigma: float) -> tuple[float, float, float]:
    """The burst's draws of sample k: a pure function of (seed, k), the same in every process."""
    rng = random.Random(seed * 1_000_003 + k)
    return sigma * rng.gauss(0.0, 1.0), sigma * rng.gauss(0.0, 1.0), sigma * rng.gauss(0.0, 1.0)


def fault_row(faults: list[Fault], k: int, dt: float) -> tuple[float, ...]:
    """The F_* row of step k (time step_time(k, dt)); NO_FAULT when nothing is active."""
    t = step_time(k, dt)
    active = active_kinds(faults, t)
    if not active:
        return NO_FAULT
    row = [0.0] * N_FAULT
    for f in active:
        if f.kind == "gyro_stuck":
            row[F_GYRO_STUCK] = 1.0
        elif f.kind == "gyro_bias":
            for i in range(3):
                row[F_GYRO_ADD + i] += f.bias[i]
        elif f.kind == "gyro_noise":
            for i, v in enumerate(noise(f.seed, k, f.sigma)):
                row[F_GYRO_ADD + i] += v
        elif f.kind == "pickoff_failure":
            row[F_PICKOFF_FAIL] = 1.0
        elif f.kind == "gyro_dropout":
            row[F_GYRO_DROP] = 1.0
        elif f.kind in JOINT_FLAGS:
            az, el = JOINT_FLAGS[f.kind]
            if "azimuth" in f.joints:
                row[az] = 1.0
            if "elevation" in f.joints:
                row[el] = 1.0
    return tuple(row)


def active_kinds(faults: list[Fault], t: float) -> list[Fault]:
    """The faults active at time t (node_kill is not a window)."""
    return [f for f in faults if f.kind != "node_kill" and f.active(t)]


def dropped_samples(faults: list[Fault], n_steps: int, dt: float) -> int:
    """How many of the gyro's samples 0..n_steps-1 a gyro_dropout keeps from being sent."""
    drops = [f for f in faults if f.kind == "gyro_dropout"]
    return sum(1 for k in range(n_steps) if any(f.active(step_time(k, dt)) for f in drops)) if drops else 0


def withheld_commands(faults: list[Fault], n_steps: int, dt: float, timeout_periods: int) -> int:
    """Realtime: of steps 0..n_steps-1, how many a controller answers with no voltage command by
    design, because a gyro_dropout left its newest gyro sample stale (older than ``timeout_periods``
    steps: it skips that plant sample, gimbal_common.timeouts.input_stale). A lockstep controller
    answers every step."""
    drops = [f for f in faults if f.kind == "gyro_dropout"]
    last_sample: int | None = None
    withheld = 0
    for k in range(n_steps if drops else 0):
        if not any(f.active(step_time(k, dt)) for f in drops):
            last_sample = k
        elif last_sample is not None and input_stale(k - last_sample, timeout_periods):
            withheld += 1
    return withheld


def applied_active(faults: list[Fault], node: str, t: float) -> tuple[Fault, ...]:
    """The faults ``node`` applies (APPLIED_BY) that are active at time t."""
    mine = APPLIED_BY.get(node, ())
    return tuple(f for f in active_kinds(faults, t) if f.kind in mine)


def diagnostics_events(faults: list[Fault], n_steps: int, dt: float) -> dict[str, int]:
    """The /diagnostics a lockstep run of steps 0..n_steps-1 publishes for its faults beyond the
    periodic ones, per node: one at each change of the active faults a node applies
    (GimbalNode.fault_row_at), and the plant's at each change of its watchdog, which a gyro_dropout
    trips (gimbal_common.timeouts: a controller skips a step once its gyro sample is more than
    GYRO_TIMEOUT_PERIODS steps old; a joint without a command for more than WATCHDOG_PERIODS steps
    gets 0 V). The runner's expected counts add them."""
    out: dict[str, int] = {}
    for node, kinds in APPLIED_BY.items():
        if not any(f.kind in kinds for f in faults):  # nothing to change: no step to look at
            continue
        before: tuple[Fault, ...] = ()
        for k in range(n_steps):
            now = applied_active(faults, node, step_time(k, dt))
            if now != before:
                out[node] = out.get(node, 0) + 1
                before = now
    drops = [f for f in faults if f.kind == "gyro_dropout"]
    if drops:
        sample = command = -(10**9)
        starved = False
        for k in range(n_steps):
            if not any(f.active(step_time(k, dt)) for f in drops):
                sample = k
            if not input_stale(k - sample, GYRO_TIMEOUT_PERIODS):
                command = k
            if command_starved(k, command, WATCHDOG_PERIODS) != starved:
                starved = not starved
                out["plant"] = out.get("plant", 0) + 1
    return out


def kills(faults: list[Fault], dt: float) -> list[tuple[str, int]]:
    """(node, step) of each node_kill: killed once the run has done that step."""
    return [(f.node, max(0, math.ceil(f.start / dt - 1e-9))) for f in faults if f.kind == "node_kill"]
