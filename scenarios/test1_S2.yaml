# Paper Test 1 (Section 6.1, Table 3), scenario S2: base rate 5 deg/s about i, j and k,
# no acceleration; rate steps of 10 deg/s in both channels at t = 0 (Figs 8 and 9).
version: 1
name: test1_S2
description: "Test 1 S2: base rates 5/5/5 deg/s (Table 3), 10 deg/s rate steps, no acceleration"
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
    j: 5 deg/s
    k: 5 deg/s
