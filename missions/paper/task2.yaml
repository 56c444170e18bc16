# Paper task 2 (Section VII-B): "transportation with parameter uncertainties".
#
# The trajectory of task 1 (eq. (26), T = 16 s, ramps 10 s / 5 s, 3 cycles) "was used once
# again, but here we purposely introduced an error in the identified values of the dynamic
# parameters ... of around 20 %". The paper does not say which way; the error and the 180 g of
# task 1 are in the scenario file ../scenarios/task2-model-error.yaml (see its comments for the
# choice of scales). The paper does not say whether the 180 g stayed on: we keep task 1's set-up
# so that task 2 differs from task 1 by the model error only.

name: task2
description: >
  Paper task 2: task 1's lemniscate with the ground station's identified model A, B
  scaled by 0.8 (20 % under-estimated), 335 g payload.

payload:
  cable_length_m: 0.8

segments:
  - type: lemniscate           # eq. (26), as task 1
    rx_m: 1.0
    ry_m: 1.0
    rz_m: 0.35
    z0_m: 0.55
    period_s: 16.0
    ramp_in_s: 10.0
    cycles: 3
    ramp_out_s: 5.0
    yaw: {mode: constant, value_deg: 0.0}
    pitch: {mode: constant, value_deg: 0.0}

evaluation:
  start_s: 10.0

scenario: ../scenarios/task2-model-error.yaml   # relative to this file
