"""The controllers' per-step arithmetic as plain functions of floats (see gimbal_plant.kernels: the
nodes run these in the interpreter, the compiled engine compiles the same functions)."""

from __future__ import annotations

ANTI_WINDUP_CODES = {"none": 0, "back_calculation": 1, "conditional": 2}


def pi_step(
    kp: float, ki: float, dt: float, limit: float, tustin: bool, anti_windup: int, kb: float,
    integral: float, e_prev: float, e: float,
) -> tuple[float, float, bool]:  # fmt: skip
    """One step of the discrete PI (gimbal_control.pi): (u, new integral term, saturated); the
    caller keeps e as the next e_prev. anti_windup: ANTI_WINDUP_CODES."""
    delta = ki * dt * 0.5 * (e + e_prev) if tustin else ki * dt * e
    new = integral + delta
    u_raw = kp * e + new
    u = min(max(u_raw, -limit), limit)
    saturated = u != u_raw
    if saturated and ki > 0.0:  # no integral action: nothing to wind up
        if anti_windup == 1:  # back calculation
            new += kb * dt * (u - u_raw)
        elif anti_windup == 2 and delta * u_raw > 0:  # conditional integration
            new = integral
    return u, new, saturated


def tracking_rate_command(angle_cmd: float, angle_measured: float, time_constant: float) -> float:
    """Fig 12's unity angle receiver: rate command = (lambda_cmd - lambda_measured) / T."""
    return (angle_cmd - angle_measured) / time_constant
