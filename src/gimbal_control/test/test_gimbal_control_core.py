"""Core checks of gimbal_control: the shipped parameter file is the default controller."""

from __future__ import annotations

from pathlib import Path

from gimbal_control.params import ControllerParams, load_controller_params

ROOT = Path(__file__).resolve().parents[1]


def test_config_is_the_default_controller() -> None:
    assert load_controller_params(ROOT / "config" / "controller.yaml") == ControllerParams()
