# Full vehicle (7 degrees of freedom: body heave, pitch, roll, four wheels), SI units.
# Corner order everywhere: front_left, front_right, rear_left, rear_right. A per-corner key
# takes one number (all four corners) or a list of four.
#
# Default: the paper's quarter car (section 4.1) scaled to four corners. With a = b each
# corner carries 1600 / 4 = 400 kg of body statically, the paper's sprung mass.
# Inertias and geometry are typical of a 1.6 t mid-size saloon (pitch 2500 kg m^2 gives a
# dynamic index I_pitch / (m a b) = 0.92; roll 550 kg m^2 about the roll axis through the
# centre of gravity; 1.55 m tracks; 2.6 m wheelbase).
body_mass_kg: 1600.0
pitch_inertia_kg_m2: 2500.0
roll_inertia_kg_m2: 550.0
cg_to_front_axle_m: 1.3          # a
cg_to_rear_axle_m: 1.3           # b
track_front_m: 1.55
track_rear_m: 1.55
unsprung_mass_kg: 50.0
spring_stiffness_N_per_m: 35000.0     # at the wheel
tire_stiffness_N_per_m: 200000.0
installation_ratio: 1.0               # stroke = ratio * wheel travel (as quarter_car.yaml)
# Anti-roll bars: force k (d_left - d_right) on each side of an axle (N/m of deflection
# difference at the wheel); 0 = none.
anti_roll_front_N_per_m: 0.0
anti_roll_rear_N_per_m: 0.0
# Seat point, from the centre of gravity: x forward, y left (m). A driver's seat of a
# left-hand-drive car, slightly ahead of the centre of gravity.
seat_x_m: 0.3
seat_y_m: 0.35
# Damper parameter file per corner ("" = the shipped paper_damper.yaml); a relative path is
# taken from this file's folder. One file or a list of four, so front and rear dampers can
# be fitted separately.
damper_yaml: ""
