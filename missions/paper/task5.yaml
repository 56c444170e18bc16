# Paper task 5 (Section VII-E): "unbalanced load transportation".
#
# Tilted lemniscate eq. (28):
#   x = rx sin(4 pi t / T),  y = ry cos(2 pi t / T),  z = z0 + rz sin(4 pi t / T)
# with rx = ry = 1 m, rz = 0.35 m, z0 = 0.45 m, T = 30 s, cables 1.15 m, bar yaw 90 deg,
# pitch 0. After one cycle (t = 30 s) 180 g go on one end of the bar, after another (t = 60 s)
# 240 g on the other end: 155 + 180 + 240 = 575 g at the end (ratio 0.575). Then the operator
# halts the trajectory and commands a position hold at [0, 0, 0.6] m.
#
# Ramp-in: the paper used none, and lists that as one of three stacked adverse start conditions
# that caused oscillations (payload off the trajectory, lifting during transport, y-acceleration
# starting at its maximum). Our flight plan lifts the bar onto the curve's first point at rest
# before t = 0, so without a ramp the desired velocity would jump by 0.44 m/s at t = 0. The
# task is about the unbalanced load, not the kick, so we ramp in over 5 s (1/12 of a cycle of
# phase). The events stay at the paper's t = 30 s and 60 s (2.5 s before the cycle ends).
# The halt is a smooth 5 s ramp-out and a 5 s goto instead of the paper's step.
# For the paper's abrupt start and halt, fly task5-abrupt.yaml.
#
# Extremities: offset +0.725 m is the end of vehicle index 0 (paper x_1), -0.725 m the other;
# the paper does not say which end got which mass.
# The lowest point of the curve is z0 - rz = 0.10 m above the floor (as in the paper).

name: task5
description: >
  Paper task 5: lemniscate eq. (28), T = 30 s, cables 1.15 m, yaw 90 deg; +180 g at one end at
  t = 30 s, +240 g at the other at t = 60 s; then a position hold at [0, 0, 0.6] m.

payload:
  cable_length_m: 1.15

segments:
  - type: lemniscate28         # eq. (28); starts at (0, 1, 0.45)
    name: lemniscate
    rx_m: 1.0
    ry_m: 1.0
    rz_m: 0.35
    z0_m: 0.45
    period_s: 30.0
    ramp_in_s: 5.0
    cycles: 3
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 90.0}   # bar along world y
    pitch: {mode: constant, value_deg: 0.0}

  - type: goto                 # the paper's "positioning task"
    name: to centre
    position_m: [0.0, 0.0, 0.6]
    duration_s: 5.0

  - type: hold
    name: position hold
    duration_s: 10.0

evaluation:
  start_s: 5.0                 # after the ramp-in, to the end of the hold

events:
  - {type: add_mass, t_s: 30.0, offset_m: 0.725, mass_kg: 0.180}    # end of vehicle index 0
  - {type: add_mass, t_s: 60.0, offset_m: -0.725, mass_kg: 0.240}   # end of vehicle index 1
