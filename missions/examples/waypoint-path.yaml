# Example: a waypoint path around a 1.6 x 1.2 m rectangle, passing the corners smoothly,
# then a circle whose start is reached by an automatic transition.

name: waypoint-path
description: Rectangle through waypoints without stopping, then one slow circle.

start:                         # needed because the first segment is a waypoint path
  position_m: [-0.8, -0.6, 0.7]
  yaw_deg: 0.0

segments:
  - type: waypoints
    pass_through: true         # do not stop at the corners (start and end at rest)
    max_speed_m_s: 0.5         # leg durations from these when a point has no duration_s
    max_acc_m_s2: 0.4
    points:
      - {position_m: [0.8, -0.6, 0.7]}
      - {position_m: [0.8, 0.6, 0.9], yaw_deg: 45.0}     # the bar turns on the way
      - {position_m: [-0.8, 0.6, 0.9], duration_s: 5.0}
      - {position_m: [-0.8, -0.6, 0.7], yaw_deg: 0.0}

  - type: circle               # eq. (27) shape: starts at (cx, cy + ry, z0)
    rx_m: 0.8
    ry_m: 0.8
    z0_m: 0.8
    period_s: 20.0
    ramp_in_s: 8.0
    cycles: 1
    ramp_out_s: 8.0
    transition_s: 4.0          # the circle starts elsewhere: a smooth 4 s goto gets there
    yaw: {mode: radial, offset_deg: -90.0}  # atan2(y - cy, x - cx) - 90 deg: along a circle, this is the tangent
