# Full-factorial grid: the elevation outer PI gains of both loops against the base rate about j
# (Test 1 S3-like motion), 3 x 3 x 2 = 18 runs.
version: 1
name: gains_grid
description: "Elevation outer-loop Kp and Ki against the base rate about j"
scenario: ../scenarios/test1_S3.yaml
seed: 7
set:
  duration: 2 s
grid:
  controller.elevation.outer.kp: [0.05, 0.09, 0.15]
  controller.elevation.outer.ki: [8.0, 12.5, 20.0]
  base.angular_rate.j: [5 deg/s, 15 deg/s]
spec:
  elevation.overshoot_pct: {max: 30}
  elevation.settling_time_s: {max: 0.6}
