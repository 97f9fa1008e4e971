"""The sensors' per-sample arithmetic and control flow as plain functions of floats (the rules of
gimbal_plant.kernels: RateGyro, RatePickoff and so the nodes call these in the interpreter, the
engine's loop calls the same functions, interpreted or compiled).

Noise comes in as a sequence of standard-normal draws and an index into it: each kernel takes the
draws it needs from ``noise[i:]`` in its fixed order and returns the index after them, so the draw
order lives here once. The holders draw exactly ``*_draws(par)`` values per call from their seeded
numpy generators; the engine draws a whole run's at once (one numpy stream gives the same numbers
drawn one at a time or all at once).

Layouts: G_* the gyro's parameters (RateGyro.kernel_params), S_* its state, K_* the pick-off's
parameters (RatePickoff.kernel_params).
"""

from __future__ import annotations

import math

from gimbal_common.faults import F_GYRO_ADD, F_GYRO_STUCK

# gyro parameters
G_P00, G_P01, G_P10, G_P11, G_G0, G_G1 = range(6)  # eq (18)'s ZOH Phi (row-major) and Gam
G_SCALE = 6  # 3 floats: 1 + scale-factor error, per axis (r, e, d)
G_BIAS = 9  # 3 floats: constant bias, rad/s
G_ARW_STD = 12  # white rate noise per sample, rad/s (0: off)
G_LIMIT = 13  # saturation, rad/s (inf: off)
G_LSB = 14  # quantization step, rad/s (0: off)
G_BI_PHI, G_BI_STD, G_BI_SIGMA = 15, 16, 17  # bias instability b+ = phi b + std n; stationary sigma
G_STEADY_START = 18  # 1: the filter starts at the steady state of the first true rate
G_GM_START = 19  # 1: the bias instability starts in its stationary law (Gauss-Markov)
N_GYRO_PARAMS = 20
# gyro state: (y, y') of r, e, d, then the bias instability of r, e, d
S_XR, S_VR, S_XE, S_VE, S_XD, S_VD, S_BR, S_BE, S_BD = range(9)
N_GYRO_STATE = 9
# pick-off parameters
K_SOURCE, K_STD, K_LSB = 0, 1, 2  # source: PICKOFF_INERTIAL or PICKOFF_RELATIVE
N_PICKOFF_PARAMS = 3
PICKOFF_INERTIAL, PICKOFF_RELATIVE = 0.0, 1.0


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
        rate = quantize(rate, lsb)
    return rate


def gyro_init_draws(par) -> int:
    """Standard-normal draws gyro_init takes."""
    n = 0
    if par[G_BI_STD] > 0.0 and par[G_GM_START] != 0.0:
        n += 3
    if par[G_ARW_STD] > 0.0:
        n += 3
    return n


def gyro_step_draws(par) -> int:
    """Standard-normal draws gyro_step takes."""
    n = 0
    if par[G_BI_STD] > 0.0:
        n += 3
    if par[G_ARW_STD] > 0.0:
        n += 3
    return n


def gyro_output(par, st, noise, i: int) -> tuple[tuple[float, float, float], int]:
    """The measurement of state st: the angle-random-walk draws (when on), then gyro_measure."""
    nr = ne = nd = 0.0
    if par[G_ARW_STD] > 0.0:
        nr, ne, nd = noise[i], noise[i + 1], noise[i + 2]
        i += 3
    y = gyro_measure(
        st[S_XR], st[S_XE], st[S_XD], par[G_SCALE], par[G_SCALE + 1], par[G_SCALE + 2],
        par[G_BIAS], par[G_BIAS + 1], par[G_BIAS + 2], st[S_BR], st[S_BE], st[S_BD],
        par[G_ARW_STD], nr, ne, nd, par[G_LIMIT], par[G_LSB],
    )  # fmt: skip
    return y, i


