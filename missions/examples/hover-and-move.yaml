# Example: lift-off point, a move, a turn in place, and back.
#
# Mission clock 0 = start of the first segment; the flight plan takes off and lifts the bar to
# the first pose before it, and sets it down after the last segment.
# Positions are world ENU metres (x east, y north, z up) of the bar's centre; angles in degrees.

name: hover-and-move
description: Hover, move 1 m east and up, turn the bar 90 deg, tilt it, come back.

segments:
  - type: hold                 # the first segment must say where it is
    duration_s: 3.0
    position_m: [0.0, 0.0, 0.6]

  - type: goto                 # duration from the limits: peak speed 0.4 m/s, peak acc 0.3 m/s^2
    position_m: [1.0, 0.0, 0.8]
    max_speed_m_s: 0.4
    max_acc_m_s2: 0.3

  - type: hold
    duration_s: 2.0

  - type: goto                 # turn the bar in place, the shortest way round
    yaw_deg: 90.0
    duration_s: 6.0

  - type: hold                 # tilt while holding: end of vehicle 1 goes up
    duration_s: 4.0
    pitch: {mode: ramp, to_deg: 15.0}

  - type: goto                 # back home, level and straight, in 6 s
    position_m: [0.0, 0.0, 0.6]
    yaw_deg: 0.0
    pitch_deg: 0.0
    duration_s: 6.0

  - type: hold
    duration_s: 3.0
