# spencer damper identified by identify_damper from 1 record(s) in /tmp/tmpqvll_t06/data
# command: voltage_V (max 2.294); driver lag rate 189.8 1/s; 13186 negative command sample(s) clipped to 0
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 1.14 % of RMS force, 0.21 % of range
#   bouc_wen: held-out NRMSE 4.59 % (rms), 0.86 % (range)
#   spencer: held-out NRMSE 1.14 % (rms), 0.21 % (range)
c0_N_s_per_mm: [0.35115335925914665, 2.0970918835058585]
A: [46.64582665506872]
alpha_N: [449.28744567705525, 89.09768596408226]
beta: [23.049739320194966]
gamma: [23.596087334873754]
n: [1.9835915926881993]
k0_N_per_mm: [4.634095540855273]
x0_mm: [133.2415491554947]
current_max_A: 2.294314172
model: spencer
command: voltage_V
lag_rate_per_s: 189.7812530535769
c1_N_s_per_mm: [0.11172020337294865, 28.699613252197047]
k1_N_per_mm: [0.5369222769145194]
