# Gains tuned by `make study` (grey wolf optimiser, RMS body acceleration on class C roads).
# as_printed: the paper's damper and vehicle as printed; paper_calibrated: installation ratio and speed fitted to Table 4.
# band_skyhook (with its negative stiffness): study.gwo_cell of this revision, 30 wolves x 100
# iterations, tuning seeds 0-2 (scripts/law_harness.py evaluates them on the evaluation seeds).
default_profile: as_printed
profiles:
  as_printed:
    speed_m_per_s: 20.1069
    installation_ratio: 1.0
    laws:
      passive: {}
      skyhook:
        on_current_A: 1.0
      fuzzy:
        k_a: 1.0
        k_v: 1.1672
        k_u: 1.0
        skyhook_damping_N_s_per_m: 2000.0
      band_skyhook:
        skyhook_damping_N_s_per_m: 2532.2
        groundhook_damping_N_s_per_m: 15.51
        negative_stiffness_N_per_m: 19567.44
  paper_calibrated:
    speed_m_per_s: 16.2842
    installation_ratio: 0.6411
    laws:
      passive: {}
      skyhook:
        on_current_A: 1.0
      fuzzy:
        k_a: 10.0
        k_v: 10.0
        k_u: 1.0
        skyhook_damping_N_s_per_m: 2000.0
      band_skyhook:
        skyhook_damping_N_s_per_m: 7033.82
        groundhook_damping_N_s_per_m: 17.65
        negative_stiffness_N_per_m: 57518.93
