# Quarter car of the paper's section 4.1 (SI units).
sprung_mass_kg: 400.0
unsprung_mass_kg: 50.0
spring_stiffness_N_per_m: 35000.0
tire_stiffness_N_per_m: 200000.0
# Damper installation (motion) ratio: stroke = ratio * wheel travel, force on
# the wheel = ratio * damper force. 1.0 as printed in the paper.
installation_ratio: 1.0
# First-order coil current lag (s); 0 turns it off.
coil_time_constant_s: 0.0
