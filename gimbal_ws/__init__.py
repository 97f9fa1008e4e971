"""Workspace tooling for the two-axis gimbal simulator: scenarios, runner, recorder, engine, analysis, CLI."""

__version__ = "0.1.0"
