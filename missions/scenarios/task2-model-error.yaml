# Scenario of paper task 2: the ground station's identified model is wrong by 20 %.
#
# The controller (eq. 16) computes u = A_hat x_ddot_ref + B_hat x_dot + kappa_D v with the
# identified A = diag(0.39, 0.40, 0.25), B = diag(0.21, 0.20, 1.01) (paper Section VI).
# The paper only says "an error ... of around 20 %". We scale every entry by 0.8: the model
# under-estimates how much command the vehicle needs, as for a worn vehicle with weaker motors,
# so the feed-forward falls short by 20 % on every axis, and on z (b3 ~ 1 is the climb-rate gain)
# the vehicles lag in climb and sag under the load. That is the error that eq. (19) must adapt
# away, and that a PID's integral can only partly hide. Over-estimating (scale 1.2) is the other
# choice: it over-drives the vehicles instead; try it by editing the scales below.
# The simulated vehicles keep their true dynamics.

name: task2-model-error
description: Identified model A, B scaled by 0.8 on every axis; 180 g at the bar centre (as task 1).

model_error:
  a_scale: [0.8, 0.8, 0.8]
  b_scale: [0.8, 0.8, 0.8]

extra_masses:
  - {offset_m: 0.0, mass_kg: 0.180}   # task 1's set-up: 335 g payload
