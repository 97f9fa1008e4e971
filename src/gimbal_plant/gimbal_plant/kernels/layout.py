"""The plant kernels' layouts (named indices, never positions), and the parameter accessors:

X_*  the state (PlantState's order)
P_*  the parameters (GimbalPlant.kernel_params, packed by gimbal_plant.plant.pack_params)
U_*  a step's torque row, held over the step: the eq (15) terms of one base linear acceleration
     (torques.unbalance_terms), the external disturbance torques (N m) on the joints, and a stuck
     rotor's clamp (faults.stuck_clamp)
O_*  the outputs of one instant (step.plant_outputs; PlantOutputs names them)
coefficients: the N_COEFFICIENTS floats of GimbalPlant.coefficients for one (h, grid point).
"""

from __future__ import annotations

import math

GRID = 1024  # elevation grid points per turn for the frozen mass matrix of the linear part
TWO_PI = 2.0 * math.pi
N_COEFFICIENTS = 124

# state
X_ETA, X_EPS, X_ETA_D, X_EPS_D, X_I_AZ, X_I_EL, X_LOS_E, X_LOS_D = range(8)
# the rotors of the axes whose structural mode is on: angle relative to their carrier (azimuth: the
# base P about k; elevation: the outer gimbal B about e) and its rate (structure.py); unused (0) else
X_R_AZ, X_R_EL, X_R_AZ_D, X_R_EL_D = 8, 9, 10, 11
N_STATE = 12

# parameters
P_KT_AZ, P_KT_EL = 0, 1  # motor torque constants, N m/A
P_B_AZ, P_B_EL = 2, 3  # viscous friction, N m s/rad
P_C_AZ, P_C_EL = 4, 5  # Coulomb friction, N m
P_S_AZ, P_S_EL = 6, 7  # Coulomb smoothing rate, rad/s
P_A = 8  # 6 floats: inertia of A, flat (dynamics.flat_inertia)
P_B = 14  # 6 floats: inertia of B, flat
P_VLIM_AZ, P_ILIM_AZ, P_R_AZ, P_KE_AZ, P_L_AZ = 20, 21, 22, 23, 24  # azimuth drive and armature
P_VLIM_EL, P_ILIM_EL, P_R_EL, P_KE_EL, P_L_EL = 25, 26, 27, 28, 29  # elevation drive and armature
P_M_EL, P_R_CG_EL, P_CG_EL = 30, 31, 32  # inner gimbal: mass, CG offset, CG angle (eq 15)
P_M_AZ, P_R_CG_AZ, P_CG_AZ = 33, 34, 35  # outer gimbal
P_SUBSTEPS = 36  # integrator substeps per control step
P_TRAVEL_AZ, P_STOP_K_AZ, P_STOP_C_AZ = 37, 38, 39  # azimuth travel +-rad (0: none), stop N m/rad, N m s/rad
P_TRAVEL_EL, P_STOP_K_EL, P_STOP_C_EL = 40, 41, 42  # elevation travel and its stops
P_CABLE_K_AZ, P_CABLE_C_AZ, P_CABLE_Q0_AZ = 43, 44, 45  # azimuth cable: N m/rad, N m s/rad, rad
P_CABLE_K_EL, P_CABLE_C_EL, P_CABLE_Q0_EL = 46, 47, 48  # elevation cable restraint
# structural mode per axis (structure.py): on (1.0) or off, shaft k N m/rad and c N m s/rad, rotor J_m
P_FLEX_AZ, P_K_SH_AZ, P_C_SH_AZ, P_JM_AZ = 49, 50, 51, 52
P_FLEX_EL, P_K_SH_EL, P_C_SH_EL, P_JM_EL = 53, 54, 55, 56
N_PARAMS = 57

# The step's torque row (the ``unb`` row of the step and output kernels), held over the step: eq (15),
# T_S-EL = k_el cos(ph_el + eps), T_S-AZ = k_az cos(ph_az + eta); then the external disturbance
# torques about k (azimuth) and e (elevation), N m (a scenario's disturbance_torque:): the first
# N_UNBALANCE, the engine's per-step input; then a stuck rotor's clamp per joint: on (1.0) or off,
# and the angle it holds (gimbal_common.faults stuck_rotor; clamp_torque).
U_K_EL, U_PH_EL, U_K_AZ, U_PH_AZ, U_TX_AZ, U_TX_EL = range(6)
N_UNBALANCE = 6
U_CLAMP_AZ, U_HOLD_AZ, U_CLAMP_EL, U_HOLD_EL = 6, 7, 8, 9
N_TORQUE_ROW = 10
NO_CLAMP = (0.0, 0.0, 0.0, 0.0)

# outputs
O_ETA, O_EPS, O_ETA_D, O_EPS_D = 0, 1, 2, 3
O_W_AR, O_W_AE, O_W_AD = 4, 5, 6  # omega_A, frame A
O_W_BN, O_W_BE, O_W_BK = 7, 8, 9  # omega_B, frame B
O_I_AZ, O_I_EL = 10, 11  # armature currents
O_TM_AZ, O_TM_EL = 12, 13  # motor torques
O_TD_AZ, O_TD_EL = 14, 15  # dynamic disturbance (A.5), (B.4)/(B.5)
O_TS_AZ, O_TS_EL = 16, 17  # static unbalance (eq 15)
O_LOS_E, O_LOS_D = 18, 19  # integrated inertial LOS angles
# the motor side (structure.py): rotor angles and rates relative to their carriers, and the shaft
# torques on the payloads; on an axis without its structural mode, the joint's and the motor torque
O_R_AZ, O_R_EL, O_R_AZ_D, O_R_EL_D, O_TSH_AZ, O_TSH_EL = 20, 21, 22, 23, 24, 25
N_OUTPUTS = 26


def grid_index(eps: float) -> int:
    """Grid point nearest to the elevation eps (of GRID per turn)."""
    return round((eps % TWO_PI) / TWO_PI * GRID) % GRID


def inertias(par) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The flat inertias of A and B (par[P_A : P_A + 6], par[P_B : P_B + 6]) as tuples."""
    return (
        (par[P_A], par[P_A + 1], par[P_A + 2], par[P_A + 3], par[P_A + 4], par[P_A + 5]),
        (par[P_B], par[P_B + 1], par[P_B + 2], par[P_B + 3], par[P_B + 4], par[P_B + 5]),
    )


def flexible(par) -> bool:
    """Whether an axis has its structural mode on (the two-inertia plant, structure.py)."""
    return par[P_FLEX_AZ] != 0.0 or par[P_FLEX_EL] != 0.0


def motor_rates(par, x) -> tuple[float, float]:
    """The motor-side rates (azimuth, elevation) of the state x: the rotor's where the axis's
    structural mode is on, the joint's (the rotor turns with it) otherwise, rad/s."""
    r_az = x[X_R_AZ_D] if par[P_FLEX_AZ] != 0.0 else x[X_ETA_D]
    r_el = x[X_R_EL_D] if par[P_FLEX_EL] != 0.0 else x[X_EPS_D]
    return r_az, r_el


def motor_angles(par, x) -> tuple[float, float]:
    """The motor-side angles (azimuth, elevation) of the state x (as motor_rates), rad."""
    r_az = x[X_R_AZ] if par[P_FLEX_AZ] != 0.0 else x[X_ETA]
    r_el = x[X_R_EL] if par[P_FLEX_EL] != 0.0 else x[X_EPS]
    return r_az, r_el


def substep_length(par, dt: float) -> float:
    """The integrator's substep h for a control step dt."""
    return dt / par[P_SUBSTEPS]
