# Plant model parameters (ROS 2 parameter file for plant_node; equals gimbal_plant.params defaults,
# a test checks). Sources: docs/model.md. Units: SI (kg, m, rad, s, V, A, ohm, H).
/**:
  ros__parameters:
    inner:   # elevation gimbal A, frame (r, e, d), about the pivot, motor rotor excluded
      # [A_r, A_e, A_d, A_re, A_rd, A_de], kg m^2. A_e = J_L = 0.0098 (disc M = 1 kg, r = 0.14 m, Sec. 5);
      # A_r = A_d = 0.0049 (disc diameters) + 0.0013 (rotor and housing); products: dynamic unbalance
      inertia: [0.0062, 0.0098, 0.0062, 0.0002, 0.0001, 0.0]
      mass: 1.0            # kg, m_EL (paper gives only the disc M = 1 kg)
      cg_offset: 0.00076   # m, R_EL, Table 4 (printed "deg": units swapped)
      cg_angle: 0.0001     # rad, theta_EL, Table 4 (printed "m": units swapped)
    outer:   # azimuth gimbal B, frame (n, e, k)
      # [B_n, B_e, B_k, B_ne, B_nk, B_ke], kg m^2; B_k + J_m + A_d = 0.0115 = J* of eq (17)
      inertia: [0.004, 0.003, 0.0036, 0.0001, 0.0002, 0.00015]
      mass: 1.0            # kg, m_AZ
      cg_offset: 0.00076   # m, R_AZ, Table 4
      cg_angle: 0.0001     # rad, theta_AZ, Table 4
    motor:   # Table 1 (Northrop Grumman DC torque motor), eq (17)
      azimuth:
        resistance: 4.5            # ohm, R_a
        inductance: 0.003          # H, L_a
        torque_constant: 0.85      # N m / A, K_TM
        back_emf_constant: 0.85    # V s / rad, K_e
        rotor_inertia: 0.0017      # kg m^2, J_m (added to B about k)
        viscous_friction: 0.0      # N m s / rad, a_m = 0
        coulomb_friction: 0.0      # N m
        coulomb_smoothing_rate: 0.001  # rad/s, tanh smoothing of Coulomb friction
        voltage_limit: 27.0        # V, nominal u_a; applied voltage clipped to +-this
        current_limit: 0.0         # A, drive current limit (voltage foldback); 0 = none
        voltage_delay_samples: 0   # control periods: the drive's transport delay (amplifier, PWM)
      elevation:
        resistance: 4.5
        inductance: 0.003
        torque_constant: 0.85
        back_emf_constant: 0.85
        rotor_inertia: 0.0017      # kg m^2, J_m (added to A about e)
        viscous_friction: 0.0
        coulomb_friction: 0.0
        coulomb_smoothing_rate: 0.001
        voltage_limit: 27.0
        current_limit: 0.0
        voltage_delay_samples: 0
    limits:  # travel and hard stops (docs/model.md#travel-limits-and-hard-stops)
      azimuth:
        travel: 0.0            # rad, stops at +-this; 0 = none (continuous azimuth)
        stop_stiffness: 400.0  # N m / rad, k of the one-sided spring-damper past the stop
        stop_damping: 2.0      # N m s / rad, c (the stop only pushes)
      elevation:
        travel: 2.0            # rad, +-114.6 deg: past every elevation the paper's scenarios reach
        stop_stiffness: 400.0
        stop_damping: 2.0
    cable:   # cable restraint about each joint (docs/model.md#cable-restraint); 0, 0 = none
      azimuth:
        stiffness: 0.0         # N m / rad, k of the cable spring
        damping: 0.0           # N m s / rad, c of the cable damper
        neutral: 0.0           # rad, joint angle where the spring is relaxed
      elevation:
        stiffness: 0.0
        damping: 0.0
        neutral: 0.0
    structure:   # structural mode per axis, a two-inertia model (docs/model.md#structural-mode); 0 = none
      azimuth:
        frequency: 0.0         # Hz, free-free resonance of rotor (motor.*.rotor_inertia) and payload
        damping_ratio: 0.0     # zeta of the mode, in [0, 1) (with frequency)
        stiffness: 0.0         # N m / rad, k of the shaft (instead of frequency)
        damping: 0.0           # N m s / rad, c of the shaft (with stiffness)
      elevation:
        frequency: 0.0
        damping_ratio: 0.0
        stiffness: 0.0
        damping: 0.0
    initial:
      azimuth: 0.0          # rad, eta
      elevation: 0.0        # rad, eps
      azimuth_rate: 0.0     # rad/s
      elevation_rate: 0.0   # rad/s
    integrator:
      substeps: 1           # ETDRK4 substeps per control step
