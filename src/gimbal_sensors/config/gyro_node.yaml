# gyro_node's own parameters (timing, noise seed, input hygiene), at their defaults; the gyro model
# is in gyro.yaml. Pass both: --ros-args --params-file gyro.yaml --params-file gyro_node.yaml.
# A test checks that gyro.yaml and this file together hold every parameter the node declares.
/**:
  ros__parameters:
    mode: realtime              # realtime (own timer at sample_rate) | lockstep (answers /gimbal/los_rate)
    sample_rate: 1000.0         # Hz: gyro sample rate (the control rate in lockstep)
    duration: 0.0               # s of simulation; 0 = until stopped
    exit_when_done: true        # with a duration: exit 0 once done (realtime: the plant) (runner: false)
    executor: events            # events | single_threaded
    realtime_priority: 0        # realtime: SCHED_FIFO priority 1..99 for the process (needs CAP_SYS_NICE); 0 = normal
    seed: 0                     # noise seed: the same seed repeats the same noise
    max_input_rate: 100.0       # rad/s: refuse |true LOS rate| above this (counted on /diagnostics)
    rate_timeout_periods: 20    # realtime: publish nothing once no true rate arrived for this many periods; 0 = off
    await_matched: [auto]       # lockstep: topic=count matched before ready; auto: every announced reader
    faults: ""                  # JSON fault list (the runner passes a scenario's faults:); empty = none
