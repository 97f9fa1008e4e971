# Paper Test 1 (Section 6.1, Table 3), scenario S1: base rate 0 deg/s about i, j and k,
# no acceleration; rate steps of 10 deg/s in both channels at t = 0 (Figs 8 and 9).
version: 1
name: test1_S1
description: "Test 1 S1: base rates 0/0/0 deg/s (Table 3), 10 deg/s rate steps, no acceleration"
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
    i: 0 deg/s
    j: 0 deg/s
    k: 0 deg/s
