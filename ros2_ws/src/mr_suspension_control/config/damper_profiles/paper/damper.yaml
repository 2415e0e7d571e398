# Bouc-Wen MR damper of Xu et al. (the paper's Table 2).
# Every parameter is a polynomial in the coil current I (A), highest power first;
# a one-element list is a constant. Units are the paper's: stroke in mm,
# stroke rate in mm/s, force in N, z dimensionless.
c0_N_s_per_mm: [1.87, 3.62]
A: [-18.03, 47.3, 41.96]
alpha_N: [-15.35, 46.26, 42.56]
beta: [0.0071]
gamma: [35.941]
n: [1.0013]
k0_N_per_mm: [2.991]
x0_mm: [58.362]
current_max_A: 1.0
