"""The gimbal as a URDF: base, outer (azimuth) and inner (elevation) gimbals, from the model's
parameters, so a 3D view (Foxglove, RViz, robot_state_publisher) shows what the plant computes.

Links (docs/model.md frames): ``base_link`` (REP-103 FLU body frame, the root) → fixed, π about x →
``base`` = the paper's P (i forward, j right, k down) → joint ``azimuth`` (η, about k = z) →
``gimbal_outer`` = B (n, e, k) → joint ``elevation`` (ε, about e = y) → ``gimbal_inner`` = A
(r, e, d; r is the line of sight). All frames share the pivot, as the paper's do. A positive joint
angle is a right-handed rotation of the child about the axis, as in eqs (4), (5).

Joint limits from the motor parameters: effort = the stall torque at the voltage limit
(K_T·u_max/R), velocity = the no-load speed (u_max/K_e); travel from ``limits.<joint>.travel``
(the plant's hard stops, docs/model.md): a joint without stops (travel 0, the azimuth by default) is
``continuous``, one with stops ``revolute`` with lower/upper = ±travel. Inertials are
the bodies' tensors about the pivot (motor rotors included, as the dynamics uses them) and their
masses; shapes are simple (a disc for the inner gimbal's load, a yoke for the outer).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gimbal_plant.params import MotorParams, PlantParams

ROOT_LINK = "base_link"


def _inertial(mass: float, t) -> str:
    return (
        f'    <inertial><origin xyz="0 0 0"/><mass value="{max(mass, 1e-6):.6g}"/>'
        f'<inertia ixx="{t[0][0]:.6g}" ixy="{t[0][1]:.6g}" ixz="{t[0][2]:.6g}" '
        f'iyy="{t[1][1]:.6g}" iyz="{t[1][2]:.6g}" izz="{t[2][2]:.6g}"/></inertial>\n'
    )


def _visual(shape: str, xyz: str = "0 0 0", rpy: str = "0 0 0", color: str = "grey") -> str:
    return (
        f'    <visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{shape}</geometry>'
        f'<material name="{color}"/></visual>\n'
    )


def _joint(name: str, parent: str, child: str, axis: str, motor: MotorParams, travel: float) -> str:
    """A joint with the motor's effort and velocity limits and the travel of its stops."""
    effort = motor.torque_constant * motor.voltage_limit / motor.resistance
    velocity = motor.voltage_limit / motor.back_emf_constant
    kind = "revolute" if travel > 0.0 else "continuous"
    span = f'lower="{-travel:.6f}" upper="{travel:.6f}" ' if travel > 0.0 else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0"/><axis xyz="{axis}"/>'
        f'<limit {span}effort="{effort:.6g}" velocity="{velocity:.6g}"/></joint>\n'
    )


def gimbal_urdf(params: PlantParams | None = None, name: str = "gimbal") -> str:
    """The URDF text of the gimbal described by ``params`` (defaults: the paper's)."""
    p = params or PlantParams()
    a, b = p.body_inertias()
    yoke = '<box size="0.04 0.02 0.30"/>'
    return (
        f'<?xml version="1.0"?>\n<robot name="{name}">\n'
        '  <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material>\n'
        '  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>\n'
        '  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>\n'
        f'  <link name="{ROOT_LINK}"/>\n'
        '  <link name="base">\n'
        + _visual('<cylinder radius="0.2" length="0.02"/>', xyz="0 0 0.2")
        + "  </link>\n"
        '  <link name="gimbal_outer">\n'
        + _visual(yoke, xyz="0 0.17 0", color="blue")
        + _visual(yoke, xyz="0 -0.17 0", color="blue")
        + _visual('<box size="0.04 0.36 0.02"/>', xyz="0 0 0.16", color="blue")
        + _inertial(p.outer.mass, b)
        + "  </link>\n"
        '  <link name="gimbal_inner">\n'
        # the disc load (M = 1 kg, r = 0.14 m, Sec. 5) faces along r, the line of sight
        + _visual('<cylinder radius="0.14" length="0.02"/>', rpy=f"0 {math.pi / 2:.6f} 0", color="orange")
        + _visual('<cylinder radius="0.01" length="0.3"/>', xyz="0.15 0 0", rpy=f"0 {math.pi / 2:.6f} 0")
        + _inertial(p.inner.mass, a)
        + "  </link>\n"
        f'  <joint name="base_frd" type="fixed"><parent link="{ROOT_LINK}"/><child link="base"/>'
        f'<origin xyz="0 0 0" rpy="{math.pi:.6f} 0 0"/></joint>\n'
        + _joint("azimuth", "base", "gimbal_outer", "0 0 1", p.motor_azimuth, p.limits_azimuth.travel)
        + _joint(
            "elevation", "gimbal_outer", "gimbal_inner", "0 1 0", p.motor_elevation, p.limits_elevation.travel
        )
        + "</robot>\n"
    )


def joint_rotations(eta: float, eps: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Quaternions (x, y, z, w) of base → gimbal_outer (η about z) and gimbal_outer → gimbal_inner
    (ε about y), the transforms a robot_state_publisher computes from the URDF's joints."""
    return (
        (0.0, 0.0, math.sin(eta / 2.0), math.cos(eta / 2.0)),
        (0.0, math.sin(eps / 2.0), 0.0, math.cos(eps / 2.0)),
    )


def joint_rotations_rows(eta: Sequence[float], eps: Sequence[float]) -> list[list[float]]:
    """``joint_rotations`` of n angle pairs as 8 columns (outer x y z w, inner x y z w), the very
    doubles it gives pair by pair: the same ``math`` functions of the same halves, a column at a
    time (numpy's sin and cos are not guaranteed to round as ``math``'s do on every CPU)."""
    half_eta = [a / 2.0 for a in eta]
    half_eps = [b / 2.0 for b in eps]
    zeros = [0.0] * len(half_eta)
    return [
        zeros, zeros, list(map(math.sin, half_eta)), list(map(math.cos, half_eta)),
        zeros, list(map(math.sin, half_eps)), zeros, list(map(math.cos, half_eps)),
    ]  # fmt: skip


# base_link (FLU) → base (FRD): the URDF's fixed joint, a rotation of π about x.
STATIC_ROTATION = (1.0, 0.0, 0.0, 0.0)
