# Beyond the paper: isolation from a sinusoidal base vibration. 2 Hz, 5 deg/s amplitude about j and k,
# zero LOS-rate command: the LOS rate that remains (rms_error) is what the loop fails to isolate.
version: 1
name: vibration_2hz
description: "Isolation: 2 Hz base vibration, 5 deg/s about j and k, zero LOS-rate command"
duration: 3 s
control_rate: 1000 Hz
loop: both
mode: stabilization
commands:
  elevation: {rate: 0 deg/s}
  azimuth: {rate: 0 deg/s}
base:
  angular_rate:
    j: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz}}
    k: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz, phase: 90 deg}}
