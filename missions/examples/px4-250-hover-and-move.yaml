# Example for the 250-class pair (configs/px4-250-pair.yaml: 1.2 m bar, 0.7 m cables): the
# hover-and-move example at this pair's scale, a little brisker (these vehicles have a fast
# attitude loop and 35 deg of tilt).
#
#   groundstation sim missions/examples/px4-250-hover-and-move.yaml --config px4-250-pair

name: px4-250-hover-and-move
description: 250 pair - hover, move 1.2 m east and up, turn the bar 90 deg, tilt it 20 deg, come back.

segments:
  - type: hold
    duration_s: 3.0
    position_m: [0.0, 0.0, 0.7]

  - type: goto                 # peak speed 0.6 m/s, peak acceleration 0.6 m/s^2
    position_m: [1.2, 0.0, 0.9]
    max_speed_m_s: 0.6
    max_acc_m_s2: 0.6

  - type: hold
    duration_s: 2.0

  - type: goto
    yaw_deg: 90.0
    duration_s: 4.0

  - type: hold
    duration_s: 4.0
    pitch: {mode: ramp, to_deg: 20.0}

  - type: goto
    position_m: [0.0, 0.0, 0.7]
    yaw_deg: 0.0
    pitch_deg: 0.0
    duration_s: 5.0

  - type: hold
    duration_s: 3.0
