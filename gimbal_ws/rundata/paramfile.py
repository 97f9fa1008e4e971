"""Parameter values as one ROS 2 parameter file (a section per node, ``ros__parameters`` nested as in
src/*/config/*.yaml) that the nodes take (``--ros-args --params-file FILE``) and a scenario takes
back as settings (``gimbal-ws run SCENARIO --set FILE``): the form of ``gimbal-ws tune``'s best.yaml.

Setting keys are the scenario's parameter keys (gimbal_ws.scenario.settings): ``controller.<name>``
and ``pickoff.<name>`` are parameters of the controller node (under their ROS names), ``plant.<name>``
of the plant node, ``gyro.<name>`` of the gyro node.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from gimbal_common.params import flatten, unflatten
from gimbal_control.params import ROS_NAMES as CONTROLLER_ROS_NAMES

from gimbal_common import yamltext
from gimbal_ws.common.errors import UserError
from gimbal_ws.rundata.runconfig import PICKOFF_TO_CONTROLLER
from gimbal_ws.scenario import settings as st

NODE_OF_SECTION = {"controller": "controller", "pickoff": "controller", "plant": "plant", "gyro": "gyro"}
_FROM_ROS = {ros: core for core, ros in CONTROLLER_ROS_NAMES.items()}
_PICKOFF_FROM_ROS = {ros: core for core, ros in PICKOFF_TO_CONTROLLER.items()}


def node_parameter(key: str) -> tuple[str, str]:
    """(node name, ROS parameter name) of a parameter setting key."""
    path = st.data_path(key)
    if path[0] != "overrides" or len(path) != 3:
        raise UserError(f"{key}: not a scalar parameter of a node (controller.*, plant.*, gyro.*, pickoff.*)")
    section, name = str(path[1]), str(path[2])
    if section == "pickoff":
        return "controller", PICKOFF_TO_CONTROLLER.get(name, name)
    if section == "controller":
        return "controller", CONTROLLER_ROS_NAMES.get(name, name)
    return NODE_OF_SECTION[section], name


def param_file_text(values: dict[str, Any], header: str = "") -> str:
    """The ROS 2 parameter file of ``values`` ({setting key: value}); ``header``: comment lines."""
    nodes: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        node, name = node_parameter(key)
        nodes.setdefault(node, {})[name] = value.item() if hasattr(value, "item") else value
    doc = {node: {"ros__parameters": unflatten(flat)} for node, flat in nodes.items()}
    comments = "".join(f"# {ln}\n" if ln else "#\n" for ln in header.splitlines())
    return comments + yamltext.dump(doc, sort_keys=False, default_flow_style=False)


def settings_from_param_file(path: str | Path, source: str | None = None) -> list[st.Setting]:
    """The settings a parameter file gives a scenario: one per parameter of its ``controller``,
    ``plant`` and ``gyro`` sections (``--set FILE``)."""
    source = source or f"--set {path}"
    try:
        doc = yamltext.load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise UserError(f"{source}: not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict) or not doc:
        raise UserError(f"{source}: expected a ROS 2 parameter file (controller: {{ros__parameters: ...}})")
    out: list[st.Setting] = []
    for node, section in doc.items():
        node = str(node).lstrip("/")
        if node not in ("controller", "plant", "gyro"):
            raise UserError(f"{source}: {node}: expected a section controller:, plant: or gyro: (node names)")
        if not isinstance(section, dict) or set(section) != {"ros__parameters"} or not isinstance(
            section["ros__parameters"], dict
        ):  # fmt: skip
            raise UserError(f"{source}: {node}: expected exactly 'ros__parameters:' with a mapping")
        for name, value in flatten(section["ros__parameters"]).items():
            if node == "controller" and name in _PICKOFF_FROM_ROS:
                key = f"pickoff.{_PICKOFF_FROM_ROS[name]}"
            elif node == "controller":
                key = f"controller.{_FROM_ROS.get(name, name)}"
            else:
                key = f"{node}.{name}"
            out.append(st.Setting(key, value, source))
    return out
