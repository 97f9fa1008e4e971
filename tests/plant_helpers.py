"""Shared helpers for the plant tests: random inertia tensors and reference kinematics, and the check
that a bad plant override is refused in one line at its own line of the scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gimbal_plant.dynamics import c_ab, c_bp, rigid_body_accelerations
from gimbal_plant.params import PlantParams


def random_inertia(rng: np.random.Generator, scale: float = 0.01) -> np.ndarray:
    """A physical inertia tensor (triangle inequality) in a random orientation: products non-zero."""
    while True:
        p = rng.uniform(0.3, 1.5, 3)
        if p[0] < p[1] + p[2] and p[1] < p[0] + p[2] and p[2] < p[0] + p[1]:
            break
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q @ np.diag(p) @ q.T * scale


def random_state(rng: np.random.Generator) -> dict:
    return dict(
        eta=rng.uniform(-np.pi, np.pi),
        eps=rng.uniform(-np.pi, np.pi),
        eta_d=rng.normal() * 2.0,
        eps_d=rng.normal() * 2.0,
        w_p=rng.normal(size=3),
        w_p_dot=rng.normal(size=3) * 3.0,
        T_az=rng.normal() * 0.05,
        T_el=rng.normal() * 0.05,
    )


def reference_motion(A, B, s: dict) -> dict:
    """Accelerations and body rates/accelerations (frames B and A) for a state from the contract."""
    hdd, edd = rigid_body_accelerations(A, B, **s)
    cbp, cab = c_bp(s["eta"]), c_ab(s["eps"])
    w_p = np.asarray(s["w_p"])
    wb = cbp @ w_p + np.array([0.0, 0.0, s["eta_d"]])
    wa = cab @ wb + np.array([0.0, s["eps_d"], 0.0])
    dwb = cbp @ s["w_p_dot"] + np.cross(cbp @ w_p, [0.0, 0.0, s["eta_d"]]) + np.array([0.0, 0.0, hdd])
    dwa = cab @ dwb + np.cross(cab @ wb, [0.0, s["eps_d"], 0.0]) + np.array([0.0, edd, 0.0])
    return dict(eta_dd=hdd, eps_dd=edd, wb=wb, wa=wa, dwb=dwb, dwa=dwa)


def balanced_plant() -> dict:
    """Flat plant parameters without unbalance: no products of inertia, no CG offsets (the linear
    analysis's plant, which the engine tests compare against)."""
    flat = PlantParams().to_flat()
    for body in ("inner", "outer"):
        flat[f"{body}.inertia"] = [*flat[f"{body}.inertia"][:3], 0.0, 0.0, 0.0]
        flat[f"{body}.cg_offset"] = 0.0
    return flat


def balanced_rate_run(scenario: str, loop: str, duration: float, base, commands, **controller):
    """An engine RunConfig of a rate run of ``loop`` on the balanced plant at 1 kHz: default gyro and
    controller parameters (``controller`` overrides some), ``base`` motion and LOS-rate ``commands``
    (gimbal_plant.base BaseMotion and CommandProfile)."""
    from gimbal_control.params import ControllerParams
    from gimbal_sensors.params import GyroParams

    from gimbal_ws.rundata.runconfig import RunConfig

    return RunConfig(
        scenario=scenario,
        loop=loop,
        kind="rate",
        control_rate=1000.0,
        duration=duration,
        plant=balanced_plant(),
        gyro=GyroParams().to_flat(),
        controller={**ControllerParams().to_flat(), "structure": loop, **controller},
        motion={"base": base.to_spec(), "commands": commands.to_spec()},
    )


def assert_plant_override_refused(tmp_path: Path, body: str, words: str) -> None:
    """A scenario whose only plant override is ``body`` (one line) fails to load with one error, at
    that line (6), saying ``words``."""
    from gimbal_ws.scenario.loader import ScenarioError, load_scenario

    path = tmp_path / "bad.yaml"
    path.write_text(f"version: 1\nname: bad\nduration: 1 s\noverrides:\n  plant:\n    {body}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert len(info.value.errors) == 1 and info.value.line == 6, str(info.value)
    assert words in str(info.value)
