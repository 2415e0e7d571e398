# spencer damper identified by identify_damper from 1 record(s) in /tmp/tmp3j9bu_om/data
# command: voltage_V (max 2.293); driver lag rate 280 1/s; 4787 negative command sample(s) clipped to 0
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 1.34 % of RMS force, 0.25 % of range
#   bouc_wen: held-out NRMSE 5.56 % (rms), 1.03 % (range)
#   spencer: held-out NRMSE 1.34 % (rms), 0.25 % (range)
c0_N_s_per_mm: [0.3500004864058895, 2.0987268789184372]
A: [46.74493781603035]
alpha_N: [449.2955483724271, 89.34964338097164]
beta: [23.218411762271554]
gamma: [23.526526053758797]
n: [1.980020317013555]
k0_N_per_mm: [4.5532932631503735]
x0_mm: [116.07314602026626]
current_max_A: 2.29315937
model: spencer
command: voltage_V
lag_rate_per_s: 280.03183955819975
c1_N_s_per_mm: [0.1650367777560908, 28.58912486642809]
k1_N_per_mm: [0.6155314056201544]
