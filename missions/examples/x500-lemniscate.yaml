# Example for the X500-class pair (configs/x500-pair.yaml): the paper's tilted lemniscate eq. (26)
# at this pair's scale, 4 x 3 m, T = 12 s (payload acceleration up to 1.7 m/s^2, as the paper's
# fastest task).
#
#   groundstation sim missions/examples/x500-lemniscate.yaml --config x500-pair

name: x500-lemniscate
description: X500 pair - tilted lemniscate 4 x 3 x 0.8 m, T = 12 s, 8 s ramp-in, 3 cycles, 5 s ramp-out.

segments:
  - type: lemniscate
    rx_m: 2.0
    ry_m: 1.5
    rz_m: 0.4
    z0_m: 1.2
    period_s: 12.0
    ramp_in_s: 8.0
    cycles: 3
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 8.0                 # from the end of the ramp-in
