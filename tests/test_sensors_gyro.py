"""Rate gyro: exact ZOH discretization of eq (18), noise, saturation, quantization, parameters."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from gimbal_sensors.gyro import RateGyro
from gimbal_sensors.params import GyroParams, ParameterError, load_gyro_params
from scipy import signal

from gimbal_sensors import kernels as sk

CONFIG = Path(__file__).resolve().parents[1] / "src/gimbal_sensors/config/gyro.yaml"
DT = 1e-3
DEG = math.pi / 180


def _run(gyro: RateGyro, u: np.ndarray) -> np.ndarray:
    """Measurements y_0..y_N for inputs u_0..u_{N-1} (rows of 3)."""
    ys = [gyro.initial_output(u[0])]
    ys += [gyro.step(uk) for uk in u]
    return np.array(ys)


def test_step_response_equals_continuous_at_sample_instants() -> None:
    n = 400
    y = _run(RateGyro(GyroParams(), DT), np.tile([1.0, 2.0, -3.0], (n, 1)))
    wn, z = 50.0, 0.7
    wd = wn * math.sqrt(1 - z**2)
    t = np.arange(n + 1) * DT
    unit = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t))
    np.testing.assert_allclose(y, np.outer(unit, [1.0, 2.0, -3.0]), rtol=0, atol=1e-9)


def test_frequency_response_matches_eq18() -> None:
    """Discrete response of the gyro = exact ZOH equivalent of 2500/(s^2+70s+2500); within 0.1 % of
    the continuous eq (18) once the hold's half-sample delay e^{-jw dt/2} is removed,
    up to 4 % of Nyquist (126 rad/s = 2.5 wn, where |G| is already -16 dB)."""
    par = RateGyro(GyroParams(), DT).kernel_params  # the filter the kernels run
    phi = np.array([[par[sk.G_P00], par[sk.G_P01]], [par[sk.G_P10], par[sk.G_P11]]])
    gam = np.array([par[sk.G_G0], par[sk.G_G1]])
    w = np.logspace(0, math.log10(0.04 * math.pi / DT), 50)
    z = np.exp(1j * w * DT)
    h_disc = np.array([np.array([1.0, 0.0]) @ np.linalg.solve(zi * np.eye(2) - phi, gam) for zi in z])
    # independent ZOH equivalent (scipy) of the printed transfer function
    num, den, _ = signal.cont2discrete(([2500.0], [1.0, 70.0, 2500.0]), DT, method="zoh")
    _, h_ref = signal.freqz(num.ravel(), den, worN=w * DT)
    np.testing.assert_allclose(h_disc, h_ref, rtol=1e-9)
    h_cont = 2500.0 / ((1j * w) ** 2 + 70.0 * 1j * w + 2500.0)
    err = np.abs(h_disc * np.exp(1j * w * DT / 2) / h_cont - 1)
    assert err.max() < 1e-3, err.max()


def test_steady_initial_state() -> None:
    g = RateGyro(GyroParams(initial_state="steady"), DT)
    u = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(g.initial_output(u), u)
    np.testing.assert_allclose(g.step(u), u, atol=1e-15)


def test_seeded_noise_repeats_and_seed_matters() -> None:
    p = GyroParams(
        arw_deg_per_sqrt_h=0.5,
        bias_instability=GyroParams().bias_instability.__class__(model="gauss_markov", sigma_dps=0.01),
    )
    u = np.zeros((200, 3))
    a, b = _run(RateGyro(p, DT, seed=7), u), _run(RateGyro(p, DT, seed=7), u)
    c = _run(RateGyro(p, DT, seed=8), u)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    g = RateGyro(p, DT, seed=7)
    _run(g, u)
    g.reset()
    assert np.array_equal(_run(g, u), a)


def test_arw_statistics() -> None:
    n_dps = 1.0  # deg/sqrt(h)
    g = RateGyro(GyroParams(arw_deg_per_sqrt_h=n_dps), DT, seed=3)
    y = _run(g, np.zeros((40000, 3)))
    expected = n_dps * DEG / 60 / math.sqrt(DT)
    std = y.std()
    n = y.size
    assert abs(std / expected - 1) < 4 / math.sqrt(2 * n)  # 4 sigma of the sample std
    assert abs(y.mean()) < 4 * expected / math.sqrt(n)


def test_gauss_markov_stationary_std() -> None:
    from gimbal_sensors.params import BiasInstabilityParams

    bi = BiasInstabilityParams(model="gauss_markov", sigma_dps=0.1, correlation_time=0.01)
    g = RateGyro(GyroParams(bias_instability=bi), DT, seed=1)
    y = _run(g, np.zeros((60000, 3)))
    # 60 s / 0.01 s = 6000 correlation times per axis: relative std error ~ 1/sqrt(3 * 6000 / 2)
    assert abs(y.std() / (0.1 * DEG) - 1) < 0.05


def test_bias_scale_saturation_quantization() -> None:
    p = GyroParams(
        initial_state="steady",
        bias_dps=(1.0, 0.0, 0.0),
        scale_factor_error=(0.0, 0.01, 0.0),
        input_range_dps=100.0,
    )
    g = RateGyro(p, DT)
    y = g.initial_output([0.0, 1.0, 500 * DEG])
    np.testing.assert_allclose(y, [1.0 * DEG, 1.01, 100 * DEG])
    q = RateGyro(GyroParams(initial_state="steady", quantization_dps=0.1), DT)
    y = q.initial_output([0.123 * DEG, -0.149 * DEG, 0.0])
    np.testing.assert_allclose(y, [0.1 * DEG, -0.1 * DEG, 0.0], atol=1e-15)
    off = RateGyro(GyroParams(initial_state="steady", saturate=False, input_range_dps=1.0), DT)
    assert off.initial_output([0.0, 0.0, 10.0])[2] == pytest.approx(10.0)


def test_config_file_equals_defaults() -> None:
    assert load_gyro_params(CONFIG) == GyroParams()
    assert GyroParams.from_flat(GyroParams().to_flat()) == GyroParams()


@pytest.mark.parametrize(
    ("flat", "field"),
    [
        ({"natural_frequency": 0.0}, "natural_frequency"),
        ({"damping_ratio": float("nan")}, "damping_ratio"),
        ({"arw_deg_per_sqrt_h": float("inf")}, "arw_deg_per_sqrt_h"),
        ({"initial_state": "moving"}, "initial_state"),
        ({"bias_dps": [0.0, 0.0]}, "bias_dps"),
        ({"saturate": 1}, "saturate"),
        ({"bias_instability.model": "pink"}, "bias_instability.model"),
        ({"bias_instability.correlation_time": -1.0}, "bias_instability.correlation_time"),
        ({"scale_factor_error": [0.0, 1.5, 0.0]}, "scale_factor_error"),
        ({"natural_frequncy": 50.0}, "natural_frequncy"),
    ],
)
def test_bad_parameters_name_the_field(flat: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        GyroParams.from_flat(flat, source="x.yaml")
    assert str(info.value).startswith(f"x.yaml: {field}")


def test_bad_yaml_file(tmp_path: Path) -> None:
    f = tmp_path / "g.yaml"
    f.write_text("gyro_node:\n  ros__parameters:\n    bias_instability: {model: pink}\n")
    with pytest.raises(ParameterError, match="bias_instability.model: must be one of none"):
        load_gyro_params(f)
