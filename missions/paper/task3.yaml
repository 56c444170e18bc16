# Paper task 3 (Section VII-C): "transportation under wind-like disturbances".
#
# A 25 x 25 cm foam plate on top of each vehicle adds drag; the bar flies the circle of
# eq. (27):  x = rx sin(2 pi t / T),  y = ry cos(2 pi t / T),  z = z0
# with rx = ry = 1 m, z0 = 0.55 m, T = 5 s ("accelerations up to 1.6 m/s^2": 4 pi^2 / 25 = 1.58).
# Payload: the bare 155 g bar; with the two 60 g plates the paper's "combined load" is 275 g.
#
# Not in the paper, chosen here:
# * ramps: the paper gives ramps only for task 1; starting a T = 5 s circle at full speed would
#   step the desired velocity to 1.26 m/s, so we reuse task 1's 10 s in / 5 s out;
# * 6 cycles at full speed (30 s): 45 s in all;
# * cables 0.8 m (the paper's length for tasks 1-4), bar yaw 0 and pitch 0 (not stated).

name: task3
description: >
  Paper task 3: circle eq. (27), T = 5 s, drag plates on both vehicles from the start,
  155 g bar (275 g with the plates).

payload:
  cable_length_m: 0.8

segments:
  - type: circle               # eq. (27); starts at (0, 1, 0.55) moving towards +x
    rx_m: 1.0
    ry_m: 1.0
    z0_m: 0.55
    period_s: 5.0
    ramp_in_s: 10.0
    cycles: 6
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 10.0                # after the ramp-in

scenario: ../scenarios/drag-plates.yaml   # plates mounted before take-off
