# Seed constraint test: Test 2 with the adaptive MPC limits (seed 3.4).
# beta = 0.9 F_rmax / F_long,max per sector; F_long,max from a first run of
# the same scenario without the limits (the paper's "hazardous areas"), done
# automatically when no peaks are given.  --set control.limits.mode=online
# takes F_long,max from the current estimate instead.
# Everything else is test2_sectors.yaml's.
base: test2_sectors.yaml
name: constraints
description: Seed Test 2 with adaptive MPC limits (traction below F_rmax with a 10 % margin)
control:
  limits: {enabled: true, mode: offline, safety_factor: 0.9}
