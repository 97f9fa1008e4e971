"""Core checks of gimbal_plant: the shipped parameter file is the model's defaults; the URDF's
joints are the model's axes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from gimbal_plant.params import PlantParams, load_plant_params
from gimbal_plant.urdf import gimbal_urdf

ROOT = Path(__file__).resolve().parents[1]


def test_config_is_the_default_model() -> None:
    assert load_plant_params(ROOT / "config" / "plant.yaml") == PlantParams()


def test_urdf_axes() -> None:
    joints = {j.get("name"): j for j in ET.fromstring(gimbal_urdf()).iter("joint")}
    assert joints["azimuth"].find("axis").get("xyz") == "0 0 1"
    assert joints["elevation"].find("axis").get("xyz") == "0 1 0"
