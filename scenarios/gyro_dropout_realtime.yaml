# Beyond the paper: a silent gyro, to watch the graph's stale-input handling (docs/scenarios.md#faults).
# Run it in realtime (gimbal-ws run scenarios/gyro_dropout_realtime.yaml --mode realtime) and
# watch /diagnostics (gimbal-ws inspect, Foxglove): at 0.5 s the gyro says "fault active:
# gyro_dropout" and stops publishing; 5 periods (25 ms) later the controller reports "gyro stale:
# skipping samples" (stale_gyro_samples counts them) and sends nothing; 20 periods (0.1 s) after its
# last command the plant's watchdog applies 0 V ("watchdog: no valid voltage command ...",
# watchdog_trips). At 1 s the gyro is back and the loop closes again. In lockstep (the default
# mode) the engine and the graph give the same numbers for the same story, step by step. The
# traditional loop at 200 Hz: it tolerates a loaded machine's scheduling delays (the cascade's fast
# inner loop wants 1 kHz and each answer within the period, docs/architecture.md).
version: 1
name: gyro_dropout_realtime
description: "The gyro goes silent for 0.5 s: stale-gyro skip, then the plant's watchdog"
duration: 2 s
control_rate: 200 Hz
loop: traditional
mode: stabilization
start: stabilized
commands:
  elevation: {rate: {step: {at: 0 s, to: 5 deg/s}}}
  azimuth: {rate: 0 deg/s}
base:
  angular_rate:
    j: {sinusoid: {amplitude: 2 deg/s, frequency: 1 Hz}}
faults:
  - {kind: gyro_dropout, at: 0.5 s, duration: 0.5 s}
