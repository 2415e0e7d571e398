# spencer damper identified by identify_damper from 1 record(s) in ../shared/data/real/dyke_ransim_u.csv.gz
# drive: voltage_V, V (command to the driver) (max 2.706); driver lag rate 249.6 1/s rising, 63.72 1/s falling; 1869 negative drive sample(s) clipped to 0
# load-cell force offset -138.9 N
# held-out (tail:0.3 (fit on the first 70% of each record, score on the last 30%)): NRMSE 8.02 % of RMS force, 2.05 % of range; 1618 screened sample(s) left out (with them: 70.46 %)
#   bouc_wen: held-out NRMSE 13.25 % (rms), 3.39 % (range)
#   spencer: held-out NRMSE 8.02 % (rms), 2.05 % (range)
c0_N_s_per_mm: [0.6425190064657776, 0.5200650321854304]
A: [3.2132697954631446]
alpha_N: [141.14235003282542, 13.258566768747954]
beta: [-9.261587887055157]
gamma: [12.474857682518302]
n: [1.026445421788268]
k0_N_per_mm: [0.6298301050478432]
x0_mm: [0.0]
current_max_A: 2.7056
model: spencer
command: voltage_V
lag_rate_per_s: 249.60804999464415
c1_N_s_per_mm: [2153401.9318492664, 39523.230505881926]
k1_N_per_mm: [0.0]
lag_fall_rate_per_s: 63.72320285027985
tanh_force_N: [261.4175290861398, 74.28565199088622]
tanh_velocity_m_per_s: 0.028510373072681283
force_offset_N: -138.89360648627934
