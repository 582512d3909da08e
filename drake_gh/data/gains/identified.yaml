# K_ff(s, p) identified on this plant (SPEC section 7, static recipe):
# K_ff = d u / d tau_slope, u the steady PI torque in closed loop at a held
# speed on constant grades, tau_slope the estimator's steady output.
name: identified
source: drake-gh identify scenarios/test2_sectors.yaml --recipe static (0.5 m/s, grades -4 -2 0 2 4 %)
payload_breakpoints_kg: [0.0, 70.0]
soils:
- soil: 1
  name: gravel_sand
  k_ff: [0.9999986925416473, 0.9999987613359267]
- soil: 2
  name: concrete
  k_ff: [1.000000069907235, 1.0000001321582088]
- soil: 3
  name: compact_sand
  k_ff: [0.9999997376441867, 0.9999998029435229]
- soil: 0
  name: default
  k_ff: [1.0000000893962884, 1.0000001552212383]
default_k_ff: 1.0000000893962884
