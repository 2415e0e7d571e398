# spencer damper identified by identify_damper from 1 record(s) in /tmp/tmpscznkxs9/data
# command: voltage_V (max 2.288); driver lag rate 120 1/s; 20362 negative command sample(s) clipped to 0
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 1.01 % of RMS force, 0.18 % of range
#   bouc_wen: held-out NRMSE 6.37 % (rms), 1.12 % (range)
#   spencer: held-out NRMSE 1.01 % (rms), 0.18 % (range)
c0_N_s_per_mm: [0.35172651820600953, 2.0969912435855624]
A: [46.63960181435387]
alpha_N: [449.2426984030987, 89.14181400054939]
beta: [23.14737972087259]
gamma: [23.492222093481278]
n: [1.9996374988536711]
k0_N_per_mm: [4.655478948014164]
x0_mm: [132.9147056691811]
current_max_A: 2.288209836
model: spencer
command: voltage_V
lag_rate_per_s: 120.04693876947157
c1_N_s_per_mm: [0.11382305968929934, 28.67469241977576]
k1_N_per_mm: [0.5380779766006047]
