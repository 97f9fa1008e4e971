# base_motion_node parameters, at their defaults. The runner passes the whole scenario as `motion`
# (JSON, SI units); by hand, the constant parameters below give a steady base and a constant command.
# A test checks that this file holds every parameter the node declares.
/**:
  ros__parameters:
    mode: realtime              # realtime (timer at control_rate) | lockstep (driven by the plant's /clock)
    control_rate: 1000.0        # Hz: publication rate (realtime) / step rate (lockstep)
    duration: 0.0               # s of simulation (lockstep: steps published up to duration); 0 = until stopped
    exit_when_done: true        # with a duration: exit 0 once done (realtime: the plant) (runner: false)
    motion: ""                  # JSON {base, commands} (the runner's); empty = the constants below
    base_rate: [0.0, 0.0, 0.0]          # rad/s about the base axes i, j, k
    linear_accel: [0.0, 0.0, 0.0]       # m/s^2 along i, j, k (static unbalance, eq 15)
    cmd_los_rate: [0.0, 0.0]            # rad/s [elevation, azimuth] (stabilization)
    cmd_los_angle: [0.0]                # rad [elevation, azimuth] (tracking); one element = not given
    lookahead_steps: 10         # lockstep: steps published ahead of /clock (>= 1; off the critical path)
    executor: events            # events | single_threaded
    realtime_priority: 0        # realtime: SCHED_FIFO priority 1..99 for the process (needs CAP_SYS_NICE); 0 = normal
    await_matched: [auto]       # lockstep: topic=count matched before ready; auto: every announced reader
