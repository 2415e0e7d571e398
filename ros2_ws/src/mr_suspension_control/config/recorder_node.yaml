# ROS parameters of the recorder node (mr_suspension_control/nodes/recorder_node.py):
#   ros2 run mr_suspension_control recorder_node --ros-args --params-file recorder_node.yaml
/**/recorder_node:
  ros__parameters:
    output: ""                   # "" = mrsus_<date>_<time>.mcap in the working directory
    topics: [body/velocity, damper/state, damper/force_request, damper/current_command,
             body/acceleration, wheel/dynamic_load, /clock, diagnostics]
    compression: zstd            # zstd | lz4 | none
    chunk_size_kib: 64           # uncompressed size; a killed recorder loses at most one chunk
    flush_period_s: 0.5          # write the open chunk and flush at least this often (s)
    transient_local: true
    stop_on_complete: false      # true: end once the plant's run is complete and recorded
    quiet_s: 0.3
    complete_timeout_s: 10.0
