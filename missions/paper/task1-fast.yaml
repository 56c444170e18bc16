# Paper task 1, fast variant (Section VII-A, Figure 6): eq. (26) with T = 10 s,
# "equivalent to maximum desired acceleration of 1.6 m/s^2".
#
# Check of that figure with this file: the largest horizontal payload acceleration is 1.60 m/s^2
# (4 pi^2 ry / T^2 * 4 = 1.58 m/s^2 along y plus the x part); the 3-D norm, which also counts
# the rz = 0.35 m vertical motion, is 1.70 m/s^2 (tests/test_mission_paper.py checks both).
#
# Everything else as task1.yaml: ramps 10 s in / 5 s out, 335 g payload, cables 0.8 m.
# 4 cycles at full speed (40 s) keep the full-speed time close to task 1's 48 s: 55 s in all.

name: task1-fast
description: >
  Paper task 1 at T = 10 s (max desired acceleration 1.6 m/s^2 horizontal), 335 g payload.

payload:
  cable_length_m: 0.8

segments:
  - type: lemniscate           # eq. (26)
    rx_m: 1.0
    ry_m: 1.0
    rz_m: 0.35
    z0_m: 0.55
    period_s: 10.0
    ramp_in_s: 10.0
    cycles: 4
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 10.0                # after the ramp-in

scenario:
  extra_masses:
    - {offset_m: 0.0, mass_kg: 0.180}   # 155 g bar + 180 g = 335 g
