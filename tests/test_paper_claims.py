"""The claims table: each verdict follows its numeric criterion on the metrics rows, never a fixed answer."""

from __future__ import annotations

import pytest

from gimbal_ws.report import (
    TEST1,
    TEST2,
    TRACK,
    Claim,
    judge_claims,
    markdown,
    verdict,
)
from gimbal_ws.report.markdown import cell


def _row(scenario: str, loop: str, channel: str, **values) -> dict:
    row = {
        "scenario": scenario, "loop": loop, "channel": channel, "status": "ok", "command_final": 10.0,
        "overshoot_pct": 5.0, "rise_time_s": 0.1, "settling_time_s": 0.3, "steady_state_error": 0.0,
        "rms_error": 1.0, "peak_static_disturbance_Nm": 0.0,
    }  # fmt: skip
    row.update(values)
    return row


def _rows(fn) -> list[dict]:
    """Rows for every paper run and channel; ``fn(scenario, loop, channel, i)`` gives overrides."""
    out = []
    for group in (TEST1, TEST2, TRACK):
        for i, s in enumerate(group):
            for loop in ("traditional", "cascade"):
                for ch in ("elevation", "azimuth"):
                    out.append(_row(s, loop, ch, **fn(s, loop, ch, i)))
    return out


def _claims(rows) -> dict[str, Claim]:
    return {c.key: c for c in judge_claims(rows)}


def test_verdict_rules() -> None:
    assert verdict([True, True]) == "holds"
    assert verdict([True, False]) == "partly"
    assert verdict([False, False]) == "does not hold"
    assert verdict([None, None]) == "not judged"
    assert verdict([True, None]) == "holds"


def test_trend_claims_follow_the_numbers() -> None:
    rising = _claims(_rows(lambda s, lp, ch, i: {"overshoot_pct": 10.0 + 10 * i}))
    assert rising["6.1a"].verdict == "holds"
    assert "10 → 20 → 30 → 40 %" in rising["6.1a"].evidence
    falling = _claims(_rows(lambda s, lp, ch, i: {"overshoot_pct": 40.0 - 10 * i}))
    assert falling["6.1a"].verdict == "does not hold"
    one = _claims(_rows(lambda s, lp, ch, i: {"overshoot_pct": 10.0 + (10 * i if ch == "elevation" else 0)}))
    assert one["6.1a"].verdict == "partly"
    # a steady-state error that grows and exceeds 2 % of the 10 deg/s command at S4
    sse = _claims(_rows(lambda s, lp, ch, i: {"steady_state_error": 0.1 * (i + 1)}))
    assert sse["6.1b"].verdict == "holds"
    small = _claims(_rows(lambda s, lp, ch, i: {"steady_state_error": 0.01 * (i + 1)}))
    assert small["6.1b"].verdict == "does not hold"  # grows, but never beyond the band


def test_cascade_claims() -> None:
    def good(s, loop, ch, i):
        if loop == "cascade":
            return {
                "overshoot_pct": 2.0,
                "settling_time_s": 0.1,
                "steady_state_error": 0.05,
                "rms_error": 0.2,
            }
        return {"overshoot_pct": 50.0, "settling_time_s": None, "steady_state_error": 1.0, "rms_error": 3.0}

    c = _claims(_rows(good))
    for key in ("6.1c", "6.1d", "6.2b", "6.2c", "6.2d", "6.2e", "6.2g", "7a", "7b", "7c"):
        assert c[key].verdict == "holds", (key, c[key].evidence)
    assert c["6.2f"].verdict == "does not hold"  # 2 % is not zero overshoot
    assert "never" in c["6.2c"].evidence  # null settling time with step metrics = never settled

    def cascade_worse(s, loop, ch, i):
        return {"overshoot_pct": 30.0 if loop == "cascade" else 10.0, "steady_state_error": 0.5}

    w = _claims(_rows(cascade_worse))
    for key in ("6.1c", "6.1d", "6.2b", "6.2d", "6.2g", "7a", "7b"):
        assert w[key].verdict == "does not hold", key


def test_nothing_to_eliminate_is_partly() -> None:
    c = _claims(_rows(lambda s, lp, ch, i: {"steady_state_error": 0.01}))
    assert c["6.2d"].verdict == "partly"


def test_missing_runs_are_not_judged() -> None:
    rows = [r for r in _rows(lambda *a: {}) if r["scenario"] not in TEST2]
    rows += [
        _row(s, lp, ch, status="failed", overshoot_pct=None)
        for s in TEST2
        for lp in ("traditional", "cascade")
        for ch in ("elevation", "azimuth")
    ]
    c = _claims(rows)
    for key in ("6.2a", "6.2b", "6.2c", "6.2d", "7b"):
        assert c[key].verdict == "not judged", key
    assert c["6.1c"].verdict == "holds"


def test_static_unbalance_trend() -> None:
    c = _claims(_rows(lambda s, lp, ch, i: {"peak_static_disturbance_Nm": 0.745 * (i + 1)}))
    assert c["6.2a"].verdict == "holds"
    flat = _claims(_rows(lambda s, lp, ch, i: {"peak_static_disturbance_Nm": 0.745}))
    assert flat["6.2a"].verdict == "does not hold"


def test_markdown_cells_escape_pipes_and_failed_runs_are_marked() -> None:
    assert cell("|e_ss| ≤ 2 %") == "\\|e_ss\\| ≤ 2 %"
    rows = _rows(lambda *a: {})
    runs = [
        {"run": "test1_S1__traditional", "scenario": "test1_S1", "loop": "traditional", "duration_s": 3.0,
         "wall_s": None, "real_time_factor": None, "load_s": None, "error": "plant_node died"},
    ]  # fmt: skip
    text = markdown(
        rows=rows, runs=runs, figures=[], analysis=None, claims=judge_claims(rows),
        setup={"engine": "graph", "jobs": 2, "timings": {"total to the report": 1.0}, "shortened": ""},
    )  # fmt: skip
    assert "1 of 1 runs FAILED" in text and "plant_node died" in text
    claim_lines = [ln for ln in text.splitlines() if ln.startswith("| 6.1d |")]
    assert len(claim_lines) == 1 and claim_lines[0].count(" | ") == 6  # 7 cells, pipes escaped


@pytest.mark.parametrize("key", ["6.1a", "6.1b", "6.1c", "6.1d", "6.2a", "6.2b", "6.2c", "6.2d"])
def test_every_claim_states_the_paper_and_a_criterion(key: str) -> None:
    c = _claims(_rows(lambda *a: {}))[key]
    assert c.paper and c.criterion and c.section
