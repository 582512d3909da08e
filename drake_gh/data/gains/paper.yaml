# Gain-scheduled feedforward K_ff(s, p) of the seed paper (Table 3),
# K_ff = K_s / K_m with K_m = 1.33.  Linear in the payload between the
# breakpoints, clamped outside them.  Soils not listed get default_k_ff.
name: paper
source: seed paper, Table 3
payload_breakpoints_kg: [0.0, 70.0]
soils:
  - {soil: 1, name: gravel_sand, k_ff: [0.031, 0.025]}
  - {soil: 2, name: concrete, k_ff: [0.021, 0.051]}
  - {soil: 3, name: compact_sand, k_ff: [0.021, 0.015]}
default_k_ff: 0.0
