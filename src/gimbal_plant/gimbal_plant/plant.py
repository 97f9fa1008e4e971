"""The gimbal plant: rigid body (dynamics.py) + DC motors (motor.py) + static unbalance (eq (15)),
advanced one control step at a time with zero-order-hold voltages.

State x = (eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d), los_e/los_d the integrated inertial
LOS angles (d los_e/dt = w_Ae, d los_d/dt = w_Ad: the angle receiver's truth).

Integrator: exponential RK4 of Cox and Matthews (ETDRK4). With z = (eta, eps, eta_d, eps_d, i_az, i_el)
  dz/dt = L(eps_g) z + (0, 0, n(x, t), u/L_a)
where L(eps_g) holds the motors exactly (L_a di/dt = u - R i - K_e q_dot) and the joint accelerations
M(eps_g)^-1 (K_t i - b q_dot) with the 2x2 mass matrix M of dynamics.mass_matrix frozen at the grid
point eps_g nearest to the step's initial elevation (grid of 2 pi / 1024; its matrix exponential
and phi-functions are computed once per grid point, kernels.etd_coefficients, and cached). The remainder
n = q_dd(exact rigid body) - M(eps_g)^-1 (K_t i - b q_dot) carries base motion, gyroscopic coupling,
unbalance, Coulomb friction and the tiny mass-matrix change within the step, so the stiff electrical
pole (-1486 rad/s) is integrated exactly. The LOS angles use classical RK4 (the same scheme with L = 0).

With an axis's structural mode on (params.structure.<axis>), the state also holds the rotors
(x[8:12]: angles relative to their carriers and rates) and the plant is the two-inertia model of
gimbal_plant.kernels.structure, integrated by classical RK4 (docs/model.md#structural-mode).
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import NamedTuple

import numpy as np
from gimbal_common.faults import F_LOSS_AZ, F_LOSS_EL, F_OPEN_AZ, F_OPEN_EL, F_STUCK_AZ, F_STUCK_EL

from gimbal_common import delay_line
from gimbal_plant import compiled, kernels
from gimbal_plant.base import BaseSample
from gimbal_plant.dynamics import flat_inertia, mass_matrix
from gimbal_plant.kernels import GRID
from gimbal_plant.params import ParameterError, PlantParams
from gimbal_plant.unbalance import plane_components


class PlantState(NamedTuple):
    eta: float
    eps: float
    eta_d: float
    eps_d: float
    i_az: float
    i_el: float
    los_e: float
    los_d: float
    rotor_az: float = 0.0  # the rotors (structural mode on: gimbal_plant.kernels.structure), rad
    rotor_el: float = 0.0
    rotor_az_d: float = 0.0  # rad/s
    rotor_el_d: float = 0.0


class PlantOutputs(NamedTuple):
    """Plant outputs for one instant (rad, rad/s, A, N m). omega_A = (w_Ar, w_Ae, w_Ad) in frame A,
    omega_B = (w_Bn, w_Be, w_Bk) in frame B. Disturbances: dynamic (cross coupling, B.5 / A.5) and
    static unbalance (eq (15)), about k (azimuth) and e (elevation). Immutable (a NamedTuple: built
    once per step, ~5x cheaper than a frozen dataclass)."""

    eta: float
    eps: float
    eta_d: float
    eps_d: float
    omega_A: tuple[float, float, float]
    omega_B: tuple[float, float, float]
    current_az: float
    current_el: float
    torque_motor_az: float
    torque_motor_el: float
    disturbance_dynamic_az: float
    disturbance_dynamic_el: float
    disturbance_static_az: float
    disturbance_static_el: float
    los_angle_e: float
    los_angle_d: float
    motor_position: tuple[float, float]  # the motor side (azimuth, elevation): rotor angles, rad
    motor_velocity: tuple[float, float]  # rotor rates, rad/s
    shaft_torque: tuple[float, float]  # the shafts' torques on the payloads, N m


# ETDRK4 coefficients per (linear-part parameters, h, grid point), shared by all plants in a process
_COEFF_CACHE: dict[tuple, tuple[float, ...]] = {}


def _inv2(m: np.ndarray) -> np.ndarray:
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return np.array([[m[1, 1], -m[0, 1]], [-m[1, 0], m[0, 0]]]) / det


def linear_matrix(params: PlantParams, eps_g: float) -> np.ndarray:
    """6x6 linear part L(eps_g) for z = (eta, eps, eta_d, eps_d, i_az, i_el)."""
    a, b = params.body_inertias()
    minv = _inv2(mass_matrix(a, b, eps_g))
    ma, me = params.motor_azimuth, params.motor_elevation
    lin = np.zeros((6, 6))
    lin[0, 2] = lin[1, 3] = 1.0
    lin[2:4, 4:6] = minv @ np.diag([ma.torque_constant, me.torque_constant])
    lin[2:4, 2:4] = -minv @ np.diag([ma.viscous_friction, me.viscous_friction])
    lin[4, 2] = -ma.back_emf_constant / ma.inductance
    lin[4, 4] = -ma.resistance / ma.inductance
    lin[5, 3] = -me.back_emf_constant / me.inductance
    lin[5, 5] = -me.resistance / me.inductance
    return lin


def pack_params(p: PlantParams) -> tuple[float, ...]:
    """The plant's parameters in the kernels' layout (gimbal_plant.kernels.P_*)."""
    a, b = p.body_inertias()
    ma, me = p.motor_azimuth, p.motor_elevation
    par = [0.0] * kernels.N_PARAMS
    par[kernels.P_KT_AZ], par[kernels.P_KT_EL] = ma.torque_constant, me.torque_constant
    par[kernels.P_B_AZ], par[kernels.P_B_EL] = ma.viscous_friction, me.viscous_friction
    par[kernels.P_C_AZ], par[kernels.P_C_EL] = ma.coulomb_friction, me.coulomb_friction
    par[kernels.P_S_AZ], par[kernels.P_S_EL] = ma.coulomb_smoothing_rate, me.coulomb_smoothing_rate
    par[kernels.P_A : kernels.P_A + 6] = flat_inertia(a)
    par[kernels.P_B : kernels.P_B + 6] = flat_inertia(b)
    for m, (v, i, r, ke, ind) in (
        (ma, (kernels.P_VLIM_AZ, kernels.P_ILIM_AZ, kernels.P_R_AZ, kernels.P_KE_AZ, kernels.P_L_AZ)),
        (me, (kernels.P_VLIM_EL, kernels.P_ILIM_EL, kernels.P_R_EL, kernels.P_KE_EL, kernels.P_L_EL)),
    ):
        par[v], par[i], par[r] = m.voltage_limit, m.current_limit, m.resistance
        par[ke], par[ind] = m.back_emf_constant, m.inductance
    par[kernels.P_M_EL], par[kernels.P_R_CG_EL], par[kernels.P_CG_EL] = (
        p.inner.mass, p.inner.cg_offset, p.inner.cg_angle,
    )  # fmt: skip
    par[kernels.P_M_AZ], par[kernels.P_R_CG_AZ], par[kernels.P_CG_AZ] = (
        p.outer.mass, p.outer.cg_offset, p.outer.cg_angle,
    )  # fmt: skip
    par[kernels.P_SUBSTEPS] = p.integrator.substeps
    for lim, (q, k, c) in (
        (p.limits_azimuth, (kernels.P_TRAVEL_AZ, kernels.P_STOP_K_AZ, kernels.P_STOP_C_AZ)),
        (p.limits_elevation, (kernels.P_TRAVEL_EL, kernels.P_STOP_K_EL, kernels.P_STOP_C_EL)),
    ):
        par[q], par[k], par[c] = lim.travel, lim.stop_stiffness, lim.stop_damping
    for cab, (k, c, q0) in (
        (p.cable_azimuth, (kernels.P_CABLE_K_AZ, kernels.P_CABLE_C_AZ, kernels.P_CABLE_Q0_AZ)),
        (p.cable_elevation, (kernels.P_CABLE_K_EL, kernels.P_CABLE_C_EL, kernels.P_CABLE_Q0_EL)),
    ):
        par[k], par[c], par[q0] = cab.stiffness, cab.damping, cab.neutral
    for st, m, (k_sh, c_sh), (on, k, c, jm) in zip(
        (p.structure_azimuth, p.structure_elevation),
        (ma, me),
        p.shafts(),
        (
            (kernels.P_FLEX_AZ, kernels.P_K_SH_AZ, kernels.P_C_SH_AZ, kernels.P_JM_AZ),
            (kernels.P_FLEX_EL, kernels.P_K_SH_EL, kernels.P_C_SH_EL, kernels.P_JM_EL),
        ),
        strict=True,
    ):
        if st.on:
            par[on], par[k], par[c], par[jm] = 1.0, k_sh, c_sh, m.rotor_inertia
    return tuple(float(v) for v in par)


STOP_STABILITY = 1.0  # largest |lambda| h of a joint spring-damper per substep (docs/model.md)


def _spring_rate(stiffness: float, damping: float, m: float) -> float:
    """The largest |lambda| (rad/s) of s^2 + c m s + k m = 0: a spring-damper on a joint of
    mobility m (a diagonal entry of M(eps)^-1)."""
    k, c = stiffness * m, damping * m
    disc = c * c - 4.0 * k
    return math.sqrt(k) if disc < 0.0 else 0.5 * (c + math.sqrt(disc))


_GRID_ANGLES = tuple(2.0 * math.pi * g / GRID for g in range(GRID))  # every elevation of the grid, rad


def stop_rates(params: PlantParams) -> dict[str, float]:
    """Per joint spring-damper, by its parameter prefix (``limits.<joint>`` for a stop,
    ``cable.<joint>`` for a cable restraint): the largest |lambda| (rad/s) of it on the gimbal
    (_spring_rate) with m the largest diagonal entry of M(eps)^-1 where it can act (a stop: at
    eps = +-travel for elevation; otherwise over every elevation)."""
    a, b = params.body_inertias()
    grid = _GRID_ANGLES
    out: dict[str, float] = {}
    for j, name, lim in ((0, "azimuth", params.limits_azimuth), (1, "elevation", params.limits_elevation)):
        if lim.travel <= 0.0:
            continue
        angles = (lim.travel, -lim.travel) if j == 1 else grid
        m = max(float(_inv2(mass_matrix(a, b, e))[j, j]) for e in angles)
        out[f"limits.{name}"] = _spring_rate(lim.stop_stiffness, lim.stop_damping, m)
    for j, name, cab in ((0, "azimuth", params.cable_azimuth), (1, "elevation", params.cable_elevation)):
        if cab.stiffness > 0.0 or cab.damping > 0.0:
            m = max(float(_inv2(mass_matrix(a, b, e))[j, j]) for e in grid)
            out[f"cable.{name}"] = _spring_rate(cab.stiffness, cab.damping, m)
    return out


def structure_rates(params: PlantParams) -> dict[str, float]:
    """Per axis with its structural mode on (``structure.<axis>``): the largest |lambda| (rad/s) of
    the axis's linearized two-inertia plant (payload, shaft, rotor, armature: the eigenvalues of
    structure_matrix), every pole of which the RK4 substep integrates explicitly."""
    out: dict[str, float] = {}
    for j, name in enumerate(("azimuth", "elevation")):
        if getattr(params, f"structure_{name}").on:
            out[f"structure.{name}"] = float(np.max(np.abs(np.linalg.eigvals(structure_matrix(params, j)))))
    return out


def structure_matrix(params: PlantParams, j: int) -> np.ndarray:
    """The linearized two-inertia plant of axis j (0 azimuth, 1 elevation) about rest, state (q, q_d,
    r, r_d, i): J_L q_dd = k (r - q) + c (r_d - q_d); J_m r_dd = K_t i - b r_d - k (r - q) - c (r_d -
    q_d); L_a di/dt = -R_a i - K_e r_d (the voltage its input). J_L: the payload's inertia about the
    axis (PlantParams.payload_inertia)."""
    (k, c) = params.shafts()[j]
    m = (params.motor_azimuth, params.motor_elevation)[j]
    j_l = params.payload_inertia(j)
    j_m = m.rotor_inertia
    lin = np.zeros((5, 5))
    lin[0, 1] = lin[2, 3] = 1.0
    lin[1, :4] = np.array([-k, -c, k, c]) / j_l
    lin[3, :4] = np.array([k, c, -k, -c - m.viscous_friction]) / j_m
    lin[3, 4] = m.torque_constant / j_m
    lin[4, 3] = -m.back_emf_constant / m.inductance
    lin[4, 4] = -m.resistance / m.inductance
    return lin


def check_stop_stability(params: PlantParams, h: float) -> None:
    """Refuse hard stops and cable restraints too stiff for the substep h, and structural modes whose
    two-inertia plant is too fast for it: their spring-dampers are integrated explicitly (ETDRK4's
    remainder; the two-inertia plant's RK4), stable and accurate while |lambda| h <= STOP_STABILITY."""
    for name, rate in {**stop_rates(params), **structure_rates(params)}.items():
        if rate * h > STOP_STABILITY:
            need = math.ceil(rate * h * params.integrator.substeps / STOP_STABILITY)
            what, fix = {
                "limits": ("stop too stiff", "lower stop_stiffness/stop_damping or set "),
                "cable": ("cable restraint too stiff", "lower stiffness/damping or set "),
                "structure": ("two-inertia plant (its mode and the armature's pole) too fast", "set "),
            }[name.split(".")[0]]
            raise ParameterError(
                name,
                f"{what} for the substep {h:g} s (|lambda| h = {rate * h:.2f} > {STOP_STABILITY}):"
                f" {fix}integrator.substeps >= {need}",
            )


def checked_substep(params: PlantParams, dt: float, packed: tuple[float, ...] | None = None) -> float:
    """The substep h of a control step dt (kernels.substep_length) for a plant of ``params``
    (``packed``: its pack_params, when the caller has them), refused by check_stop_stability: the
    plant's check, also for a caller that has not built the plant (a scenario's load)."""
    h = kernels.substep_length(packed if packed is not None else pack_params(params), dt)
    check_stop_stability(params, h)
    return h


class GimbalPlant:
    """Two-axis gimbal plant core (no ROS): holds the parameters (``kernel_params``), the state and the
    ETDRK4 coefficients, and calls the kernels (gimbal_plant.kernels) for the outputs and the step:
    compiled ahead of time where they are built (gimbal_plant.compiled, the same numbers),
    interpreted otherwise (``compiled_kernels`` says which)."""

    def __init__(self, params: PlantParams | None = None) -> None:
        self.params = params if params is not None else PlantParams()
        p = self.params
        a, b = p.body_inertias()
        self.inertia_A = a
        self.inertia_B = b
        self.kernel_params = pack_params(p)
        ma, me = p.motor_azimuth, p.motor_elevation
        self._lin_key = (
            flat_inertia(a),
            flat_inertia(b),
            tuple(
                (m.torque_constant, m.back_emf_constant, m.resistance, m.inductance, m.viscous_friction)
                for m in (ma, me)
            ),
        )
        self.last_applied_voltage = (0.0, 0.0)
        self._checked_dt: dict[float, float] = {}  # control step dt -> its checked substep h
        # per substep length h: (coefficients per grid point or None, whether each is filled)
        self._tables: dict[float, tuple[list, list[bool]]] = {}
        self._unb_in: object = None  # last base linear acceleration seen, and its eq (15) terms
        self._unb: tuple[float, float, float, float] = (0.0,) * 4
        self._row_of: tuple | None = None  # (linear_accel, torque, clamp, their torque row): torque_inputs
        self._kernels: ModuleType | None = None  # resolved at the first outputs or step (_step_kernels)
        self._compiled_tables: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(
        self,
        eta: float | None = None,
        eps: float | None = None,
        eta_d: float | None = None,
        eps_d: float | None = None,
        i_az: float = 0.0,
        i_el: float = 0.0,
        los_e: float = 0.0,
        los_d: float = 0.0,
    ) -> None:
        """Set the state; joint values default to params.initial, currents and LOS angles to 0; the
        rotor of an axis with its structural mode on starts at its joint's angle and rate (the shaft
        relaxed)."""
        ini = self.params.initial
        q = (
            float(ini.azimuth if eta is None else eta),
            float(ini.elevation if eps is None else eps),
            float(ini.azimuth_rate if eta_d is None else eta_d),
            float(ini.elevation_rate if eps_d is None else eps_d),
        )
        flex_az, flex_el = self.params.structure_azimuth.on, self.params.structure_elevation.on
        rotors = (q[0] * flex_az, q[1] * flex_el, q[2] * flex_az, q[3] * flex_el)
        self.state = PlantState(*q, float(i_az), float(i_el), float(los_e), float(los_d), *rotors)
        self.last_applied_voltage = (0.0, 0.0)
        self.limit_steps = LimitSteps()
        self.clamp: tuple[float, float, float, float] = kernels.NO_CLAMP  # stuck rotors (hold_stuck)
        # the drive's transport delay (azimuth, elevation; gimbal_common.delay_line): 0 V before the run
        p = self.params
        self.voltage_line = delay_line.new_lines(
            (p.motor_azimuth.voltage_delay_samples, p.motor_elevation.voltage_delay_samples)
        )
        # new_lines' layout: [n_az, ...] then [n_el, ...], so the heads are 0 exactly without a delay
        self._voltage_delayed = self.voltage_line[0] != 0.0 or self.voltage_line[1] != 0.0

    def hold_stuck(self, fault: tuple[float, ...] | None) -> None:
        """Apply the stuck_rotor faults of the step about to be output and integrated (fault: its
        fault row, gimbal_common.faults): a rotor that sticks is held at its present angle until
        the fault ends (kernels.stuck_clamp, kernels.clamp_torque)."""
        if fault is None and self.clamp == kernels.NO_CLAMP:
            return
        stuck_az, stuck_el = (0.0, 0.0) if fault is None else (fault[F_STUCK_AZ], fault[F_STUCK_EL])
        r_az, r_el = kernels.motor_angles(self.kernel_params, self.state)
        self.clamp = kernels.stuck_clamp(stuck_az, stuck_el, self.clamp, r_az, r_el)

    # --- right-hand side ------------------------------------------------------------------
    def derivative(
        self, x: tuple[float, ...], u_az: float, u_el: float, w_p: tuple, w_p_dot: tuple, lin_acc: tuple,
        torque: tuple[float, float] = (0.0, 0.0),
    ) -> list[float]:  # fmt: skip
        """Full state derivative (for reference integrators and tests; the rotors' rows 0 where no
        structural mode is on); voltages as applied, ``torque``: the external disturbance torques
        (azimuth, elevation), N m."""
        eta, eps, eta_d, eps_d, i_az, i_el = (float(v) for v in x[:6])
        par = self.kernel_params
        unb = (*kernels.unbalance_terms(*self._unbalance_masses(), *plane_components(lin_acc)), *torque)
        unb = kernels.torque_row(unb, self.clamp)
        if self.params.flexible:
            a, b = kernels.inertias(par)
            z = tuple(float(v) for v in x)
            return list(kernels.flex_derivative(par, a, b, unb, z, *w_p, *w_p_dot, u_az, u_el))
        t_az, t_el, *_ = kernels.joint_torques(par, unb, eta, eps, eta_d, eps_d, i_az, i_el)
        hdd, edd, _, wae, wad, _, _ = kernels.accelerations_fast(
            par[kernels.P_A : kernels.P_A + 6], par[kernels.P_B : kernels.P_B + 6],
            eta, eps, eta_d, eps_d, *w_p, *w_p_dot, t_az, t_el,
        )  # fmt: skip
        ma, me = self.params.motor_azimuth, self.params.motor_elevation
        di_az = (u_az - ma.resistance * i_az - ma.back_emf_constant * eta_d) / ma.inductance
        di_el = (u_el - me.resistance * i_el - me.back_emf_constant * eps_d) / me.inductance
        return [eta_d, eps_d, hdd, edd, di_az, di_el, wae, wad, 0.0, 0.0, 0.0, 0.0]

    def _unbalance_masses(self) -> tuple[float, float, float, float, float, float]:
        par = self.kernel_params
        return tuple(par[i] for i in (kernels.P_M_EL, kernels.P_R_CG_EL, kernels.P_CG_EL,
                                      kernels.P_M_AZ, kernels.P_R_CG_AZ, kernels.P_CG_AZ))  # fmt: skip

    def unbalance_inputs(self, linear_accel: tuple) -> tuple[float, float, float, float]:
        """eq (15)'s terms (kernels.U_K_EL .. U_PH_AZ) for a base linear acceleration (frame P,
        m/s^2), held over a step. Memoized on the last acceleration (usually held for many steps)."""
        la = linear_accel if type(linear_accel) is tuple else tuple(linear_accel)
        # == does not see the sign of a zero, which atan2 does when a_i < 0: recompute then.
        if la == self._unb_in and not (la[0] < 0.0 and (la[1] == 0.0 or la[2] == 0.0)):
            return self._unb
        u = kernels.unbalance_terms(*self._unbalance_masses(), *plane_components(linear_accel))
        self._unb_in, self._unb = la, u
        return u

    def torque_inputs(self, linear_accel: tuple, torque: tuple[float, float]) -> tuple[float, ...]:
        """The torque row of a step (kernels.U_*): eq (15)'s terms of the base linear acceleration,
        the external disturbance torques (azimuth, elevation), N m, and the stuck rotors' clamp
        (hold_stuck)."""
        # A step asks twice (its outputs, then its integration) with the same tuples: the row is a
        # function of their values, so the very same (immutable) objects give the row made last time.
        last = self._row_of
        if last is not None and last[0] is linear_accel and last[1] is torque and last[2] is self.clamp:
            return last[3]
        held = (*self.unbalance_inputs(linear_accel), float(torque[0]), float(torque[1]))
        row = kernels.torque_row(held, self.clamp)
        if type(linear_accel) is tuple and type(torque) is tuple:
            self._row_of = (linear_accel, torque, self.clamp, row)
        return row

    # --- outputs --------------------------------------------------------------------------
    def outputs(self, base: BaseSample, torque: tuple[float, float] = (0.0, 0.0)) -> PlantOutputs:
        """Outputs for the current state and the base sample of the same instant, under the
        external disturbance torques ``torque`` (azimuth, elevation; N m) of the step."""
        return outputs_of(self.output_row(base, torque))

    def output_row(self, base: BaseSample, torque: tuple[float, float] = (0.0, 0.0)) -> tuple[float, ...]:
        """``outputs`` as kernels.plant_outputs gives them (by kernels.O_*), without the named tuple."""
        wpi, wpj, wpk = base.omega
        dpi, dpj, dpk = base.omega_dot
        return self._step_kernels().plant_outputs(
            self.kernel_params, self.state, float(wpi), float(wpj), float(wpk),
            float(dpi), float(dpj), float(dpk), self.torque_inputs(base.linear_accel, torque),
        )  # fmt: skip

    # --- integration ----------------------------------------------------------------------
    def coefficients(self, h: float, g: int) -> tuple[float, ...]:
        """The kernels.N_COEFFICIENTS floats kernels.etdrk4_substep takes for substep h at grid point
        g (kernels.etd_coefficients: E(h/2), E(h), the phi-functions and M(eps_g)^-1 of the linear
        part L(eps_g) of linear_matrix), cached per process."""
        key = (self._lin_key, h, g)
        c = _COEFF_CACHE.get(key)
        if c is None:
            row = [0.0] * kernels.N_COEFFICIENTS
            kernels.etd_coefficients(self.kernel_params, h, g, row)
            c = _COEFF_CACHE[key] = tuple(row)
        return c

    def substep_length(self, dt: float) -> float:
        """The substep h for a control step dt; ParameterError if a hard stop is too stiff for it."""
        h = self._checked_dt.get(dt)
        if h is None:
            h = self._checked_dt[dt] = checked_substep(self.params, dt, self.kernel_params)
        return h

    def step(
        self,
        v_az: float,
        v_el: float,
        base: BaseSample,
        dt: float,
        base_next: BaseSample | None = None,
        fault: tuple[float, ...] | None = None,
        torque: tuple[float, float] = (0.0, 0.0),
    ) -> PlantState:
        """Advance one control step of dt seconds with ZOH voltages (kernels.plant_step).

        Base rate within the step: w_k + w_dot_k (t - t_k) (docs/architecture.md). If ``base_next``
        (the sample of t_k+1) is given, the secant slope (w_k+1 - w_k) / dt replaces w_dot_k, so the
        base rate is continuous across steps (w_k + w_dot_k dt != w_k+1 otherwise, an O(dt) error in
        the LOS rate under base angular acceleration that changes). Linear acceleration: base's, held.
        ``fault``: the step's fault row (gimbal_common.faults F_*): a lost command or an open
        armature circuit changes the voltage the drive acts on (kernels.faulty_voltage); stuck
        rotors are held by the clamp that ``hold_stuck`` set for the step (before its outputs).
        ``torque``: the external disturbance torques (azimuth, elevation; N m), held over the step.
        The drive's transport delay (``motor.<joint>.voltage_delay_samples``) applies the command of
        n steps before (0 V before the first), before the faults and the drive's limits.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        v_az, v_el = float(v_az), float(v_el)
        if v_az - v_az != 0.0 or v_el - v_el != 0.0:  # not finite (inf - inf and NaN - NaN are NaN)
            bad = v_az if v_az - v_az != 0.0 else v_el
            raise ValueError(f"armature voltage command must be finite, got {bad!r}")
        self.limit_steps.count(self.kernel_params, self.state, v_az, v_el)  # on the command, as metrics
        if self._voltage_delayed:  # the drive acts on v of step k - n (delay2 of no delay: v itself)
            v_az, v_el = delay_line.delay2(self.voltage_line, v_az, v_el)
        if fault is not None:
            ke_az, ke_el = self.kernel_params[kernels.P_KE_AZ], self.kernel_params[kernels.P_KE_EL]
            m_az, m_el = kernels.motor_rates(self.kernel_params, self.state)
            v_az = kernels.faulty_voltage(v_az, fault[F_LOSS_AZ], fault[F_OPEN_AZ], ke_az, m_az)
            v_el = kernels.faulty_voltage(v_el, fault[F_LOSS_EL], fault[F_OPEN_EL], ke_el, m_el)
        w0 = base.omega
        w0i, w0j, w0k = float(w0[0]), float(w0[1]), float(w0[2])
        if base_next is None:
            wd = base.omega_dot
            wdi, wdj, wdk = float(wd[0]), float(wd[1]), float(wd[2])
        else:
            w1i, w1j, w1k = base_next.omega
            wdi, wdj, wdk = kernels.base_rate_slope(w0i, w0j, w0k, float(w1i), float(w1j), float(w1k), dt)
        h = self.substep_length(dt)
        k = self._step_kernels()
        table, have = self.coefficient_table(h) if k is kernels else self._compiled_table(h)
        unb = self.torque_inputs(base.linear_accel, torque)
        while True:
            g, u_az, u_el, x = k.plant_step(
                self.kernel_params, self.state, v_az, v_el, w0i, w0j, w0k, wdi, wdj, wdk, unb, dt,
                table, have,
            )  # fmt: skip
            if g < 0:
                break
            if k is kernels:
                table[g] = self.coefficients(h, g)
            else:  # the same kernel compiled, into the table's row
                k.etd_coefficients(self.kernel_params, h, g, table[g])
            have[g] = True
        self.last_applied_voltage = (u_az, u_el)
        self.state = PlantState(*x)
        return self.state

    @property
    def compiled_kernels(self) -> bool:
        """Whether this plant's steps run the kernels compiled ahead of time (gimbal_plant.compiled)."""
        return self._step_kernels() is not kernels

    def _step_kernels(self) -> ModuleType:
        """The module whose plant_step, plant_outputs and etd_coefficients this plant calls: the
        compiled one where it is built, gimbal_plant.kernels otherwise (looked up once)."""
        if self._kernels is None:
            self._kernels = compiled.kernels() or kernels
        return self._kernels

    def _compiled_table(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(table, have) for substep h as the compiled plant_step takes them (gimbal_plant.compiled)."""
        t = self._compiled_tables.get(h)
        if t is None:
            grid = (np.zeros((GRID, kernels.N_COEFFICIENTS)), np.zeros(GRID, dtype=bool))
            t = self._compiled_tables[h] = grid
        return t

    def coefficient_table(self, h: float) -> tuple[list, list[bool]]:
        """This plant's (table, have) for substep h as kernels.plant_step reads them: table[g] the
        coefficients of grid point g once have[g]."""
        t = self._tables.get(h)
        if t is None:
            t = self._tables[h] = ([None] * GRID, [False] * GRID)
        return t


class LimitSteps:
    """Steps a plant spent at a limit, per joint (azimuth, elevation): the applied voltage at its
    limit (saturated), current foldback active (current_limited), past the travel (at_stop; at the
    step's start). Judged by the kernels the metrics use (kernels.drive_limits, kernels.at_stop), so
    /diagnostics and gimbal_ws.analysis.metrics count the same steps."""

    def __init__(self) -> None:
        self.saturated = [0, 0]
        self.current_limited = [0, 0]
        self.at_stop = [0, 0]
        self._par: tuple[float, ...] | None = None  # the parameters _clip_only was judged for
        self._clip_only: tuple[float, float] | None = None

    def count(self, par: tuple[float, ...], x: PlantState, v_az: float, v_el: float) -> None:
        k = kernels
        if par is not self._par:
            self._par, self._clip_only = par, _clip_only(par)
        if self._clip_only is not None:  # no current foldback: drive_limits without a call
            vl_az, vl_el = self._clip_only
            if v_az >= vl_az or v_az <= -vl_az:
                self.saturated[0] += 1
            if v_el >= vl_el or v_el <= -vl_el:
                self.saturated[1] += 1
            if par[k.P_TRAVEL_AZ] > 0.0 or par[k.P_TRAVEL_EL] > 0.0:
                self.at_stop[0] += int(k.at_stop(par[k.P_TRAVEL_AZ], x[k.X_ETA]))
                self.at_stop[1] += int(k.at_stop(par[k.P_TRAVEL_EL], x[k.X_EPS]))
            return
        m_az, m_el = k.motor_rates(par, x)  # the drive sees the motor's rate
        sat_az, cur_az = k.drive_limits(
            v_az, par[k.P_VLIM_AZ], par[k.P_ILIM_AZ], par[k.P_R_AZ], par[k.P_KE_AZ], m_az
        )
        sat_el, cur_el = k.drive_limits(
            v_el, par[k.P_VLIM_EL], par[k.P_ILIM_EL], par[k.P_R_EL], par[k.P_KE_EL], m_el
        )
        if sat_az or sat_el:
            self.saturated[0] += int(sat_az)
            self.saturated[1] += int(sat_el)
        if cur_az or cur_el:
            self.current_limited[0] += int(cur_az)
            self.current_limited[1] += int(cur_el)
        if par[k.P_TRAVEL_AZ] > 0.0 or par[k.P_TRAVEL_EL] > 0.0:  # at_stop is 0.0 without a stop
            self.at_stop[0] += int(k.at_stop(par[k.P_TRAVEL_AZ], x[k.X_ETA]))
            self.at_stop[1] += int(k.at_stop(par[k.P_TRAVEL_EL], x[k.X_EPS]))

    def seconds(self, dt: float) -> dict[str, float]:
        """``<what>_s.<joint>``: seconds at each limit (steps times dt)."""
        out = {}
        for what in ("saturated", "current_limited", "at_stop"):
            for j, joint in enumerate(("azimuth", "elevation")):
                out[f"{what}_s.{joint}"] = getattr(self, what)[j] * dt
        return out


def _clip_only(par: tuple[float, ...]) -> tuple[float, float] | None:
    """(voltage limit azimuth, elevation) where neither drive has a current foldback and both
    voltage limits are > 0: kernels.drive_limits of a finite command v is then (|v| >= limit, 0)
    (the clip reaches +-limit exactly when v is at or past it); None otherwise."""
    k = kernels
    vl_az, vl_el = par[k.P_VLIM_AZ], par[k.P_VLIM_EL]
    if par[k.P_ILIM_AZ] > 0.0 or par[k.P_ILIM_EL] > 0.0 or not (vl_az > 0.0 and vl_el > 0.0):
        return None
    return vl_az, vl_el


def outputs_of(o: tuple[float, ...]) -> PlantOutputs:
    """PlantOutputs from kernels.plant_outputs' tuple (by the kernels' named indices)."""
    k = kernels
    return PlantOutputs(
        o[k.O_ETA], o[k.O_EPS], o[k.O_ETA_D], o[k.O_EPS_D],
        (o[k.O_W_AR], o[k.O_W_AE], o[k.O_W_AD]), (o[k.O_W_BN], o[k.O_W_BE], o[k.O_W_BK]),
        o[k.O_I_AZ], o[k.O_I_EL], o[k.O_TM_AZ], o[k.O_TM_EL], o[k.O_TD_AZ], o[k.O_TD_EL],
        o[k.O_TS_AZ], o[k.O_TS_EL], o[k.O_LOS_E], o[k.O_LOS_D],
        (o[k.O_R_AZ], o[k.O_R_EL]), (o[k.O_R_AZ_D], o[k.O_R_EL_D]), (o[k.O_TSH_AZ], o[k.O_TSH_EL]),
    )  # fmt: skip
