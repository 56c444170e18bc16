# Paper task 1 (Section VII-A): "transportation at high accelerations and payload weight".
#
# Tilted lemniscate, eq. (26):
#   x = rx cos(2 pi t / T),  y = ry sin(4 pi t / T),  z = z0 + rz sin(4 pi t / T)
# with rx = ry = 1 m, rz = 0.35 m, z0 = 0.55 m, T = 16 s, cables 0.8 m.
# The paper ramps the trajectory frequency up over 10 s and down over 5 s. It does not say how
# many cycles were flown: we fly 3 cycles at full speed (48 s), so the mission lasts
# 10 + 48 + 5 = 63 s. (The ramps add another 7.5 s worth of phase: the curve ends near the
# opposite tip of the figure eight, not where it started.)
#
# Payload: the 155 g bar plus 180 g "nearby the CoM" = 335 g (payload-to-vehicles ratio 0.335).
# The 180 g is simulation truth (scenario below); on a real flight you attach it yourself.
#
# Mission clock 0 = start of the lemniscate, at its first point (1, 0, 0.55) m; the flight plan
# takes off and lifts the bar there before, and sets it down after.

name: task1
description: >
  Paper task 1: tilted lemniscate eq. (26), T = 16 s, 10 s ramp-in, 5 s ramp-out,
  335 g payload (bar + 180 g at the centre), cables 0.8 m.

payload:
  cable_length_m: 0.8          # l in eq. (2); the bar stays 1.45 m / 155 g (vehicle-pair config)

segments:
  - type: lemniscate           # eq. (26)
    rx_m: 1.0
    ry_m: 1.0
    rz_m: 0.35
    z0_m: 0.55
    period_s: 16.0
    ramp_in_s: 10.0            # frequency rises smoothly from 0 to 2 pi / T
    cycles: 3                  # at full speed
    ramp_out_s: 5.0            # and falls smoothly back to 0
    yaw: {mode: constant, value_deg: 0.0}     # bar along world x
    pitch: {mode: constant, value_deg: 0.0}   # bar level

evaluation:
  start_s: 10.0                # metrics from the end of the ramp-in to the end of the mission

scenario:
  extra_masses:
    - {offset_m: 0.0, mass_kg: 0.180}   # "nearby the CoM of the bar": total payload 335 g
