# Beyond the paper: replay of a recorded IMU log (data/vehicle_imu.csv, generated deterministically by
# data/make_vehicle_imu.py: a vehicle turning on a bumpy road), holding the line of sight still.
version: 1
name: vehicle_replay
description: "Replay of a vehicle-like IMU log (turn, suspension pitch/roll, engine vibration, bumps)"
duration: 4 s
control_rate: 1000 Hz
loop: both
mode: stabilization
commands:
  elevation: {rate: 0 deg/s}
  azimuth: {rate: 0 deg/s}
base:
  replay:
    csv: data/vehicle_imu.csv
    frame: frd
    angular_velocity_unit: rad/s
    linear_acceleration_unit: m/s^2
