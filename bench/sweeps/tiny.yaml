# The smallest useful sweep (tests, smoke runs): 3 draws x 2 presets of a 4 s mission, ~20 s of
# simulated flight each. groundstation sweep bench/sweeps/tiny.yaml --workers 2 --out /tmp/tiny
name: tiny
description: Three draws of model error and wind on a short hold-and-move, adaptive against pid.
seed: 1
samples: 3
missions: [tiny-hold.yaml]        # relative to this file
configs: [bebop2-pair]
presets: [adaptive, pid]
parameters:
  model_error_a: {uniform: [0.8, 1.2]}
  wind_speed_m_s: {choice: [0.0, 0.5]}
  mocap_latency_s: {normal: {mean: 0.01, std: 0.005, min: 0.0, max: 0.03}}
