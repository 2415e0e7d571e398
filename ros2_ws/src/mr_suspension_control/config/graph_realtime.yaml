# The whole graph in real time: the plant on a steady-clock timer at 500 Hz
# (across processes on a 2-core machine, docs/architecture.md, section 3), 20 ms watchdog.
/**/plant_node:
  ros__parameters:
    mode: realtime
    loop_rate_hz: 500.0
    command_timeout_ms: 20.0
    failsafe_current_A: 0.0
    road: iso8608_C
    duration_s: 10.0
    min_subscribers: 3
/**/controller_node:
  ros__parameters:
    law: fuzzy
/**/inverse_node:
  ros__parameters:
    weights: ""
/**/recorder_node:
  ros__parameters:
    output: mrsus_realtime.mcap
    stop_on_complete: true
