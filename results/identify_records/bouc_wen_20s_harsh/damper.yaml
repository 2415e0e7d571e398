# bouc_wen damper identified by identify_damper from 1 record(s) in /tmp/tmp8ecb71ug/data
# command: voltage_V (max 2.284); driver lag rate 279.8 1/s; 7254 negative command sample(s) clipped to 0
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 1.06 % of RMS force, 0.16 % of range
#   bouc_wen: held-out NRMSE 1.06 % (rms), 0.16 % (range)
#   spencer: held-out NRMSE 1.07 % (rms), 0.16 % (range)
c0_N_s_per_mm: [0.8322814326143654, 3.6187750807472074]
A: [-1.5541750394096934, 6.0847767934994685, 35.896003779765245]
alpha_N: [-4.389488658603295, 43.596679113234345, 49.04574772012028]
beta: [-0.4534552144654736]
gamma: [36.34945899423071]
n: [1.0000000000000002]
k0_N_per_mm: [2.997857334821721]
x0_mm: [58.24910551561535]
current_max_A: 2.283889974
command: voltage_V
lag_rate_per_s: 279.8153585688198
