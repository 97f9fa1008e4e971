# controller_node's own parameters (timing, trigger, input hygiene), at their defaults; the loops are
# in controller.yaml. Pass both: --ros-args --params-file controller.yaml --params-file controller_node.yaml.
# A test checks that controller.yaml and this file together hold every parameter the node declares.
/**:
  ros__parameters:
    mode: realtime              # realtime (answers plant samples) | lockstep (answers each step)
    control_rate: 1000.0        # Hz
    duration: 0.0               # s of simulation (lockstep: exits after it, by hand); 0 = until stopped
    exit_when_done: true        # with a duration: exit 0 once done (realtime: the plant) (runner: false)
    executor: events            # events | single_threaded
    realtime_priority: 0        # realtime: SCHED_FIFO priority 1..99 for the process (needs CAP_SYS_NICE); 0 = normal
    trigger: sample             # realtime: sample (answer each plant sample) | timer (own clock: adds delay)
    gyro_timeout_periods: 5     # realtime: skip samples while no gyro sample came for this many periods; 0 = off
    seed: 0                     # pick-off noise seed
    max_input_rate: 100.0       # rad/s: refuse |rate| inputs above this (counted on /diagnostics)
    max_input_angle: 6.283185307179586   # rad: refuse |angle command| above this
    await_matched: [auto]       # lockstep: topic=count matched before ready; auto: every announced reader
    faults: ""                  # JSON fault list (the runner passes a scenario's faults:); empty = none
