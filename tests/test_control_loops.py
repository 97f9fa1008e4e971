"""Traditional / cascade / tracking wiring and the controller's parameters."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from gimbal_control.controller import GimbalController
from gimbal_control.params import ControllerParams, NotchParams, ParameterError, load_controller_params

CONFIG = Path(__file__).resolve().parents[1] / "src/gimbal_control/config/controller.yaml"
DT = 1e-3
NAN = math.nan


def test_config_file_equals_defaults_and_cites_paper_gains() -> None:
    p = load_controller_params(CONFIG)
    assert p == ControllerParams()
    assert (p.elevation.outer.kp, p.elevation.outer.ki) == (0.09, 12.5)  # eq (16)
    assert (p.azimuth.outer.kp, p.azimuth.outer.ki) == (0.5, 12.5)  # eq (16)
    assert (p.azimuth.inner.kp, p.azimuth.inner.ki) == (40.0, 5.0)  # eq (19)
    assert p.tracking.time_constant == 0.08 and p.voltage_limit == 27.0
    assert ControllerParams.from_flat(p.to_flat()) == p


@pytest.mark.parametrize(
    ("flat", "msg"),
    [
        ({"structure": "pid"}, "structure: must be one of traditional, cascade"),
        ({"azimuth.inner.ki": -1.0}, "azimuth.inner.ki: must be >= 0"),
        ({"tracking.time_constant": 0.0}, "tracking.time_constant: must be > 0"),
        ({"voltage_limit": "27"}, "voltage_limit: must be a number"),
        ({"elevation.outer.kp": math.inf}, "elevation.outer.kp: must be finite"),
        ({"elevation.middle.kp": 1.0}, "elevation.middle.kp: unknown parameter"),
    ],
)
def test_bad_parameters(flat: dict, msg: str) -> None:
    with pytest.raises(ParameterError, match=msg.replace(".", r"\.")):
        ControllerParams.from_flat(flat)


def test_traditional_wiring_uses_gyro_e_for_elevation_and_d_for_azimuth() -> None:
    c = GimbalController(ControllerParams(structure="traditional"), DT)
    v_az, v_el = c.step(1.0, 2.0, NAN, NAN, (9.0, 0.5, 1.0), NAN, NAN, NAN, NAN)
    # first sample, tustin: u = (Kp + Ki dt / 2) e
    assert v_el == pytest.approx((0.09 + 12.5 * DT / 2) * 0.5)
    assert v_az == pytest.approx((0.5 + 12.5 * DT / 2) * 1.0)


def test_cascade_wiring() -> None:
    c = GimbalController(ControllerParams(), DT)
    v_az, v_el = c.step(1.0, 0.0, NAN, NAN, (0.0, 0.0, 0.0), 0.3, 0.1, NAN, NAN)
    ref_el = (0.09 + 12.5 * DT / 2) * 1.0
    assert c.loops["elevation"].rate_reference == pytest.approx(ref_el)
    assert v_el == pytest.approx((40.0 + 5.0 * DT / 2) * (ref_el - 0.1))
    assert v_az == pytest.approx((40.0 + 5.0 * DT / 2) * (0.0 - 0.3))


def _first_order_loop(structure: str, steps: int = 3000) -> np.ndarray:
    """Rate loop around w' = (K v - w) / tau, ideal sensors: the loop must track a 0.2 rad/s step."""
    c = GimbalController(ControllerParams(structure=structure, channels="elevation"), DT)
    w, out = 0.0, []
    for _ in range(steps):
        v_az, v_el = c.step(0.2, NAN, NAN, NAN, (0.0, w, 0.0), NAN, w, NAN, NAN)
        assert v_az is None
        w += DT * (1.2 * v_el - w) / 0.05
        out.append(w)
    return np.array(out)


@pytest.mark.parametrize("structure", ["traditional", "cascade"])
def test_loops_track_a_rate_step_with_zero_steady_state_error(structure: str) -> None:
    w = _first_order_loop(structure)
    assert w[-1] == pytest.approx(0.2, rel=1e-3)


