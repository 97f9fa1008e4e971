"""One run, fully resolved: a scenario with one loop, as both the engine and the node graph take it.

``RunConfig`` holds the core parameters as flat dicts (the ROS parameter names the nodes declare),
the seeds, the motion spec (SI) and the step grid. ``node_parameters()`` gives each node's ROS
parameters, so the graph is configured with exactly the values the engine uses.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_common.faults import APPLIED_BY, Fault
from gimbal_common.faults import dumps as faults_param
from gimbal_common.names import CHANNELS
from gimbal_common.ros import ports, topics
from gimbal_common.timebase import period_ns, period_s, step_count
from gimbal_control.params import ROS_NAMES as CONTROLLER_ROS_NAMES
from gimbal_control.params import ControllerParams
from gimbal_plant.kinematics import stabilized_joint_rates
from gimbal_plant.params import PlantParams
from gimbal_sensors.params import GyroParams

from gimbal_ws.common.errors import UserError
from gimbal_ws.common.memo import flat_defaults as _defaults
from gimbal_ws.common.memo import flat_of
from gimbal_ws.common.memo import params as _params

# The scenario's ``pickoff`` section sets the controller's pick-off fields (the pick-off model runs
# in the controller node: docs/architecture.md).
PICKOFF_TO_CONTROLLER = {
    "source": "inner_feedback",
    "noise_dps": "pickoff_noise_dps",
    "quantization_dps": "pickoff_quantization_dps",
    **{f"delay_samples.{j}": f"pickoff_delay_samples.{j}" for j in CHANNELS},
}


@dataclass
class RunConfig:
    scenario: str
    loop: str  # cascade | traditional
    kind: str  # rate | angle
    control_rate: float
    duration: float
    plant: dict[str, Any]
    gyro: dict[str, Any]
    controller: dict[str, Any]
    motion: dict[str, Any]
    gyro_seed: int = 0
    pickoff_seed: int = 0
    split_controllers: bool = False  # one controller node per channel
    scenario_text: str = ""
    metric_settings: dict[str, Any] = field(default_factory=dict)
    faults: list[dict[str, Any]] = field(default_factory=list)  # gimbal_common.faults specs (SI)
    # external disturbance torques per joint (gimbal_plant.base.DisturbanceTorque spec, SI); {}: none
    disturbance_torque: dict[str, Any] = field(default_factory=dict)

    def fault_list(self) -> list[Fault]:
        return [Fault.from_spec(f) for f in self.faults]

    def with_kill(self, node: str, step: int) -> RunConfig:
        """This run with a node_kill of ``node`` (a node's role or a process's name) once the
        plant has done ``step``; ValueError if it has one already (the plant carries out one)."""
        if any(f.kind == "node_kill" for f in self.fault_list()):
            raise ValueError(f"{self.scenario}: the run has a node_kill already")
        kill = {"kind": "node_kill", "node": node, "start": step * self.dt}
        return dataclasses.replace(self, faults=[*self.faults, kill])

    @property
    def dt_ns(self) -> int:
        return period_ns(self.control_rate)

    @property
    def dt(self) -> float:
        return period_s(self.control_rate)

    @property
    def n_steps(self) -> int:
        return step_count(self.duration, self.dt)

    @property
    def run_name(self) -> str:
        return f"{self.scenario}__{self.loop}"

    def controller_configs(self) -> list[dict[str, Any]]:
        """Flat controller parameters per controller node (one, or one per channel)."""
        if not self.split_controllers:
            return [dict(self.controller)]
        return [{**self.controller, "channels": ch} for ch in CHANNELS]

    def controller_names(self) -> list[str]:
        """The controller node instances, in ``controller_configs`` order."""
        return [
            ports.instance_name("controller", c.get("channels", "both")) for c in self.controller_configs()
        ]

    def node_names(self) -> list[str]:
        """Every node instance of a graph run of this config (``node_parameters``' keys)."""
        return ["plant", "base_motion", "gyro", *self.controller_names()]

    def port_shape(self) -> ports.Shape:
        """Which conditional ports of the node/port table a run of this config has."""
        return ports.Shape.of_commands(self.motion["commands"], tracking=self.kind == "angle")

    def trace_metadata(self, plant_params: PlantParams | None = None) -> dict[str, Any]:
        """What RunTraces.metadata holds for a run of this config (engine and loader alike);
        ``plant_params``: this config's, when the caller has them already (core_objects)."""
        plant = flat_of(plant_params or self.core_objects()[0])
        return {
            "scenario": self.scenario,
            "loop": self.loop,
            "kind": self.kind,
            "torque_constant_az": float(plant["motor.azimuth.torque_constant"]),
            "torque_constant_el": float(plant["motor.elevation.torque_constant"]),
            "metrics": self.metric_settings,
            "params": {"plant": plant},  # as the loader reads the plant node's recorded parameters
        }

    def core_objects(self) -> tuple[PlantParams, GyroParams, list[ControllerParams]]:
        try:
            return (
                _params(PlantParams, self.plant, f"{self.scenario}: plant"),
                _params(GyroParams, self.gyro, f"{self.scenario}: gyro"),
                [
                    _params(ControllerParams, c, f"{self.scenario}: controller")
                    for c in self.controller_configs()
                ],
            )
        except ValueError as exc:
            raise UserError(f"{self.scenario}: {exc}") from exc

    def node_parameters(self, mode: str = "lockstep") -> dict[str, dict[str, Any]]:
        """ROS parameters per node name (plant, base_motion, gyro, controller[_elevation|_azimuth])."""
        common = {"mode": mode, "duration": self.duration}
        nodes: dict[str, dict[str, Any]] = {
            "plant": {**common, "control_rate": self.control_rate, **self.plant},
            "base_motion": {**common, "control_rate": self.control_rate, "motion": json.dumps(self.motion)},
            "gyro": {**common, "sample_rate": self.control_rate, "seed": self.gyro_seed, **self.gyro},
        }
        joints: list[str] = []
        for name, flat in zip(self.controller_names(), self.controller_configs(), strict=True):
            ros = {CONTROLLER_ROS_NAMES.get(k, k): v for k, v in flat.items()}
            nodes[name] = {**common, "control_rate": self.control_rate, "seed": self.pickoff_seed, **ros}
            served = topics.JOINTS if flat.get("channels", "both") == "both" else (flat["channels"],)
            joints += [j for j in served if j not in joints]
        nodes["plant"]["voltage_joints"] = [j for j in topics.JOINTS if j in joints]
        if self.disturbance_torque:  # the plant samples them itself (only given when there are any)
            nodes["plant"]["disturbance_torque"] = json.dumps(self.disturbance_torque)
        if self.faults:  # the nodes that apply faults (node_kill is the runner's)
            text = faults_param(self.fault_list())
            for name in nodes:
                if ports.role_of(name) in APPLIED_BY:
                    nodes[name]["faults"] = text
        return nodes

    def metadata(self, node_parameters: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, str]]:
        """MCAP metadata records: the run, the scenario text, and ``node_parameters``: each node's
        parameters as the run gave them (``node_parameters(mode)`` of the run's time mode)."""
        run = {
            "scenario": self.scenario,
            "loop": self.loop,
            "kind": self.kind,
            "control_rate_hz": repr(self.control_rate),
            "duration_s": repr(self.duration),
            "n_steps": str(self.n_steps),
            "gyro_seed": str(self.gyro_seed),
            "pickoff_seed": str(self.pickoff_seed),
            "torque_constant_az": repr(float(self.plant.get("motor.azimuth.torque_constant", 0.85))),
            "torque_constant_el": repr(float(self.plant.get("motor.elevation.torque_constant", 0.85))),
            "metrics": json.dumps(self.metric_settings),
        }
        params = {name: json.dumps(p, sort_keys=True) for name, p in node_parameters.items()}
        return {"run": run, "scenario": {"text": self.scenario_text}, "parameters": params}


