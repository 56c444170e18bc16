# Paper task 2 with the model error drawn instead of fixed: 100 draws of the ground station's
# identified A, B, each entry scaled by a factor in [0.8, 1.2] (+-20 %, independently per axis),
# flown by `adaptive` and by `pid` on the same draws and seeds: 200 flights.
#
#   groundstation sweep bench/sweeps/task2-model-error.yaml --out sweeps/task2-model-error
#   groundstation sweep bench/sweeps/task2-model-error.yaml --ray          # the same on a local Ray instance
#
# The mission's own scenario (180 g on the bar, the paper's 0.8 scales) stays, with its scales
# replaced by the drawn ones. Every flight is seeded from `seed` and its draw: the same file gives
# the same table on any worker count, on the pool or on Ray.
name: task2-model-error
description: Paper task 2 with +-20 % model error in every identified a_i, b_i; adaptive against pid.
seed: 2026
samples: 100
missions: [paper/task2]
configs: [bebop2-pair]
presets: [adaptive, pid]
parameters:
  model_error_a: {uniform: [0.8, 1.2]}
  model_error_b: {uniform: [0.8, 1.2]}
