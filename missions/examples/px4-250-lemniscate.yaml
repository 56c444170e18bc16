# Example for the 250-class pair (configs/px4-250-pair.yaml): the paper's tilted lemniscate
# eq. (26), 3 x 2 m, T = 10 s (payload acceleration up to 1.7 m/s^2, as the paper's fastest
# task), in the default 6 x 6 m room.
#
#   groundstation sim missions/examples/px4-250-lemniscate.yaml --config px4-250-pair

name: px4-250-lemniscate
description: 250 pair - tilted lemniscate 3 x 2 x 0.6 m, T = 10 s, 8 s ramp-in, 3 cycles, 5 s ramp-out.

segments:
  - type: lemniscate
    rx_m: 1.5
    ry_m: 1.0
    rz_m: 0.3
    z0_m: 0.8
    period_s: 10.0
    ramp_in_s: 8.0
    cycles: 3
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 8.0
