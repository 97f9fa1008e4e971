# Tune the cascade's PI gains on Test 2 a2 (200 g, base rates 5/10/15 deg/s, 10 deg/s rate steps):
# the elevation and azimuth outer (gyro loop) and inner (pick-off loop) PIs, minimizing the sum of
# both channels' LOS-rate error RMS, with every loop keeping 6 dB of gain margin and 45 deg of phase
# margin (the linear analysis at the 1 kHz control period). The paper's gains, eqs (16) and (19),
# are the starting values report.md compares against.
version: 1
name: test2_a2_tune
description: "Cascade PI gains on Test 2 a2: LOS rate error RMS, GM >= 6 dB, PM >= 45 deg"
scenario: ../scenarios/test2_a2.yaml
loop: cascade
seed: 1
trials: 200
sampler: tpe
start_trial: false   # the search starts from nothing: the paper's gains are compared against (kept if none beats them)
parameters:
  # Outer PI (rate command per LOS-rate error, (rad/s)/(rad/s) and 1/s): paper 0.09/12.5 (EL), 0.5/12.5 (AZ).
  controller.elevation.outer.kp: {low: 0.01, high: 2.0, log: true}
  controller.elevation.outer.ki: {low: 1.0, high: 100.0, log: true}
  controller.azimuth.outer.kp: {low: 0.01, high: 2.0, log: true}
  controller.azimuth.outer.ki: {low: 1.0, high: 100.0, log: true}
  # Inner PI (V per rad/s and V/rad): paper 40/5 on both axes.
  controller.elevation.inner.kp: {low: 5.0, high: 200.0, log: true}
  controller.elevation.inner.ki: {low: 0.5, high: 500.0, log: true}
  controller.azimuth.inner.kp: {low: 5.0, high: 200.0, log: true}
  controller.azimuth.inner.ki: {low: 0.5, high: 500.0, log: true}
objective:
  minimize:
    elevation.rms_error: 1
    azimuth.rms_error: 1
constraints:
  margins:
    gain_margin_db: {min: 6}
    phase_margin_deg: {min: 45}
