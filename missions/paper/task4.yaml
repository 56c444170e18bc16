# Paper task 4 (Section VII-D): "maneuvering the payload to avoid obstacles".
#
# Circle eq. (27), rx = ry = 1 m, z0 = 0.55 m, T = 9 s, cables 0.8 m, the bar turned to follow
# the path ("the payload desired orientation is given by the tangent of the trajectory") and
# tilted by beta = 20 deg.
#
# Yaw: the issue asks for the tangent, and so does the paper's text, but the paper's formula
#   alpha = atan2(y_bar, x_bar) - 180 deg
# is the RADIAL direction (the bar would point at the centre, across the path). We follow the
# tangent: 'mode: tangent' points the yaw along the horizontal direction of motion, and
# offset -180 deg reverses it so that vehicle index 0 (the paper's x_1, the bar's origin end)
# leads: the bar's yaw points from vehicle 0 to vehicle 1, i.e. backwards. To fly the formula
# literally, write  yaw: {mode: radial, offset_deg: -180}.
# At full speed the bar turns at 360 deg / 9 s = 40 deg/s.
#
# Not in the paper, chosen here: the bar is lifted level, tilted to 20 deg in 4 s before the
# circle and levelled again after it; ramps 10 s in / 5 s out as task 1 (T = 9 s is fast enough
# that a full-speed start would step the velocity by 0.7 m/s); 3 cycles at full speed.

name: task4
description: >
  Paper task 4: circle eq. (27), T = 9 s, bar yaw tangent to the path (vehicle 0 leading),
  bar pitch 20 deg, cables 0.8 m.

payload:
  cable_length_m: 0.8

segments:
  - type: hold                 # at the circle's first point, bar level, already turned
    name: settle
    duration_s: 2.0
    position_m: [0.0, 1.0, 0.55]
    yaw: {mode: constant, value_deg: -180.0}   # = tangent (+x) - 180 deg at the circle start
    pitch: {mode: constant, value_deg: 0.0}

  - type: hold                 # tilt the bar in place
    name: tilt
    duration_s: 4.0
    pitch: {mode: ramp, to_deg: 20.0}

  - type: circle               # eq. (27)
    name: circle
    rx_m: 1.0
    ry_m: 1.0
    z0_m: 0.55
    period_s: 9.0
    ramp_in_s: 10.0
    cycles: 3
    ramp_out_s: 5.0
    yaw: {mode: tangent, offset_deg: -180.0}   # along the path, vehicle 0 in front
    pitch: {mode: constant, value_deg: 20.0}

  - type: hold                 # level the bar again before set-down
    name: level
    duration_s: 4.0
    pitch: {mode: ramp, to_deg: 0.0}

evaluation:
  start_s: 16.0                # after the tilt (6 s) and the circle's ramp-in (10 s)
  end_s: 48.0                  # end of the circle's ramp-out (6 + 10 + 27 + 5)
