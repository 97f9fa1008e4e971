# Monte Carlo over manufacturing tolerances of Test 2 a2 (200 g, base rates 5/10/15 deg/s):
# static-unbalance offsets, the elevation gimbal's inertia about e, and both motors' constants.
version: 1
name: test2_a2_tolerances
description: "Test 2 a2 under unbalance, inertia and motor tolerances, both loops"
scenario: ../scenarios/test2_a2.yaml
seed: 2026
samples: 1000
vary:
  # Offsets of the centres of gravity: Table 4's 0.76 mm, +-20 % (1 sigma), never negative.
  plant.inner.cg_offset: {normal: {mean: 0.76 mm, std: 0.15 mm}, min: 0 mm}
  plant.outer.cg_offset: {normal: {mean: 0.76 mm, std: 0.15 mm}, min: 0 mm}
  # A_e, the elevation gimbal's inertia about e (kg m^2): +-8 % uniform (+-10 % would break the
  # triangle inequality of the inertia with the rotor, A_e + J_m <= A_r + A_d: refused as invalid).
  plant.inner.inertia[1]: {uniform: {low: 0.009016, high: 0.010584}}
  # Motor torque constants (N m/A, K_e follows the same part): 5 % (1 sigma), within +-10 %.
  plant.motor.elevation.torque_constant: {normal: {mean: 0.85, std: 0.0425}, min: 0.765, max: 0.935}
  plant.motor.azimuth.torque_constant: {normal: {mean: 0.85, std: 0.0425}, min: 0.765, max: 0.935}
  # Winding resistance (ohm): log-normal, 5 % spread of ln R.
  plant.motor.elevation.resistance: {lognormal: {median: 4.5, sigma: 0.05}}
  plant.motor.azimuth.resistance: {lognormal: {median: 4.5, sigma: 0.05}}
spec:
  # Pass/fail limits in the metric's unit (%, s, deg/s, µrad): an illustrative specification near
  # the cascade's nominal performance under 200 g (its rate loops overshoot briefly: 50-100 %).
  elevation.overshoot_pct: {max: 80}
  azimuth.overshoot_pct: {max: 120}
  elevation.settling_time_s: {max: 0.25}
  azimuth.settling_time_s: {max: 0.25}
  elevation.steady_state_error: {min: -0.12, max: 0.12}
  azimuth.steady_state_error: {min: -0.12, max: 0.12}
