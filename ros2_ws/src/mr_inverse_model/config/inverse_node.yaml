# ROS parameters of the inverse node (mr_inverse_model/inverse_node.py):
#   ros2 run mr_inverse_model inverse_node --ros-args --params-file inverse_node.yaml
/**/inverse_node:
  ros__parameters:
    weights: ""                  # "" = the shipped Elman weights (weights/elman_default)
    current_max_A: 0.0           # 0 = the I_max stored with the weights
    reset_gap_s: 0.5             # realtime: a stamp gap this long means the plant restarted
    diagnostics_period_s: 1.0
    # Fault injection, for tests only (default off):
    # fault_drop_fraction: 0.0            # drop this fraction of the answers
    # fault_delay_ms: 0.0                 # publish each answer this much later
    # fault_seed: 0
