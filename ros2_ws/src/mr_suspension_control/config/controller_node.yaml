# ROS parameters of the controller node (mr_suspension_control/nodes/controller_node.py):
#   ros2 run mr_suspension_control controller_node --ros-args --params-file controller_node.yaml
# Gains left out take the shipped grey-wolf-tuned values (config/tuned_gains.yaml,
# profile gains_profile); values given here or with -p win.
/**/controller_node:
  ros__parameters:
    law: fuzzy                   # passive | skyhook | fuzzy | band_skyhook (alias: ours)
    gains_yaml: ""               # "" = the shipped config/tuned_gains.yaml
    gains_profile: ""            # "" = its default_profile
    damper_yaml: ""              # "" = the shipped paper_damper.yaml
    reset_gap_s: 0.5
    diagnostics_period_s: 1.0
    # Uncomment to override the tuned gains (<law>.<gain>, from the law registry):
    # skyhook.on_current_A: 1.0
    # fuzzy.k_a: 9.82
    # fuzzy.k_v: 3.11
    # fuzzy.k_u: 1.10
    # fuzzy.skyhook_damping_N_s_per_m: 2000.0
    # band_skyhook.skyhook_damping_N_s_per_m: 4000.0
    # band_skyhook.groundhook_damping_N_s_per_m: 0.0
    # band_skyhook.negative_stiffness_N_per_m: 0.0
    # installation_ratio: 1.0
    # Fault injection, for tests only (default off):
    # fault_drop_fraction: 0.0            # drop this fraction of the answers
    # fault_delay_ms: 0.0                 # publish each answer this much later
    # fault_seed: 0
