# Seed constraint test: Test 2 with the adaptive MPC limits (seed 3.4), and the
# traction safety that makes them hold.
# - control.limits: beta = 0.9 F_rmax / F_long,max per sector, F_long,max from a
#   first run of the same scenario without the limits (the paper's "hazardous
#   areas"), done automatically when no peaks are given; beta scales v_max and
#   a_max (the paper's) and, with yaw_channel, the turn rate and its change.
#   --set control.limits.mode=online takes F_long,max from the current estimate.
# - control.traction: each side's torque kept where its wheels' |F_lon| stays
#   under safety_factor F_rmax (the ISO 10 % margin less 1 %: the window's wheel
#   acceleration is one physics step old); lifted in row-end turns.
# The paper's own constraint test: --set control.traction.enabled=false
#   --set control.limits.yaw_channel=false.
# Everything else is test2_sectors.yaml's.
base: test2_sectors.yaml
name: constraints
description: Seed Test 2 with adaptive MPC limits and the traction limit (|F_lon| below F_rmax with a 10 % margin)
control:
  limits: {enabled: true, mode: offline, safety_factor: 0.9, yaw_channel: true}
  traction: {enabled: true, safety_factor: 0.89}
