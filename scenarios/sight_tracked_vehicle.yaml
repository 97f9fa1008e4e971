# A stabilized sight on a tracked vehicle, for the LOS jitter budget (gimbal-ws budget, docs/budget.md):
# the hull's random angular vibration (track and suspension: pitch ~2.5 deg/s rms at 1-8 Hz, roll
# and yaw less) and its fore-aft and lateral vibration (~1.2 g and ~0.9 g rms at 20-150 Hz: track-pad and
# engine content) on the static unbalance, a tactical-grade FOG (fog_tactical: 0.1 deg/sqrt(h) ARW, 0.75 deg/h bias
# instability, 0.1 % scale factor), bearing and seal friction, the cable harness across each joint,
# and the elevation payload's structural mode (100 Hz, at the cascade rate loop's 98 Hz crossover)
# with the notch on the elevation's voltage command that keeps that loop stable (docs/budget.md).
# Zero LOS-rate command: what remains is the jitter. Requirement 50 urad RMS per axis.
version: 1
name: sight_tracked_vehicle
description: "LOS jitter budget: a sight on a tracked vehicle with a tactical FOG"
duration: 4 s
control_rate: 1000 Hz
loop: cascade
mode: stabilization
start: stabilized
requirement: 50 urad
commands:
  elevation: {rate: 0 deg/s}
  azimuth: {rate: 0 deg/s}
base:
  angular_rate:
    i:   # roll
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.05], [1.5, 0.4], [8, 0.4], [20, 0.02], [100, 0.001]]
        seed: 11
        resolution: 0.25 Hz
    j:   # pitch
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.1], [1.5, 0.8], [8, 0.8], [20, 0.04], [100, 0.002]]
        seed: 12
        resolution: 0.25 Hz
    k:   # yaw
      psd:
        unit: (deg/s)^2/Hz
        points: [[0.5, 0.05], [1.5, 0.2], [8, 0.2], [20, 0.01], [100, 0.0005]]
        seed: 13
        resolution: 0.25 Hz
  linear_accel:
    i:   # fore-aft (loads the elevation's unbalance: eq (15)'s vertical plane (i, k))
      psd:
        unit: g^2/Hz
        points: [[5, 0.001], [20, 0.01], [150, 0.01], [300, 0.001]]
        seed: 14
        resolution: 0.25 Hz
    j:   # lateral (the azimuth's unbalance: the horizontal plane (i, j))
      psd:
        unit: g^2/Hz
        points: [[5, 0.001], [20, 0.005], [150, 0.005], [300, 0.001]]
        seed: 15
        resolution: 0.25 Hz
overrides:
  plant:
    inner.cg_offset: 0.00076   # m, R_EL (Table 4)
    outer.cg_offset: 0.00076   # m, R_AZ
    motor.azimuth: {viscous_friction: 0.002, coulomb_friction: 0.02}     # N m s/rad, N m
    motor.elevation: {viscous_friction: 0.002, coulomb_friction: 0.015}
    cable.azimuth: {stiffness: 0.3, damping: 0.001}      # N m/rad, N m s/rad
    cable.elevation: {stiffness: 0.15, damping: 0.0005}
    structure.elevation: {frequency: 100 Hz, damping_ratio: 0.05}   # the payload on its shaft
    integrator.substeps: 2     # the two-inertia plant's RK4: |lambda| h <= 1 at 1 kHz
  controller:   # a wide notch where the inner loop crosses over on the rotor alone
    elevation.notch: {enabled: true, frequency_hz: 150.0, width_hz: 600.0, depth_db: 15.0}
  gyro:
    preset: fog_tactical
seeds:
  gyro: 7
  pickoff: 8
metrics:
  jitter_window: 0.5           # the last 2 s
