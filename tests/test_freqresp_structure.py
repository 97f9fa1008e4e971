"""The structural mode seen through gimbal-ws freqresp: the command-to-LOS-rate response of the
traditional loop (whose loop gain is far below 1 at the mode, so the closed loop is the forward path
through the two-inertia plant) peaks at the mode's 80 Hz, the measured response on the linear
prediction, which includes the two-inertia plant (gimbal_ws.analysis.linear)."""

from __future__ import annotations

from pathlib import Path

import pytest

from gimbal_ws.analysis.frequency_response import run_freqresp
from gimbal_ws.scenario.settings import parse_assignment

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "test1_S1.yaml"
MODE = [
    "plant.structure.elevation.frequency=80 Hz",
    "plant.structure.elevation.damping_ratio=0.05",
    "plant.integrator.substeps=2",
]
FREQS = [40.0, 80.0, 125.0]


def _points(settings: list[str]):
    settings_ = [parse_assignment(s) for s in settings]
    points, _, _ = run_freqresp(SCENARIO, "cmd.elevation", "elevation", FREQS, None, "traditional", settings_)
    return points


def test_the_mode_peaks_in_the_measured_response_where_the_linear_model_puts_it() -> None:
    flex, rigid = _points(MODE), _points([])
    for p in flex:
        assert p.coherence > 0.999
        assert p.gain_db == pytest.approx(p.linear_gain_db, abs=0.1), p
        assert p.phase_deg == pytest.approx(p.linear_phase_deg, abs=1.0), p
    low, peak, high = (p.gain_db for p in flex)
    assert peak > low + 2.0 and peak > high + 10.0  # measured -41.3, -38.7, -58.3 dB
    assert peak > rigid[1].gain_db + 10.0  # the rigid plant: -50.8 dB at 80 Hz
