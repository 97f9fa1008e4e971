# Beyond the paper: faults as scenario features (docs/scenarios.md#faults). 10 deg/s rate steps,
# then one fault after another, each in its own window, so the response recovers in between:
# the gyro freezes, gets a bias step and a noise burst, the pick-off fails (the cascade's inner loop
# loses its feedback), the elevation motor's circuit opens, the voltage commands are lost, the gyro
# goes silent (the controller runs on its last sample for 5 periods, then skips steps; the plant
# holds the last voltage for 20 periods, then its watchdog applies 0 V), the elevation rotor sticks.
# The engine and the lockstep graph give the same numbers (tests/test_faults.py,
# tests/test_faults_graph.py).
version: 1
name: faults_demo
description: "Faults: gyro stuck/bias/noise/dropout, pick-off failure, open motor, lost commands, stuck rotor, one at a time"
duration: 4 s
control_rate: 1000 Hz
loop: both
mode: stabilization
start: stabilized
commands:
  elevation: {rate: {step: {at: 0 s, to: 10 deg/s}}}
  azimuth: {rate: {step: {at: 0 s, to: 10 deg/s}}}
base:  # a 2 Hz base vibration and 30 g along i: the motors hold the static unbalance (eq 15)
  angular_rate:
    j: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz}}
    k: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz, phase: 90 deg}}
  linear_accel:
    i: 30 g
faults:
  - {kind: gyro_stuck, at: 0.5 s, duration: 0.1 s}
  - {kind: gyro_bias, at: 0.8 s, duration: 0.3 s, bias: [0 deg/s, 2 deg/s, -2 deg/s]}
  - {kind: gyro_noise, at: 1.3 s, duration: 0.2 s, sigma: 0.5 deg/s, seed: 7}
  - {kind: pickoff_failure, at: 1.7 s, duration: 0.05 s}
  - {kind: motor_open, at: 2.1 s, duration: 0.1 s, joints: [elevation]}
  - {kind: command_loss, at: 2.5 s, duration: 0.05 s}
  - {kind: gyro_dropout, at: 2.9 s, duration: 0.1 s}
  - {kind: stuck_rotor, at: 3.2 s, duration: 0.1 s, joints: [elevation]}
