"""A gyro with every error source on, which the compiled-versus-interpreted tests share (the engine's
loop and the nodes' kernels): noise, bias, Gauss-Markov bias instability, scale-factor errors,
quantization, and an input range below vibration_2hz's LOS rate (the gyro saturates)."""

NOISY_GYRO = {
    "arw_deg_per_sqrt_h": 0.5,
    "bias_dps": [0.01, -0.02, 0.03],
    "bias_instability.model": "gauss_markov",
    "bias_instability.sigma_dps": 0.02,
    "bias_instability.correlation_time": 10.0,
    "scale_factor_error": [0.001, -0.002, 0.0005],
    "quantization_dps": 0.001,
    "input_range_dps": 2.0,
    "saturate": True,
}
