# A tiny mission for the sweep's tests and smoke runs: lift the bar, hold it, move 30 cm, hold.
name: tiny-hold
description: Two short holds and a 30 cm move (about 20 s of simulated flight with take-off and landing).

segments:
  - type: hold
    duration_s: 1.0
    position_m: [0.0, 0.0, 0.5]
  - type: goto
    position_m: [0.3, 0.0, 0.5]
    duration_s: 2.0
  - type: hold
    duration_s: 1.0
