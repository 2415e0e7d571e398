# calibrate_damper: band_skyhook tuned on damper.yaml (30 wolves x 100 iterations, road seeds [0, 1, 2], fitness 1.18556 m/s^2); skyhook on at the damper maximum
default_profile: damper
profiles:
  damper:
    speed_m_per_s: 20.1069
    installation_ratio: 1.0
    laws:
      passive: {}
      skyhook:
        on_current_A: 2.7056
      fuzzy:
        k_a: 1.0
        k_v: 1.1672
        k_u: 1.0
        skyhook_damping_N_s_per_m: 2000.0
      fuzzy_full_range:
        k_a: 9.82
        k_v: 3.11
        k_u: 1.1
        skyhook_damping_N_s_per_m: 2000.0
      band_skyhook:
        skyhook_damping_N_s_per_m: 3059.183323731304
        groundhook_damping_N_s_per_m: 11.223747018979958
        negative_stiffness_N_per_m: 13599.272317712492
