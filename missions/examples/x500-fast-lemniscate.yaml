# Beyond the paper's accelerations (X500-class pair, configs/x500-pair.yaml): a lemniscate whose
# payload acceleration reaches 4.3 m/s^2, 2.7 times the paper's fastest task (task 1 fast,
# 1.6 m/s^2), at up to 3.2 m/s. At full speed (T = 7.6 s) the y component alone is
# 4 ry (2 pi / T)^2 = 4.1 m/s^2: 23 deg of tilt for the payload against the 35 deg limit. The
# vehicles need more than the payload: on a periodic path each swings its cable out by about
# l a / g, which multiplies its own acceleration by 1 + l w^2 / g (w = 2 * 2 pi / T on y: 1.28),
# about 5.4 m/s^2 or 29 deg here (`check` places the vehicles with vertical cables and does not
# see this). A slower, larger curve keeps that factor small; the same acceleration at T = 6.2 s
# on a 3 x 2 m curve saturates the vehicles' tilt.
#
#   groundstation check missions/examples/x500-fast-lemniscate.yaml --config x500-pair
#   groundstation sim missions/examples/x500-fast-lemniscate.yaml --config x500-pair

name: x500-fast-lemniscate
description: X500 pair - lemniscate 5 x 3 m, T = 7.6 s (payload up to 4.3 m/s^2, 3.2 m/s), 10 s ramp-in, 3 cycles, 6 s ramp-out.

segments:
  - type: lemniscate
    rx_m: 2.5
    ry_m: 1.5
    rz_m: 0.0
    z0_m: 1.2
    period_s: 7.6
    ramp_in_s: 10.0
    cycles: 3
    ramp_out_s: 6.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 10.0                # from the end of the ramp-in
