# Rate gyro model defaults (gimbal_sensors.params.GyroParams); tests check this file equals them.
# See docs/sensors.md for every choice.
/**:
  ros__parameters:
    natural_frequency: 50.0      # rad/s; eq (18): wn^2 = 2500 (the text's "50 Hz" would be 314 rad/s)
    damping_ratio: 0.7           # eq (18): 2 zeta wn = 70; Table 2 range 0.4..1.0
    initial_state: rest          # rest | steady (filter at the steady state of the first true rate)
    input_range_dps: 1000.0      # deg/s; Table 2: the 475T spans +-40..+-1000 deg/s
    saturate: true               # clip the measurement to +-input_range_dps
    scale_factor_error: [0.0, 0.0, 0.0]   # fraction per axis (r, e, d); Table 2: "customer specification"
    bias_dps: [0.0, 0.0, 0.0]             # deg/s per axis; the paper models an ideal gyro
    arw_deg_per_sqrt_h: 0.0      # angle random walk, deg/sqrt(h); 0 = off (paper: none)
    quantization_dps: 0.0        # output LSB, deg/s; 0 = off (paper: analog output)
    bias_instability:
      model: none                # none | gauss_markov | random_walk
      sigma_dps: 0.0             # deg/s (stationary std, or std after correlation_time for random_walk)
      correlation_time: 100.0    # s
    delay_samples:               # the output's transport delay per axis, samples of sample_rate (docs/model.md#transport-delays)
      r: 0
      e: 0
      d: 0
