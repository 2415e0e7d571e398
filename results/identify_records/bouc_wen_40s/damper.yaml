# bouc_wen damper identified by identify_damper from 1 record(s) in /tmp/tmpad7g5s2x/data
# command: voltage_V (max 2.289); driver lag rate 150.1 1/s; 13406 negative command sample(s) clipped to 0
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 1.00 % of RMS force, 0.14 % of range
#   bouc_wen: held-out NRMSE 1.00 % (rms), 0.14 % (range)
#   spencer: held-out NRMSE 1.15 % (rms), 0.16 % (range)
c0_N_s_per_mm: [0.8323926450810663, 3.6174530044375746]
A: [-1.653481612315877, 4.777835002991781, 35.970189138802766]
alpha_N: [-2.8099510343671685, 45.00101509114798, 49.34970860945505]
beta: [-0.20300229892854038]
gamma: [36.17319143773131]
n: [1.0000000000000002]
k0_N_per_mm: [2.994145083543412]
x0_mm: [58.327190419049145]
current_max_A: 2.289038992
command: voltage_V
lag_rate_per_s: 150.14326109335784