def gyro_init(par, ur: float, ue: float, ud: float, noise, i: int):
    """The gyro's start for the true rate (ur, ue, ud) of step 0: the filter at rest or at that rate's
    steady state (eq (18) has unit DC gain), the bias instability at 0 or drawn from its stationary
    law. Returns (state, y_0, i)."""
    if par[G_STEADY_START] != 0.0:
        xr, xe, xd = ur, ue, ud
    else:
        xr = xe = xd = 0.0
    br = be = bd = 0.0
    if par[G_BI_STD] > 0.0 and par[G_GM_START] != 0.0:
        s = par[G_BI_SIGMA]
        br, be, bd = s * noise[i], s * noise[i + 1], s * noise[i + 2]
        i += 3
    st = (xr, 0.0, xe, 0.0, xd, 0.0, br, be, bd)
    y, i = gyro_output(par, st, noise, i)
    return st, y, i


def gyro_step(par, st, ur: float, ue: float, ud: float, noise, i: int):
    """One sample with the true rate (ur, ue, ud) of step k held: the filter, the bias instability
    (draws), the measurement (draws). Returns (state, y_k+1, i)."""
    xr, vr, xe, ve, xd, vd = gyro_filter_step(
        st[S_XR], st[S_VR], st[S_XE], st[S_VE], st[S_XD], st[S_VD],
        par[G_P00], par[G_P01], par[G_P10], par[G_P11], par[G_G0], par[G_G1], ur, ue, ud,
    )  # fmt: skip
    br, be, bd = st[S_BR], st[S_BE], st[S_BD]
    if par[G_BI_STD] > 0.0:
        br, be, bd = bias_instability_step(
            par[G_BI_PHI], par[G_BI_STD], br, be, bd, noise[i], noise[i + 1], noise[i + 2]
        )
        i += 3
    new = (xr, vr, xe, ve, xd, vd, br, be, bd)
    y, i = gyro_output(par, new, noise, i)
    return new, y, i


def pickoff_draws(par) -> int:
    """Standard-normal draws pickoff_measure takes (azimuth's, then elevation's)."""
    return 2 if par[K_STD] > 0.0 else 0


def motor_side_rates(
    eta_d: float, eps_d: float, omega_bk: float, omega_ae: float, r_az_d: float, r_el_d: float
) -> tuple[float, float, float, float]:
    """pickoff_measure's rate inputs (eta_d, eps_d, omega_bk, omega_ae) on the motor side of a plant
    with a structural mode (gimbal_plant.kernels.structure): the rotors' relative rates r_d and their
    inertial rates about the motor axes, the azimuth rotor's w_pk + r_az_d = w_Bk + (r_az_d - eta_d)
    and the elevation rotor's w_Be + r_el_d = w_Ae + (r_el_d - eps_d) (eqs 4c, 5b)."""
    return r_az_d, r_el_d, omega_bk + (r_az_d - eta_d), omega_ae + (r_el_d - eps_d)


def pickoff_measure(
    par, eta_d: float, eps_d: float, omega_bk: float, omega_ae: float, noise, i: int
) -> tuple[float, float, int]:
    """(az, el) pick-off readings and the next draw index: the source (inertial w_Bk, w_Ae or
    relative eta_dot, eps_dot), then pickoff_sense per axis."""
    if par[K_SOURCE] == PICKOFF_INERTIAL:
        az, el = omega_bk, omega_ae
    else:
        az, el = eta_d, eps_d
    n_az = n_el = 0.0
    if par[K_STD] > 0.0:
        n_az, n_el = noise[i], noise[i + 1]
        i += 2
    return pickoff_sense(az, par[K_STD], n_az, par[K_LSB]), pickoff_sense(el, par[K_STD], n_el, par[K_LSB]), i


def faulty_gyro_output(
    row, y0: float, y1: float, y2: float, l0: float, l1: float, l2: float
) -> tuple[float, float, float]:
    """What the gyro publishes for a sample whose model output is y under the fault row ``row``
    (gimbal_common.faults F_*): the last published value l while stuck, else y plus the additive
    faults (bias steps, noise bursts). The row of no fault gives y itself."""
    if row[F_GYRO_STUCK] != 0.0:
        return l0, l1, l2
    a0, a1, a2 = row[F_GYRO_ADD], row[F_GYRO_ADD + 1], row[F_GYRO_ADD + 2]
    if a0 == 0.0 and a1 == 0.0 and a2 == 0.0:
        return y0, y1, y2  # exactly y (y + 0.0 would turn a -0.0 into 0.0)
    return y0 + a0, y1 + a1, y2 + a2
