# Paper Test 2 (Section 6.2, Table 4), a_m4 = 400 g: base rates 5/10/15 deg/s about i/j/k,
# static unbalance offsets of Table 4; rate steps of 10 deg/s in both channels (Figs 10 and 11).
version: 1
name: test2_a4
description: "Test 2 a4: a_m = 400 g along i, base rates 5/10/15 deg/s (Table 4), 10 deg/s rate steps"
duration: 3 s
control_rate: 1000 Hz
loop: both
start: stabilized   # LOS inertially still at t = 0, as the paper's responses start from 0
mode: stabilization
inner_feedback: inertial
commands:
  elevation:
    rate: {step: {at: 0 s, from: 0 deg/s, to: 10 deg/s}}
  azimuth:
    rate: {step: {at: 0 s, from: 0 deg/s, to: 10 deg/s}}
base:
  angular_rate:
    i: 5 deg/s
    j: 10 deg/s
    k: 15 deg/s
  linear_accel:
    # Our modelling decision: a_m along the base i axis (a seeker's axial acceleration).
    i: 400 g
overrides:
  plant:
    # Table 4 (its units are swapped in the paper: the offsets are metres, the angles radians).
    inner.cg_offset: 0.00076   # R_EL, m
    inner.cg_angle: 0.0001     # theta_EL, rad
    outer.cg_offset: 0.00076   # R_AZ, m
    outer.cg_angle: 0.0001     # theta_AZ, rad
