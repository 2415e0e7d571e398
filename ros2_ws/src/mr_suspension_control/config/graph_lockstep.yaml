# One parameter file for the whole graph in lockstep (the launch file's default):
#   plant_node ... --ros-args --params-file graph_lockstep.yaml   (each node reads its block)
# Deterministic run equal to the offline simulator; the plant exits after duration_s.
/**/plant_node:
  ros__parameters:
    mode: lockstep
    loop_rate_hz: 1000.0
    road: iso8608_C
    duration_s: 10.0
    seed: 0
    min_subscribers: 3           # controller, inverse, recorder
/**/controller_node:
  ros__parameters:
    law: fuzzy
/**/inverse_node:
  ros__parameters:
    weights: ""
/**/recorder_node:
  ros__parameters:
    output: mrsus_lockstep.mcap
    stop_on_complete: true
