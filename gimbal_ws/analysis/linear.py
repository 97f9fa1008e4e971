"""Linear analysis of the stabilization and tracking loops (python-control), from the parameter files.

Per channel, linearized at rest with a balanced gimbal, the motor and its load (eq 17):
  J w' = K_t i - b (w - w_b) + T_d,   L i' = V - R i - K_e (w - w_b)
w: the gimbal's inertial rate about the motor axis (at rest = the LOS rate w_Ae / w_Ad), w_b: the base
rate about that axis (w_pj for elevation, w_pk for azimuth; it enters through the back-EMF of the
relative rate q = w - w_b), T_d: disturbance torque. J is the effective inertia the plant's
rigid-body dynamics give at rest (gimbal_plant: J* = 0.0115 kg m^2 by default).
Gyro: eq (18). Traditional (Fig 2): V = K(s)(r - G w). Cascade (Fig 6): w_ref = K(s)(r - G w),
V = G_PI(s)(w_ref - p), pick-off p = w (inertial) or q (relative). Saturations are not modelled.
With the axis's structural mode on (docs/model.md#structural-mode), the two-inertia plant: J the
payload's, the rotor J_m w_m' = K_t i - b (w_m - w_b) - T_sh on the armature (back-EMF of w_m - w_b),
J w' = T_sh + T_d, T_sh = k theta + c (w_m - w), theta' = w_m - w; the pick-off on the motor side
(p = w_m or w_m - w_b), the gyro on the payload (w).
Discrete versions: plant and gyro ZOH at the control period, PIs as the controller discretizes them,
signals sampled in the step order of docs/architecture.md. Transport delays of n samples (the gyro's
output, the pick-off's reading, the drive's voltage: docs/model.md#transport-delays) are z^-n in the
discrete loops and a Pade approximant of e^(-s n T) in the continuous ones.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from gimbal_common.names import CHANNELS
from gimbal_common.names import LOOPS as STRUCTURES
from gimbal_control.params import ControllerParams
from gimbal_sensors.params import GyroParams

FEEDBACKS = ("inertial", "relative")


@dataclass(frozen=True)
class AxisPlant:
    """One axis's motor and load at rest (eq 17): SI units."""

    inertia: float  # J*, kg m^2
    resistance: float  # R_a, ohm
    inductance: float  # L_a, H
    torque_constant: float  # K_TM, N m / A
    back_emf_constant: float  # K_e, V s / rad
    viscous_friction: float = 0.0  # a_m*, N m s / rad
    source: str = "Table 1"
    voltage_delay_samples: int = 0  # the drive's transport delay, control periods
    rotor_inertia: float = 0.0  # J_m of a structural mode (then ``inertia`` is the payload's), kg m^2
    stiffness: float = 0.0  # k of its shaft, N m / rad (0: no structural mode)
    damping: float = 0.0  # c of its shaft, N m s / rad


def axis_plants(plant_params: Any = None) -> dict[str, AxisPlant]:
    """Per-channel AxisPlant from gimbal_plant's parameters (its defaults when None).

    The effective inertia is 1 / (joint acceleration per unit torque) from the plant's own
    rigid_body_accelerations at rest, so the analysis uses exactly the plant's inertias.
    """
    from gimbal_plant.dynamics import rigid_body_accelerations
    from gimbal_plant.params import PlantParams

    p = plant_params if plant_params is not None else PlantParams()
    a, b = p.body_inertias()
    z = np.zeros(3)
    acc_az = rigid_body_accelerations(a, b, 0.0, 0.0, 0.0, 0.0, z, z, 1.0, 0.0)
    acc_el = rigid_body_accelerations(a, b, 0.0, 0.0, 0.0, 0.0, z, z, 0.0, 1.0)
    if abs(acc_az[1]) > 1e-9 * abs(acc_az[0]) or abs(acc_el[0]) > 1e-9 * abs(acc_el[1]):
        raise ValueError(
            "the plant's axes are inertially coupled at rest: the per-axis analysis does not apply"
        )
    out = {}
    (k_az, c_az), (k_el, c_el) = p.shafts()
    for ch, acc, m, flex in (
        ("azimuth", acc_az[0], p.motor_azimuth, (p.structure_azimuth.on, k_az, c_az)),
        ("elevation", acc_el[1], p.motor_elevation, (p.structure_elevation.on, k_el, c_el)),
    ):
        mode = {"rotor_inertia": m.rotor_inertia, "stiffness": flex[1], "damping": flex[2]} if flex[0] else {}
        out[ch] = AxisPlant(
            inertia=1.0 / acc,
            resistance=m.resistance,
            inductance=m.inductance,
            torque_constant=m.torque_constant,
            back_emf_constant=m.back_emf_constant,
            viscous_friction=m.viscous_friction,
            source="gimbal_plant parameters",
            voltage_delay_samples=m.voltage_delay_samples,
            **mode,
        )
    return out