def test_tracking_loop_rate_command_and_closed_loop() -> None:
    p = ControllerParams(mode="tracking", channels="azimuth", structure="traditional")
    c = GimbalController(p, DT)
    c.step(NAN, NAN, NAN, 0.1, (0.0, 0.0, 0.0), NAN, NAN, NAN, 0.02)
    assert c.last_rate_cmd["azimuth"] == pytest.approx((0.1 - 0.02) / 0.08)
    # integrating plant lambda' = w, w' = (K v - w)/tau: the angle settles at the command
    c.reset()
    lam, w = 0.0, 0.0
    for _ in range(6000):
        v_az, _ = c.step(NAN, NAN, NAN, 0.1, (0.0, 0.0, w), NAN, NAN, NAN, lam)
        w += DT * (1.2 * v_az - w) / 0.05
        lam += DT * w
    assert lam == pytest.approx(0.1, rel=1e-3)


def test_runtime_gain_change_and_unserved_channel() -> None:
    c = GimbalController(ControllerParams(channels="azimuth"), DT)
    c.set_gains("azimuth", outer=(1.0, 10.0), inner=(30.0, 2.0))
    assert c.loops["azimuth"].outer.kp == 1.0 and c.loops["azimuth"].inner.ki == 2.0
    with pytest.raises(ValueError, match="not served"):
        c.set_gains("elevation", outer=(1.0, 1.0))
    with pytest.raises(ValueError, match="not finite"):
        c.step(NAN, NAN, NAN, NAN, (0.0, 0.0, 0.0), 0.0, 0.0, NAN, NAN)


def test_make_pickoff_follows_inner_feedback() -> None:
    c = GimbalController(ControllerParams(inner_feedback="relative"), DT)
    assert c.make_pickoff().measure(1.0, 2.0, 3.0, 4.0) == (1.0, 2.0)


def test_a_partial_parameter_set_changes_only_what_it_names(tmp_path) -> None:
    """from_flat starts from each nested section's own defaults (the outer PI's ki is 12.5, not
    PIGains' 0), whether from a dict or a parameter file naming one gain."""
    default = ControllerParams()
    partial = ControllerParams.from_flat({"elevation.outer.kp": 0.2})
    assert partial.elevation.outer.ki == default.elevation.outer.ki != 0.0
    assert partial.elevation.inner == default.elevation.inner
    path = tmp_path / "gain.yaml"
    path.write_text("/**:\n  ros__parameters:\n    elevation:\n      outer: {kp: 0.2}\n")
    assert ControllerParams.load(path) == partial


@pytest.mark.parametrize(
    "params",
    [
        ControllerParams(),
        ControllerParams(structure="traditional"),
        ControllerParams(channels="elevation", voltage_limit=0.5),  # saturates: the flags go round
        ControllerParams(mode="tracking", channels="azimuth"),
    ],
    ids=["cascade", "traditional", "one-channel-saturating", "tracking"],
)
def test_the_state_kept_between_steps_is_the_loops_state(params: ControllerParams) -> None:
    """A controller hands its kernel the state the kernel returned last and parameters built
    once: the same voltages as one whose state and parameters are rebuilt from its loops every
    step, also across a change of gains, filters and the tracking time constant."""
    kept, rebuilt = GimbalController(params, DT), GimbalController(params, DT)
    rng = np.random.default_rng(3)
    for k in range(600):
        if k == 200:
            for c in (kept, rebuilt):
                for ch in c.loops:
                    inner = (30.0, 2.0) if c.loops[ch].inner is not None else None
                    c.set_gains(ch, outer=(0.3, 9.0), inner=inner)
        if k == 300:
            for c in (kept, rebuilt):
                for ch in c.loops:
                    g = params.gains(ch)
                    c.set_filters(ch, NotchParams(enabled=True, frequency_hz=40.0), g.lowpass)
        if k == 400 and params.mode == "tracking":
            for c in (kept, rebuilt):
                c.set_tracking_time_constant(0.2)
        rebuilt.load_state(rebuilt.kernel_state)  # the state as the loops hold it
        rebuilt._params = None  # noqa: SLF001 - the parameters as the loops hold them
        x = rng.normal(size=6)
        inputs = (x[0], x[1], x[2], x[3], (0.0, x[4], x[5]), x[4] * 0.5, x[5] * 0.5, x[2] * 0.1, x[3] * 0.1)
        assert kept.step(*inputs) == rebuilt.step(*inputs)
    # NaN (a traditional loop's reference) equals NaN here
    np.testing.assert_array_equal(kept.kernel_state, rebuilt.kernel_state)
    assert kept.last_rate_cmd == rebuilt.last_rate_cmd
