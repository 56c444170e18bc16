# Excitation flight for `groundstation identify` (docs/identify.md): moves that excite every
# axis of both vehicles, so that a least-squares fit of the paper's model u = A x_dd + B x_d
# (Section V, eq. (15)) finds each a and b from the flight log:
#
#   groundstation sim missions/examples/excitation.yaml --config PAIR --log logs/exc   (or fly)
#   groundstation identify logs/exc --out model.yaml
#
#   1. steps along x, then y, then z: smooth rest-to-rest moves of 0.2 to 2.4 m in 1.5 to
#      5 s, each followed by a pause. Short, fast moves carry acceleration (they fix a); long
#      ones carry velocity (they fix b); the pauses give the command delay and the trim.
#   2. a three-axis Lissajous curve (harmonics 1, 2 and 3 on x, y and z): every axis moving at
#      once, at other frequencies than the steps.
#
# Bar yaw and pitch stay 0 (the bar along world x), and so does each vehicle's heading: the fit
# is in the vehicle's heading frame, which is then the world frame.
#
# Peak values (payload): 1.2 m/s, 1.25 m/s^2 (a tilt of 7.3 deg, half of a 15 deg limit), so
# that `groundstation check` passes with the default limits of bebop2-pair and px4-pair; the
# vehicles stay inside +-2.0 m in x, +-1.0 m in y and below 2.2 m (1.45 m bar, 0.8 m cables). For
# a pair that may move much more, scale the distances up (keep the durations) when identify says
# a b is not determined. Payload centre positions: world ENU metres.

name: excitation
description: >
  Identification flight: steps with pauses along x, y and z, then a three-axis Lissajous curve;
  bar yaw and pitch held at 0.

segments:
  - type: hold
    duration_s: 3.0
    position_m: [0.0, 0.0, 0.8]

  # --- x --------------------------------------------------------------------------------------
  - {type: goto, position_m: [1.2, 0.0, 0.8], duration_s: 4.0}     # 0.74 m/s, 0.70 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [-1.2, 0.0, 0.8], duration_s: 5.0}    # 1.18 m/s, 0.90 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 3.0}     # 0.98 m/s, 1.25 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.4, 0.0, 0.8], duration_s: 2.0}     # 0.49 m/s, 0.94 m/s^2
  - {type: hold, duration_s: 1.5}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 2.0}
  - {type: hold, duration_s: 2.0}

  # --- y --------------------------------------------------------------------------------------
  - {type: goto, position_m: [0.0, 1.0, 0.8], duration_s: 4.0}     # 0.62 m/s, 0.59 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, -1.0, 0.8], duration_s: 4.5}    # 1.09 m/s, 0.93 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 3.0}     # 0.82 m/s, 1.04 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, 0.4, 0.8], duration_s: 2.0}     # 0.49 m/s, 0.94 m/s^2
  - {type: hold, duration_s: 1.5}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 2.0}
  - {type: hold, duration_s: 2.0}

  # --- z --------------------------------------------------------------------------------------
  - {type: goto, position_m: [0.0, 0.0, 1.4], duration_s: 3.0}     # 0.49 m/s, 0.62 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, 0.0, 0.5], duration_s: 3.0}     # 0.74 m/s, 0.94 m/s^2
  - {type: hold, duration_s: 2.0}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 2.0}     # 0.37 m/s, 0.70 m/s^2
  - {type: hold, duration_s: 1.5}
  - {type: goto, position_m: [0.0, 0.0, 1.0], duration_s: 1.5}     # 0.33 m/s, 0.83 m/s^2
  - {type: hold, duration_s: 1.5}
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 1.5}
  - {type: hold, duration_s: 2.0}

  # --- all axes at once -----------------------------------------------------------------------
  - type: lissajous            # starts at (0, 0, 0.8): where the steps ended
    x: {amplitude_m: 0.8, harmonic: 1}
    y: {amplitude_m: 0.6, harmonic: 2}
    z: {amplitude_m: 0.15, harmonic: 3, centre_m: 0.8}
    period_s: 12.0
    ramp_in_s: 4.0
    cycles: 2
    ramp_out_s: 4.0
  - {type: goto, position_m: [0.0, 0.0, 0.8], duration_s: 4.0}
  - {type: hold, duration_s: 3.0}