def from_scenario(scenario: Any, loop: str, split_controllers: bool = False) -> RunConfig:
    """Resolve a loaded ``gimbal_ws.scenario.Scenario`` for one loop (overrides over the defaults)."""
    overrides = scenario.resolved_overrides(loop)
    controller = {**_defaults(ControllerParams), **overrides.get("controller", {})}
    for key, value in overrides.get("pickoff", {}).items():
        controller[PICKOFF_TO_CONTROLLER.get(key, key)] = value
    spec = scenario.spec
    plant = {**_defaults(PlantParams), **overrides.get("plant", {})}
    if spec.start == "stabilized":
        omega0 = scenario.base_motion().sample(0.0).omega
        eta0, eps0 = float(plant["initial.azimuth"]), float(plant["initial.elevation"])
        try:
            eta_d, eps_d = stabilized_joint_rates(eta0, eps0, omega0)
        except ValueError as exc:
            raise UserError(f"{scenario.name}: start: stabilized: {exc}") from exc
        plant["initial.azimuth_rate"], plant["initial.elevation_rate"] = eta_d, eps_d
    return RunConfig(
        scenario=scenario.name,
        loop=loop,
        kind=scenario.kind,
        control_rate=float(spec.control_rate),
        duration=float(spec.duration),
        plant=plant,
        gyro={**_defaults(GyroParams), **overrides.get("gyro", {})},
        controller=controller,
        motion=scenario.motion_spec(),
        gyro_seed=int(spec.seeds.gyro),
        pickoff_seed=int(spec.seeds.pickoff),
        split_controllers=split_controllers,
        scenario_text=scenario.text,
        metric_settings=spec.metrics.model_dump(),
        faults=scenario.fault_specs(),
        disturbance_torque=scenario.disturbance_torque().to_spec(),
    )


def load_configs(path: Path, loop: str | None, split: bool, settings: list | None = None) -> list[RunConfig]:
    """The run configurations of a scenario file: one per loop (``loop`` None: the file's own)."""
    from gimbal_ws.scenario.loader import load_scenario

    scenario = load_scenario(path, settings=settings)
    loops = scenario.loops if loop is None else (["traditional", "cascade"] if loop == "both" else [loop])
    return [from_scenario(scenario, lp, split_controllers=split) for lp in loops]
