# plant_node's own parameters (timing, start-up, input hygiene), at their defaults; the model is in
# plant.yaml. Pass both: --ros-args --params-file plant.yaml --params-file plant_node.yaml.
# A test checks that plant.yaml and this file together hold every parameter the node declares.
/**:
  ros__parameters:
    mode: realtime              # realtime (wall-clock timer, publishes /clock) | lockstep (runner)
    control_rate: 1000.0        # Hz: control / publication rate
    duration: 0.0               # s of simulation; 0 = until stopped
    exit_when_done: true        # with a duration: exit 0 once done (realtime: the plant) (runner: false)
    executor: events            # events | single_threaded
    watchdog_periods: 0         # periods without a voltage command -> 0 V (WARN on /diagnostics); 0 = lockstep 20, realtime 0.1 s
    wake_margin_us: 150         # realtime: wake each tick this early, wait the rest to its deadline; 0 = on it
    realtime_priority: 0        # realtime: SCHED_FIFO priority 1..99 for the process (needs CAP_SYS_NICE); 0 = normal
    voltage_joints: [azimuth, elevation]   # joints whose voltage each step waits for (lockstep)
    input_timeout: 5.0          # lockstep: s to wait for a step's inputs before naming the missing one
    startup_timeout: 30.0       # lockstep: s to wait for the graph before step 0
    start_gate: false           # realtime: wait for await_ready / await_matched before step 0 (runner)
    await_ready: [auto]         # nodes that must announce first; auto: every publisher of what the graph reads
    await_matched: [auto]       # topic=count matched subscriptions; auto: every announced reader of each topic
    max_input_voltage: 100.0    # V: refuse |voltage| above this (counted on /diagnostics)
    max_base_rate: 50.0         # rad/s: refuse |base rate| above this
    max_base_accel: 1000000.0   # rad/s^2 and m/s^2: refuse |base acceleration| above this
    faults: ""                  # JSON fault list (the runner passes a scenario's faults:); empty = none
    disturbance_torque: ""      # JSON external disturbance torques per joint, N m (a scenario's disturbance_torque:); empty = none
