"""Scenario files: schema (version 1), line-aware loading, conversion to SI core objects.

``load_scenario(path) -> Scenario`` (``.base_motion()``, ``.commands()``, ``.overrides``, ``.text``);
format in docs/scenarios.md.
"""

from gimbal_ws.scenario.loader import (
    PAPER_SCENARIOS,
    SCENARIO_DIR,
    Scenario,
    ScenarioError,
    list_scenarios,
    load_scenario,
    load_scenario_set,
    load_scenario_text,
    paper_scenario_paths,
)

__all__ = [
    "PAPER_SCENARIOS",
    "SCENARIO_DIR",
    "Scenario",
    "ScenarioError",
    "list_scenarios",
    "load_scenario",
    "load_scenario_set",
    "load_scenario_text",
    "paper_scenario_paths",
]
