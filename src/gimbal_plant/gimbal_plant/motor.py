"""Armature-controlled DC motor per axis, Table 1 and eq (17).

  L di/dt = u - R i - K_e q_dot_rel      (back-EMF from the relative joint rate eta_dot or eps_dot)
  T_m = K_t i
The rotor inertia J_m is part of the body it turns (params.PlantParams.body_inertias). Friction
(default 0, Table 1 a_m = 0): T_f = -b q_dot - T_c tanh(q_dot / w_s), Coulomb smoothed so the
right-hand side stays smooth for the integrator. Voltage: the applied armature voltage is clipped
to +-voltage_limit. Current limit (optional): a drive's current clamp modelled as voltage foldback
at the start of each control step: u is limited to R (+-I_max) + K_e q_dot, so the current the
drive can push toward stays within +-I_max (the electrical time constant L/R = 0.67 ms is below
the 1 ms step; transient overshoot within a step is possible and documented).
"""

from __future__ import annotations

import math

from gimbal_plant.kernels import clip_voltage, friction
from gimbal_plant.params import MotorParams


def applied_voltage(m: MotorParams, u_cmd: float, current: float, q_dot: float) -> float:
    """Voltage the drive applies over the next step: voltage clip, then the optional current foldback."""
    if not math.isfinite(u_cmd):
        raise ValueError(f"armature voltage command must be finite, got {u_cmd!r}")
    return clip_voltage(u_cmd, m.voltage_limit, m.current_limit, m.resistance, m.back_emf_constant, q_dot)


def friction_torque(m: MotorParams, q_dot: float) -> float:
    """Viscous plus smoothed Coulomb friction torque on the joint, N m (opposes q_dot)."""
    return friction(m.viscous_friction, m.coulomb_friction, m.coulomb_smoothing_rate, q_dot)


def transfer_function(m: MotorParams, j_star: float) -> tuple[list[float], list[float]]:
    """(num, den) of omega/u = K_t / ((L s + R)(J* s + b) + K_e K_t), eq (17)."""
    kt, ke, r, l_, b = m.torque_constant, m.back_emf_constant, m.resistance, m.inductance, m.viscous_friction
    lead = l_ * j_star
    return [kt / lead], [1.0, (r * j_star + l_ * b) / lead, (r * b + ke * kt) / lead]
