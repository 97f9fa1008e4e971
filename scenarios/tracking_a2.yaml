# Test 2 applied to the tracking loop (Section 6.2, Figs 12-14), a_m2 = 200 g. The paper gives no
# angle-command magnitude: we command 10 deg LOS angle steps in both channels at t = 0. T = 0.08 s.
version: 1
name: tracking_a2
description: "Tracking under Test 2 a2: a_m = 200 g, base rates 5/10/15 deg/s, 10 deg angle steps, T = 0.08 s"
duration: 3 s
control_rate: 1000 Hz
loop: both
start: stabilized   # LOS inertially still at t = 0, as the paper's responses start from 0
mode: tracking
inner_feedback: inertial
commands:
  elevation:
    angle: {step: {at: 0 s, from: 0 deg, to: 10 deg}}
  azimuth:
    angle: {step: {at: 0 s, from: 0 deg, to: 10 deg}}
base:
  angular_rate:
    i: 5 deg/s
    j: 10 deg/s
    k: 15 deg/s
  linear_accel:
    # Our modelling decision: a_m along the base i axis (a seeker's axial acceleration).
    i: 200 g
overrides:
  plant:
    # Table 4 (its units are swapped in the paper: the offsets are metres, the angles radians).
    inner.cg_offset: 0.00076   # R_EL, m
    inner.cg_angle: 0.0001     # theta_EL, rad
    outer.cg_offset: 0.00076   # R_AZ, m
    outer.cg_angle: 0.0001     # theta_AZ, rad
  controller:
    tracking.time_constant: 0.08   # s, Section 6.2
