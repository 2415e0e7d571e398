# ROS parameters of the plant node (mr_damper_plant/nodes/plant_node.py):
#   ros2 run mr_damper_plant plant_node --ros-args --params-file plant_node.yaml
# Every value here is the node's default; ranges and meanings: the node's
# parameter descriptors (ros2 param describe /plant_node <name>).
/**/plant_node:
  ros__parameters:
    mode: realtime               # realtime | lockstep
    loop_rate_hz: 1000.0         # [10, 5000]; dt = 1 / rate
    command_timeout_ms: 20.0     # realtime watchdog: fail-safe current after this long
    failsafe_current_A: 0.0      # [0, I_max]
    lockstep_timeout_ms: 2000.0  # lockstep: fail-safe step after this much wall time
    road: iso8608_C              # iso8608_A..H | pothole | bump | flat
    speed_m_per_s: 20.0
    seed: 0
    duration_s: 10.0             # simulated time; the node exits when done
    damper_yaml: ""              # "" = the shipped paper_damper.yaml
    quarter_car_yaml: ""         # "" = the shipped quarter_car.yaml
    installation_ratio: 0.0      # 0 = the value in quarter_car_yaml
    min_subscribers: 1           # damper/state subscribers to wait for before sample 0
    start_timeout_s: 30.0
    settle_s: 0.2
    diagnostics_period_s: 1.0
    stats_file: ""               # also write the final report as JSON here
    publish_clock: auto          # lockstep /clock: auto = only in the root namespace (one owner)
