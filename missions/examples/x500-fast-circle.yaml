# Beyond the paper's accelerations (X500-class pair, configs/x500-pair.yaml): a circle of 2.5 m
# radius at T = 4.9 s, a sustained payload acceleration of 4.1 m/s^2 (2.6 times the paper's
# fastest task, task 1 fast, 1.6 m/s^2) at 3.2 m/s, for five laps. The payload needs 23 deg of
# tilt, the vehicles about 26 deg (the cables swing out by l a / g; on a circle that multiplies
# the vehicles' acceleration by 1 + l w^2 / g = 1.17) against the 35 deg limit.
#
#   groundstation check missions/examples/x500-fast-circle.yaml --config x500-pair
#   groundstation sim missions/examples/x500-fast-circle.yaml --config x500-pair

name: x500-fast-circle
description: X500 pair - circle r = 2.5 m, T = 4.9 s (payload 4.1 m/s^2 at 3.2 m/s), 10 s ramp-in, 5 laps, 6 s ramp-out.

segments:
  - type: circle               # eq. (27) shape, starts at (0, 2.5, 1.2)
    rx_m: 2.5
    ry_m: 2.5
    z0_m: 1.2
    period_s: 4.9
    ramp_in_s: 10.0
    cycles: 5
    ramp_out_s: 6.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 10.0                # from the end of the ramp-in
