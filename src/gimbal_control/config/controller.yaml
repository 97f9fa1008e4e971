# Controller defaults (gimbal_control.params.ControllerParams); tests check this file equals them.
# Gains: V per rad/s (traditional PI and cascade inner PI), (rad/s)/(rad/s) (cascade outer PI).
/**:
  ros__parameters:
    structure: cascade             # cascade (Fig 6) | traditional (Fig 2)
    loop_mode: stabilization       # stabilization | tracking (Fig 12); core name `mode` (the node's mode is realtime/lockstep)
    channels: both                 # both | elevation | azimuth
    inner_feedback: inertial       # cascade pick-off: inertial (w_Bk, w_Ae) | relative (eta_dot, eps_dot)
    pickoff_noise_dps: 0.0         # deg/s white noise per sample; 0 = ideal pick-off
    pickoff_quantization_dps: 0.0  # deg/s LSB; 0 = off
    pickoff_delay_samples: {azimuth: 0, elevation: 0}  # pick-off transport delay, control periods (docs/model.md#transport-delays)
    discretization: tustin         # tustin | backward_euler (of Ki/s at the control period)
    anti_windup: back_calculation  # back_calculation | conditional | none
    back_calculation_gain: 100.0   # 1/s, Kb = 1/Tt (Tt = 10 control periods)
    voltage_limit: 27.0            # V; Table 1 nominal armature voltage
    rate_reference_limit: 31.7     # rad/s, cascade outer PI output; Table 1 no-load speed 303 rpm
    elevation:
      outer: {kp: 0.09, ki: 12.5}  # eq (16) K_EL
      inner: {kp: 40.0, ki: 5.0}   # eq (19) G_PI (cascade only)
      # loop filters on the voltage command (docs/control.md#loop-filters), off: the paper has none
      notch: {enabled: false, frequency_hz: 100.0, width_hz: 20.0, depth_db: 20.0}
      lowpass: {enabled: false, order: 2, cutoff_hz: 200.0, damping_ratio: 0.7071067811865476}
    azimuth:
      outer: {kp: 0.5, ki: 12.5}   # eq (16) K_AZ
      inner: {kp: 40.0, ki: 5.0}   # eq (19) G_PI (cascade only)
      # loop filters on the voltage command (docs/control.md#loop-filters), off: the paper has none
      notch: {enabled: false, frequency_hz: 100.0, width_hz: 20.0, depth_db: 20.0}
      lowpass: {enabled: false, order: 2, cutoff_hz: 200.0, damping_ratio: 0.7071067811865476}
    tracking:
      time_constant: 0.08          # s; Fig 12, tracking gain 1/T
