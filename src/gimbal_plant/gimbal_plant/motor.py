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

from gimbal_plant.params import MotorParams


def applied_voltage(m: MotorParams, u_cmd: float, current: float, q_dot: float) -> float:
    """Voltage the drive applies over the next step: voltage clip, then the optional current foldback."""
    if not math.isfinite(u_cmd):
        raise ValueError(f"armature voltage command must be finite, got {u_cmd!r}")
    u = min(max(u_cmd, -m.voltage_limit), m.voltage_limit)
    if m.current_limit > 0.0:
        emf = m.back_emf_constant * q_dot
        hi = m.resistance * m.current_limit + emf
        lo = -m.resistance * m.current_limit + emf
        u = min(max(u, lo), hi)
        u = min(max(u, -m.voltage_limit), m.voltage_limit)
    return u


def friction_torque(m: MotorParams, q_dot: float) -> float:
    """Viscous plus smoothed Coulomb friction torque on the joint, N m (opposes q_dot)."""
    t = -m.viscous_friction * q_dot
    if m.coulomb_friction > 0.0:
        t -= m.coulomb_friction * math.tanh(q_dot / m.coulomb_smoothing_rate)
    return t


def transfer_function(m: MotorParams, j_star: float) -> tuple[list[float], list[float]]:
    """(num, den) of omega/u = K_t / ((L s + R)(J* s + b) + K_e K_t), eq (17)."""
    kt, ke, r, l_, b = m.torque_constant, m.back_emf_constant, m.resistance, m.inductance, m.viscous_friction
    lead = l_ * j_star
    return [kt / lead], [1.0, (r * j_star + l_ * b) / lead, (r * b + ke * kt) / lead]