PLANT_OUTPUTS = ["w", "q", "wm", "qm"]


def plant_ss(ax: AxisPlant) -> control.StateSpace:
    """States [w, i] (with a structural mode [w, w_m, theta, i]); inputs [V, Td, wb]; outputs [w,
    q = w - wb, wm, qm = wm - wb]: the payload's inertial and relative rates and the motor side's
    (the payload's where the axis has no structural mode)."""
    if ax.stiffness > 0.0:
        return _two_inertia_ss(ax)
    j, r, l_, kt, ke, bv = (
        ax.inertia,
        ax.resistance,
        ax.inductance,
        ax.torque_constant,
        ax.back_emf_constant,
        ax.viscous_friction,
    )
    a = [[-bv / j, kt / j], [-ke / l_, -r / l_]]
    b = [[0.0, 1.0 / j, bv / j], [1.0 / l_, 0.0, ke / l_]]
    c = [[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]
    d = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    return control.ss(a, b, c, d, inputs=["V", "Td", "wb"], outputs=PLANT_OUTPUTS, name="plant")


def _two_inertia_ss(ax: AxisPlant) -> control.StateSpace:
    """plant_ss of an axis with its structural mode (states [w, w_m, theta, i])."""
    jl, jm, k, c = ax.inertia, ax.rotor_inertia, ax.stiffness, ax.damping
    r, l_, kt, ke, bv = (
        ax.resistance,
        ax.inductance,
        ax.torque_constant,
        ax.back_emf_constant,
        ax.viscous_friction,
    )
    a = [
        [-c / jl, c / jl, k / jl, 0.0],
        [c / jm, -(c + bv) / jm, -k / jm, kt / jm],
        [-1.0, 1.0, 0.0, 0.0],
        [0.0, -ke / l_, 0.0, -r / l_],
    ]
    b = [[0.0, 1.0 / jl, 0.0], [0.0, 0.0, bv / jm], [0.0, 0.0, 0.0], [1.0 / l_, 0.0, ke / l_]]
    c_ = [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
    d = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    return control.ss(a, b, c_, d, inputs=["V", "Td", "wb"], outputs=PLANT_OUTPUTS, name="plant")


def gyro_tf(g: GyroParams) -> control.TransferFunction:
    """Eq (18): wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    wn, z = g.natural_frequency, g.damping_ratio
    return control.tf([wn**2], [1.0, 2 * z * wn, wn**2])


def pi_tf(kp: float, ki: float, dt: float | None = None, discretization: str = "tustin") -> Any:
    """Kp + Ki/s, or its discrete form at period dt (as gimbal_control.pi implements it)."""
    if dt is None:
        return control.tf([kp, ki], [1.0, 0.0])
    if discretization == "tustin":  # Kp + Ki dt/2 (z + 1)/(z - 1)
        return control.tf([kp + ki * dt / 2, -kp + ki * dt / 2], [1.0, -1.0], dt)
    return control.tf([kp + ki * dt, -kp], [1.0, -1.0], dt)  # Kp + Ki dt z/(z - 1)


def filter_tf(gains: Any, dt: float | None = None) -> Any:
    """The channel's loop filters (notch, then low-pass) on the voltage command: the sections the
    controller runs (gimbal_control.filters) at period dt, or their continuous prototypes; 1 when
    both are off."""
    from gimbal_control import filters

    out: Any = control.tf([1.0], [1.0], dt) if dt is not None else control.tf([1.0], [1.0])
    n, lp = gains.notch, gains.lowpass
    if dt is not None:
        for sec in (filters.notch_params(n, dt), filters.lowpass_params(lp, dt)):
            if sec[0] != 0.0:
                b0, b1, b2, a1, a2 = sec[1:]
                out = out * control.tf([b0, b1, b2], [1.0, a1, a2], dt)
        return out
    if n.enabled:
        w0, zp = 2 * math.pi * n.frequency_hz, n.width_hz / (2 * n.frequency_hz)
        zz = zp * 10 ** (-n.depth_db / 20)
        out = out * control.tf([1.0, 2 * zz * w0, w0**2], [1.0, 2 * zp * w0, w0**2])
    if lp.enabled:
        wc = 2 * math.pi * lp.cutoff_hz
        den = [1.0, wc] if lp.order == 1 else [1.0, 2 * lp.damping_ratio * wc, wc**2]
        out = out * control.tf([wc] if lp.order == 1 else [wc**2], den)
    return out


# Pade order of e^(-s n T) in a continuous loop: its phase within 0.01 deg of the delay's to w n T = 5
PADE_ORDER = 6


def delay_tf(samples: int, period: float, discrete: bool) -> Any:
    """A transport delay of ``samples`` periods: z^-n at ``period``, or a Pade approximant of
    e^(-s n period) (continuous); 1 when n = 0."""
    dt = period if discrete else None
    if samples == 0:
        return control.tf([1.0], [1.0], dt) if discrete else control.tf([1.0], [1.0])
    if discrete:
        return control.tf([1.0], [1.0] + [0.0] * samples, dt)
    return control.tf(*control.pade(samples * period, PADE_ORDER))


GYRO_AXIS = {"elevation": "e", "azimuth": "d"}  # the gyro axis each channel closes on


def delays(model: Any, channel: str) -> dict[str, int]:
    """The channel's transport delays in samples: ``gyro`` (its gyro axis), ``pickoff``, ``voltage``."""
    return {
        "gyro": getattr(model.gyro.delay_samples, GYRO_AXIS[channel]),
        "pickoff": getattr(model.controller.pickoff_delay_samples, channel),
        "voltage": model.plants[channel].voltage_delay_samples,
    }


@dataclass(frozen=True)
class Model:
    """Everything the loops need, from the three parameter sets."""

    controller: ControllerParams
    gyro: GyroParams
    plants: dict[str, AxisPlant]
    dt: float = 1e-3


def default_model(
    controller: ControllerParams | None = None,
    gyro: GyroParams | None = None,
    plant_params: Any = None,
    dt: float = 1e-3,
) -> Model:
    return Model(controller or ControllerParams(), gyro or GyroParams(), axis_plants(plant_params), dt)


def without_delays(model: Model) -> Model:
    """``model`` with every transport delay off (what the delays cost is the difference)."""
    from gimbal_sensors.params import AxisDelays, JointDelays

    return dataclasses.replace(
        model,
        controller=dataclasses.replace(model.controller, pickoff_delay_samples=JointDelays()),
        gyro=dataclasses.replace(model.gyro, delay_samples=AxisDelays()),
        plants={ch: dataclasses.replace(ax, voltage_delay_samples=0) for ch, ax in model.plants.items()},
    )


def has_delays(model: Model) -> bool:
    """Whether any channel of ``model`` has a transport delay on."""
    return any(any(delays(model, ch).values()) for ch in model.plants)


def _loop(model: Model, channel: str, structure: str, feedback: str, discrete: bool) -> control.StateSpace:
    """Closed loop with inputs [r, Td, wb] and outputs [w, V, e]."""
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
    gains = model.controller.gains(channel)
    dt = model.dt if discrete else None
    disc = model.controller.discretization
    plant = plant_ss(model.plants[channel])
    gyro = control.tf2ss(gyro_tf(model.gyro))
    if discrete:
        plant = control.c2d(plant, dt, "zoh")
        gyro = control.c2d(gyro, dt, "zoh")
    # the delays (where on: off, the loop is exactly the one without them)
    lag = {k: control.tf2ss(delay_tf(n, model.dt, discrete)) for k, n in delays(model, channel).items() if n}
    if "gyro" in lag:
        gyro = control.series(gyro, lag["gyro"])
    applied = "Vd" if "voltage" in lag else "V"
    plant = control.ss(plant, inputs=[applied, "Td", "wb"], outputs=PLANT_OUTPUTS, name="plant")
    gyro = control.ss(gyro, inputs="w", outputs="wg", name="gyro")
    filtered = gains.notch.enabled or gains.lowpass.enabled
    last = "u" if filtered else "V"  # the last PI's output; through the loop filters it is V
    outer_out = last if structure == "traditional" else "wref"
    outer = control.tf2ss(pi_tf(gains.outer.kp, gains.outer.ki, dt, disc))
    outer = control.ss(outer, inputs="e", outputs=outer_out, name="outer")
    err = control.summing_junction(inputs=["r", "-wg"], output="e", name="err", dt=dt if discrete else 0)
    systems = [plant, gyro, outer, err]
    if "voltage" in lag:
        systems.append(control.ss(lag["voltage"], inputs="V", outputs="Vd", name="drive"))
    if filtered:
        systems.append(
            control.ss(control.tf2ss(filter_tf(gains, dt)), inputs="u", outputs="V", name="filters")
        )
    if structure == "cascade":
        inner = control.tf2ss(pi_tf(gains.inner.kp, gains.inner.ki, dt, disc))
        systems.append(control.ss(inner, inputs="ei", outputs=last, name="inner"))
        p = "wm" if feedback == "inertial" else "qm"  # the motor side (the payload's when rigid)
        if "pickoff" in lag:
            systems.append(control.ss(lag["pickoff"], inputs=p, outputs="pd", name="pickoff"))
            p = "pd"
        systems.append(
            control.summing_junction(
                inputs=["wref", f"-{p}"], output="ei", name="ierr", dt=dt if discrete else 0
            )
        )
    with warnings.catch_warnings():  # the unused pick-off output q is expected
        warnings.simplefilter("ignore", UserWarning)
        return control.interconnect(systems, inputs=["r", "Td", "wb"], outputs=["w", "V", "e"])


def _siso(sys: control.StateSpace, out: str, inp: str) -> control.TransferFunction:
    o = ["w", "V", "e"].index(out)
    i = ["r", "Td", "wb"].index(inp)
    return control.minreal(control.ss2tf(sys[o, i]), tol=1e-9, verbose=False)


def loop_response(
    inp: str,
    channel: str,
    structure: str,
    feedback: str = "inertial",
    model: Model | None = None,
    discrete: bool = False,
) -> control.TransferFunction:
    """One input of the channel's closed loop -> its LOS rate (rad/s), continuous unless
    discrete=True; ``inp``: "r", the LOS-rate command (rad/s); "wb", the base rate about the
    channel's axis (rad/s), zero command; "Td", a disturbance torque (N m), zero command."""
    return _siso(_loop(model or default_model(), channel, structure, feedback, discrete), "w", inp)


closed_loop_rate_response = functools.partial(loop_response, "r")  # command -> LOS rate
isolation_response = functools.partial(loop_response, "wb")  # base rate -> LOS rate
disturbance_response = functools.partial(loop_response, "Td")  # disturbance torque -> LOS rate


def open_loops(
    channel: str, structure: str, model: Model | None = None, discrete: bool = False
) -> dict[str, control.TransferFunction]:
    """Loop gains broken at the error of each PI: 'outer' (gyro loop) and, for cascade, 'inner'.

    The pick-off choice does not change them (with w_b = 0, q = w).
    """
    m = model or default_model()
    gains = m.controller.gains(channel)
    dt = m.dt if discrete else None
    disc = m.controller.discretization
    p = plant_ss(m.plants[channel])
    gyro: Any = gyro_tf(m.gyro)
    if discrete:
        p = control.c2d(p, dt, "zoh")
        gyro = control.c2d(gyro, dt, "zoh")
    lag = {k: delay_tf(n, m.dt, discrete) for k, n in delays(m, channel).items() if n}
    if "gyro" in lag:
        gyro = gyro * lag["gyro"]
    p_wv = control.ss2tf(p[0, 0])
    flex = m.plants[channel].stiffness > 0.0  # the inner loop closes on the motor side
    p_mv = control.ss2tf(p[2, 0]) if flex else p_wv
    if "voltage" in lag:
        p_wv = p_wv * lag["voltage"]
        p_mv = p_mv * lag["voltage"] if flex else p_wv
    if gains.notch.enabled or gains.lowpass.enabled:  # the filters act on the voltage command
        p_wv = p_wv * filter_tf(gains, dt)
        p_mv = p_mv * filter_tf(gains, dt) if flex else p_wv
    k_outer = pi_tf(gains.outer.kp, gains.outer.ki, dt, disc)
    if structure == "traditional":
        return {"outer": control.minreal(k_outer * gyro * p_wv, verbose=False)}
    k_inner = pi_tf(gains.inner.kp, gains.inner.ki, dt, disc)
    l_inner = control.minreal(k_inner * p_mv, verbose=False)
    if flex:  # w_ref -> w through the inner loop closed on w_m (through the pick-off's delay)
        loop = l_inner * lag["pickoff"] if "pickoff" in lag else l_inner
        t_inner = control.minreal(k_inner * p_wv * control.feedback(1, loop), verbose=False)
        l_inner = control.minreal(loop, verbose=False) if "pickoff" in lag else l_inner
    elif "pickoff" in lag:
        t_inner = control.feedback(l_inner, lag["pickoff"])
        l_inner = control.minreal(l_inner * lag["pickoff"], verbose=False)
    else:
        t_inner = control.feedback(l_inner, 1)
    return {
        "outer": control.minreal(k_outer * gyro * t_inner, verbose=False),
        "inner": l_inner,
    }


def tracking_closed_loop(
    channel: str, structure: str, feedback: str = "inertial", model: Model | None = None
) -> control.TransferFunction:
    """Fig 12: LOS angle command -> LOS angle, unity receiver, rate command (lambda_cmd - lambda)/T."""
    m = model or default_model()
    t_cl = closed_loop_rate_response(channel, structure, feedback, m)
    forward = t_cl * control.tf([1.0], [m.controller.tracking.time_constant, 0.0])
    return control.feedback(forward, 1)


def _margins(loop: Any) -> dict[str, float | None]:
    with warnings.catch_warnings():  # python-control's fallback to its FRD method is fine here
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(loop)

    def fin(x: float) -> float | None:
        return float(x) if x is not None and np.isfinite(x) else None

    return {
        "gain_margin_db": fin(20 * math.log10(gm)) if gm and np.isfinite(gm) and gm > 0 else None,
        "phase_margin_deg": fin(pm),
        "phase_crossover_rad_s": fin(wpc),
        "gain_crossover_rad_s": fin(wgc),
    }


def loop_margins(
    channel: str, structure: str, model: Model | None = None, discrete: bool = True
) -> dict[str, dict[str, float | None]]:
    """Gain (dB) and phase (deg) margins of each loop of ``channel`` as summarize() reports them:
    'outer' and, for cascade, 'inner' (1 kHz discrete by default); None: infinite (no crossover)."""
    return {name: _margins(loop) for name, loop in open_loops(channel, structure, model, discrete).items()}


def _max_pole(sys: Any) -> float:
    poles = sys.poles()
    if sys.isdtime(strict=True):
        return float(np.max(np.abs(poles)))
    return float(np.max(poles.real))


def _db(sys: Any, w: float) -> float:
    mag = abs(complex(sys(1j * w) if sys.isctime() else sys(np.exp(1j * w * sys.dt))))
    return 20 * math.log10(mag) if mag > 0 else -math.inf


def summarize(model: Model | None = None) -> dict[str, Any]:
    """All the numbers: per channel, structure and pick-off (cascade), continuous and 1 kHz discrete."""
    m = model or default_model()
    rows = []
    for ch in CHANNELS:
        for st in STRUCTURES:
            for fb in ("inertial", "relative") if st == "cascade" else ("inertial",):
                row: dict[str, Any] = {"channel": ch, "structure": st}
                row["pickoff"] = fb if st == "cascade" else None
                for label, disc in (("continuous", False), ("discrete", True)):
                    loop = _loop(m, ch, st, fb, disc)
                    cl = _siso(loop, "w", "r")
                    ol = open_loops(ch, st, m, disc)
                    iso = isolation_response(ch, st, fb, m, disc)
                    dist = disturbance_response(ch, st, fb, m, disc)
                    entry: dict[str, Any] = {
                        "outer": _margins(ol["outer"]),
                        "inner": _margins(ol["inner"]) if "inner" in ol else None,
                        "closed_loop_dc_gain": float(np.real(control.dcgain(loop[0, 0]))),
                        "closed_loop_bandwidth_rad_s": _bandwidth(cl),
                        "closed_loop_stable": _stable(cl),
                        "closed_loop_max_pole": _max_pole(cl),
                        "isolation_db": {f"{f:g}Hz": _db(iso, 2 * math.pi * f) for f in (0.5, 1, 5, 10)},
                        "disturbance_db": {f"{f:g}Hz": _db(dist, 2 * math.pi * f) for f in (0.5, 1, 5, 10)},
                    }
                    row[label] = entry
                trk = tracking_closed_loop(ch, st, fb, m)
                poles = trk.poles()
                row["tracking"] = {
                    "time_constant_s": m.controller.tracking.time_constant,
                    "poles": [[float(p.real), float(p.imag)] for p in sorted(poles, key=lambda p: p.real)],
                    "stable": bool(np.all(poles.real < 0)),
                    "bandwidth_rad_s": _bandwidth(trk),
                }
                rows.append(row)
    return {
        "dt_s": m.dt,
        "plants": {ch: vars(m.plants[ch]) for ch in CHANNELS},
        "gyro": {"natural_frequency_rad_s": m.gyro.natural_frequency, "damping_ratio": m.gyro.damping_ratio},
        "rows": rows,
    }


def paper_analysis(config: Any) -> dict[str, Any]:
    """The paper report's linear analysis (gimbal_ws.report shows it; its claims' notes cite it):
    rate-loop DC gains (command and disturbance torque -> LOS rate) and the tracking loop's poles,
    stability and dominant damping, per channel and loop, from a run config's parameters."""
    plant_p, gyro_p, ctl_ps = config.core_objects()
    ctl = ctl_ps[0]
    model = default_model(ctl, gyro_p, plant_p, config.dt)
    feedback = ctl.inner_feedback
    out: dict[str, Any] = {"feedback": feedback, "rate_loops": [], "tracking": []}
    for ch in CHANNELS:
        for loop in STRUCTURES:
            dist = disturbance_response(ch, loop, feedback, model)
            cl = closed_loop_rate_response(ch, loop, feedback, model)
            out["rate_loops"].append(
                {
                    "channel": ch,
                    "loop": loop,
                    "command_dc_gain": float(np.real(control.dcgain(cl))),
                    "disturbance_dc_gain": float(np.real(control.dcgain(dist))),
                }
            )
            poles = tracking_closed_loop(ch, loop, feedback, model).poles()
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


def _stable(sys: Any) -> bool:
    mp = _max_pole(sys)
    return bool(mp < 1.0) if sys.isdtime(strict=True) else bool(mp < 0.0)


def _bandwidth(sys: Any) -> float | None:
    if not _stable(sys):
        return None
    if sys.isdtime(strict=True):  # -3 dB from DC by a frequency sweep up to Nyquist
        w = np.logspace(-1, math.log10(math.pi / sys.dt), 4000)
        mag = np.abs(sys(np.exp(1j * w * sys.dt)))
        below = np.nonzero(mag < abs(control.dcgain(sys)) / math.sqrt(2))[0]
        return float(w[below[0]]) if below.size else None
    bw = control.bandwidth(sys)
    return float(bw) if np.isfinite(bw) else None


def _fmt(x: Any, spec: str = ".3g", none: str = "∞") -> str:
    if x is None:
        return none
    return format(x, spec)


def markdown(summary: dict[str, Any]) -> str:
    """The summary as markdown tables (continuous and 1 kHz discrete side by side)."""
    lines = [
        "# Linear analysis of the stabilization and tracking loops",
        "",
        "At rest, balanced gimbal, saturations off. `∞`: no crossover (infinite margin).",
        f"Discrete: plant and gyro ZOH at dt = {summary['dt_s']} s, PIs as implemented.",
        "",
        "## Plants (eq 17) and gyro (eq 18)",
        "",
        "| channel | J* (kg m²) | R (Ω) | L (H) | Kt (N m/A) | Ke (V s/rad) | source |",
        "|---|---|---|---|---|---|---|",
    ]
    for ch, p in summary["plants"].items():
        lines.append(
            f"| {ch} | {p['inertia']:.5g} | {p['resistance']:g} | {p['inductance']:g} | "
            f"{p['torque_constant']:g} | {p['back_emf_constant']:g} | {p['source']} |"
        )
    g = summary["gyro"]
    lines += ["", f"Gyro: ωn = {g['natural_frequency_rad_s']:g} rad/s, ζ = {g['damping_ratio']:g}.", ""]
    lines += [
        "## Rate loops",
        "",
        "| channel | loop | pick-off | GM (dB) c/d | PM (deg) c/d | crossover (rad/s) | "
        "inner PM (deg) | CL bandwidth (rad/s) c/d | CL DC gain | stable c/d |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["rows"]:
        c, d = r["continuous"], r["discrete"]
        inner = _fmt(c["inner"]["phase_margin_deg"], ".1f") if c["inner"] else "–"
        lines.append(
            f"| {r['channel']} | {r['structure']} | {r['pickoff'] or '–'} | "
            f"{_fmt(c['outer']['gain_margin_db'], '.2f')} / {_fmt(d['outer']['gain_margin_db'], '.2f')} | "
            f"{_fmt(c['outer']['phase_margin_deg'], '.1f')} / "
            f"{_fmt(d['outer']['phase_margin_deg'], '.1f')} | "
            f"{_fmt(c['outer']['gain_crossover_rad_s'], '.2f')} | {inner} | "
            f"{_fmt(c['closed_loop_bandwidth_rad_s'], '.2f', 'n/a')} / "
            f"{_fmt(d['closed_loop_bandwidth_rad_s'], '.2f', 'n/a')} | "
            f"{c['closed_loop_dc_gain']:.6f} | {c['closed_loop_stable']} / {d['closed_loop_stable']} |"
        )
    freqs = list(summary["rows"][0]["continuous"]["isolation_db"])
    for key, title in (
        ("isolation_db", "Isolation: base rate about the axis → LOS rate (dB, continuous)"),
        ("disturbance_db", "Disturbance torque → LOS rate (dB re 1 (rad/s)/(N m), continuous)"),
    ):
        lines += ["", f"## {title}", "", "| channel | loop | pick-off | " + " | ".join(freqs) + " |"]
        lines.append("|---|---|---|" + "---|" * len(freqs))
        for r in summary["rows"]:
            vals = " | ".join(f"{r['continuous'][key][f]:.1f}" for f in freqs)
            lines.append(f"| {r['channel']} | {r['structure']} | {r['pickoff'] or '–'} | {vals} |")
    lines += [
        "",
        "## Tracking loop (Fig 12) around each rate loop",
        "",
        "| channel | loop | pick-off | T (s) | stable | dominant poles (1/s) | bandwidth (rad/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in summary["rows"]:
        t = r["tracking"]
        dom = sorted(t["poles"], key=lambda p: -p[0])[:3]
        poles = ", ".join(f"{re:.3g}{im:+.3g}j" if im else f"{re:.3g}" for re, im in dom)
        verdict = "yes" if t["stable"] else "**NO (unstable)**"
        lines.append(
            f"| {r['channel']} | {r['structure']} | {r['pickoff'] or '–'} | {t['time_constant_s']:g} | "
            f"{verdict} | {poles} | {_fmt(t['bandwidth_rad_s'], '.2f', 'n/a')} |"
        )
    return "\n".join(lines) + "\n"


def bode_plots(model: Model, out_dir: Any) -> list[Any]:
    """Bode plots (PNG) of open loops, closed loops, disturbance and isolation; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path(out_dir)
    w = np.logspace(-1, 3.5, 600)
    combos = [("traditional", "inertial"), ("cascade", "inertial"), ("cascade", "relative")]

    def bode(path: Path, title: str, curves: list[tuple[str, Any]], unit: str) -> Path:
        fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
        for label, sys in curves:
            resp = sys(1j * w)
            ax_m.semilogx(w, 20 * np.log10(np.maximum(np.abs(resp), 1e-300)), label=label)
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(resp))), label=label)
        ax_m.set_ylabel(f"magnitude (dB re {unit})")
        ax_p.set_ylabel("phase (deg)")
        ax_p.set_xlabel("frequency (rad/s)")
        ax_m.set_title(title)
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        ax_m.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    paths = []
    ol_curves = []
    for ch in CHANNELS:
        for st in STRUCTURES:
            for name, sys in open_loops(ch, st, model).items():
                ol_curves.append((f"{ch} {st} {name}", sys))
    paths.append(bode(out / "open_loops.png", "Open loops (broken at each PI's error)", ol_curves, "1"))
    for fname, title, fn, unit in (
        ("closed_loops.png", "LOS-rate command → LOS rate", closed_loop_rate_response, "1"),
        ("disturbance.png", "Disturbance torque → LOS rate", disturbance_response, "1 (rad/s)/(N m)"),
        ("isolation.png", "Base rate → LOS rate (isolation)", isolation_response, "1"),
    ):
        curves = []
        for ch in CHANNELS:
            for st, fb in combos:
                if fname != "isolation.png" and fb == "relative":
                    continue  # identical to the inertial pick-off without base motion
                label = f"{ch} {st}" + (f" ({fb} pick-off)" if st == "cascade" else "")
                curves.append((label, fn(ch, st, fb, model)))
        paths.append(bode(out / fname, title, curves, unit))
    return paths
