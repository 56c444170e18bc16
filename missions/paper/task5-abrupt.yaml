# Paper task 5 as the paper flew it: no ramp-in (the desired velocity jumps from rest to
# 0.44 m/s at t = 0) and an abrupt halt (the desired velocity drops to zero when the positioning
# task starts). See task5.yaml for the task itself; `groundstation check` warns about both jumps.
# Three full cycles: the masses go on exactly after the first (t = 30 s) and second (t = 60 s).

name: task5-abrupt
description: >
  Paper task 5 with the paper's abrupt start (no ramp-in) and halt; events at t = 30 s and 60 s.

payload:
  cable_length_m: 1.15

segments:
  - type: lemniscate28         # eq. (28)
    rx_m: 1.0
    ry_m: 1.0
    rz_m: 0.35
    z0_m: 0.45
    period_s: 30.0
    cycles: 3                  # no ramps: 90 s, ends where it started, at (0, 1, 0.45)
    yaw: {mode: constant, value_deg: 90.0}
    pitch: {mode: constant, value_deg: 0.0}

  - type: goto                 # the "positioning task", commanded while moving
    position_m: [0.0, 0.0, 0.6]
    duration_s: 5.0

  - type: hold
    duration_s: 10.0

events:
  - {type: add_mass, t_s: 30.0, offset_m: 0.725, mass_kg: 0.180}
  - {type: add_mass, t_s: 60.0, offset_m: -0.725, mass_kg: 0.240}
