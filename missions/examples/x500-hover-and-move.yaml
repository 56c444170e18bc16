# Example for the X500-class pair (configs/x500-pair.yaml: 2 m bar, 1 m cables, 10 x 10 m hall):
# the hover-and-move example at this pair's scale. Lift-off point, a 2 m move across and up, a
# turn of the bar in place, a tilt, and back.
#
#   groundstation check missions/examples/x500-hover-and-move.yaml --config x500-pair
#   groundstation sim missions/examples/x500-hover-and-move.yaml --config x500-pair
#
# Positions are world ENU metres (x east, y north, z up) of the bar's centre; angles in degrees.

name: x500-hover-and-move
description: X500 pair - hover, move 2 m east and 0.5 m up, turn the bar 90 deg, tilt it 15 deg, come back.

segments:
  - type: hold
    duration_s: 3.0
    position_m: [0.0, 0.0, 1.0]

  - type: goto                 # peak speed 0.8 m/s, peak acceleration 0.6 m/s^2
    position_m: [2.0, 0.0, 1.5]
    max_speed_m_s: 0.8
    max_acc_m_s2: 0.6

  - type: hold
    duration_s: 2.0

  - type: goto                 # turn the 2 m bar in place: its ends move 1.6 m
    yaw_deg: 90.0
    duration_s: 6.0

  - type: hold                 # tilt while holding: vehicle 1's end goes up
    duration_s: 4.0
    pitch: {mode: ramp, to_deg: 15.0}

  - type: goto
    position_m: [0.0, 0.0, 1.0]
    yaw_deg: 0.0
    pitch_deg: 0.0
    duration_s: 7.0

  - type: hold
    duration_s: 3.0
