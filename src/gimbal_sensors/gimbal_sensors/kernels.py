"""The sensors' per-sample arithmetic as plain functions of floats (see gimbal_plant.kernels: the
nodes run these in the interpreter, the compiled engine compiles the same functions). Noise values
come in as arguments: the caller draws them (numpy Generator, standard normal) in a fixed order.
"""

from __future__ import annotations

import math


def gyro_filter_step(
    xr: float, vr: float, xe: float, ve: float, xd: float, vd: float,
    p00: float, p01: float, p10: float, p11: float, g0: float, g1: float,
    ur: float, ue: float, ud: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """Eq (18) per axis, exact ZOH: x_{k+1} = Phi x_k + Gam u_k for the states (y, y') of r, e, d."""
    return (
        xr * p00 + vr * p01 + ur * g0,
        xr * p10 + vr * p11 + ur * g1,
        xe * p00 + ve * p01 + ue * g0,
        xe * p10 + ve * p11 + ue * g1,
        xd * p00 + vd * p01 + ud * g0,
        xd * p10 + vd * p11 + ud * g1,
    )


def bias_instability_step(
    phi: float, std: float, br: float, be: float, bd: float, nr: float, ne: float, nd: float
) -> tuple[float, float, float]:
    """One sample of the bias instability per axis: b_{k+1} = phi b_k + std n_k (Gauss-Markov with
    phi = exp(-dt / tau), or a random walk with phi = 1); (nr, ne, nd) standard-normal draws."""
    return phi * br + std * nr, phi * be + std * ne, phi * bd + std * nd


def quantize(y: float, lsb: float) -> float:
    """lsb * round(y / lsb), ties to even (as numpy.round); inf and NaN pass through."""
    return lsb * round(y / lsb) if math.isfinite(y) else y


def gyro_measure(
    xr: float, xe: float, xd: float, sr: float, se: float, sd: float, br: float, be: float, bd: float,
    ir: float, ie: float, id_: float, arw_std: float, nr: float, ne: float, nd: float,
    limit: float, lsb: float,
) -> tuple[float, float, float]:  # fmt: skip
    """quantize(sat((1 + sf) y + bias + bias_instability + arw)) per axis; (nr, ne, nd) are the
    standard-normal draws of the angle random walk (used only when arw_std > 0)."""
    yr = sr * xr + br + ir
    ye = se * xe + be + ie
    yd = sd * xd + bd + id_
    if arw_std > 0.0:
        yr, ye, yd = yr + arw_std * nr, ye + arw_std * ne, yd + arw_std * nd
    lo = -limit
    yr = min(max(yr, lo), limit)
    ye = min(max(ye, lo), limit)
    yd = min(max(yd, lo), limit)
    if lsb > 0.0:
        yr, ye, yd = quantize(yr, lsb), quantize(ye, lsb), quantize(yd, lsb)
    return yr, ye, yd


def pickoff_sense(rate: float, std: float, noise: float, lsb: float) -> float:
    """One pick-off reading: white noise std * noise (a standard-normal draw), then quantization."""
    if std > 0.0:
        rate += std * noise
    if lsb > 0.0:
        rate = lsb * round(rate / lsb)
    return rate
