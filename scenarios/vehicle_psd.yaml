# Beyond the paper: LOS jitter under a ground vehicle's random angular vibration (rough road).
# Body pitch/roll/yaw rates concentrated at 1-5 Hz (suspension and body modes; ~2 deg/s rms in
# pitch), falling off above 15 Hz, and vertical vibration at 20-100 Hz (~1 g rms) that loads the
# static unbalance. Each axis is a random-phase sum of sines of the tabulated PSD (seeded: the same
# signal every run; docs/scenarios.md). Zero LOS-rate command: los_jitter_urad is what is left.
version: 1
name: vehicle_psd
description: "LOS jitter: vehicle-like random base vibration (PSD), zero LOS-rate command"
duration: 4 s
control_rate: 1000 Hz
loop: both
mode: stabilization
commands:
  elevation: {rate: 0 deg/s}
  azimuth: {rate: 0 deg/s}
base:
  angular_rate:
    i:   # roll
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.02], [1.5, 0.5], [5, 0.5], [15, 0.02], [50, 0.002], [100, 0.0005]]
        seed: 1
        resolution: 0.25 Hz
    j:   # pitch
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.05], [1.5, 1.0], [5, 1.0], [15, 0.05], [50, 0.005], [100, 0.001]]
        seed: 2
        resolution: 0.25 Hz
    k:   # yaw
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.05], [1.5, 0.3], [5, 0.3], [15, 0.01], [50, 0.001], [100, 0.0002]]
        seed: 3
        resolution: 0.25 Hz
  linear_accel:
    k:   # vertical
      psd:
        unit: g^2/Hz
        points: [[5, 0.001], [20, 0.01], [100, 0.01], [200, 0.001]]
        seed: 4
        resolution: 0.25 Hz
overrides:
  plant:
    inner.cg_offset: 0.00076   # R_EL, m (Table 4)
    outer.cg_offset: 0.00076   # R_AZ, m
metrics:
  jitter_window: 0.5           # the last 2 s
