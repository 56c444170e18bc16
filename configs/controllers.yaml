# Controller presets for groundstation.core.params.ControllerParams.
#
# Parameter vector per vehicle (eq. (18)): [a1, b1, a2, b2, a3, b3], extended with bias terms
# [c1, c2, c3] when bias_terms is true. The initial A, B come from the vehicle config
# (identified_a / identified_b, paper Section VI: A = diag(0.39, 0.40, 0.25),
# B = diag(0.21, 0.20, 1.01)) unless theta_initial is given.
# Units: kappa_1 [m/s per m, rad/s per rad], kappa_2 [1/m, 1/rad], kappa_d [normalized command
# per m/s], kappa_theta [parameter unit per (regressor * m/s) per second, or per sample].

default: adaptive

presets:
  # ---------------------------------------------------------------------------------------
  # The paper exactly as published (Section VI). Nothing bounded, no bias terms, no shaping.
  # The only reading we had to choose: kappa_Theta is 6x6 diagonal (the paper writes 3x3 with
  # six entries) and is applied per second of measurement time. x_ddot_ref is analytic (the
  # paper's "obtained by differentiating" is available as acceleration_reference:
  # filtered_difference).
  paper:
    name: paper
    kappa_1: [2.5, 2.5, 3.0, 2.0, 2.0, 2.0]
    kappa_2: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    compensator: adaptive
    kappa_d: [2.7, 2.7, 3.0]
    kappa_theta: [1.0e-3, 1.0e-4, 1.0e-3, 1.0e-4, 2.0e-3, 5.0e-3]   # 1e-3 diag(1, .1, 1, .1, 2, 5)
    adaptation_time_base: per_second
    bias_terms: false
    parameter_bounds: none
    freeze_adaptation_when_saturated: false
    acceleration_reference: analytic
    shaping: none
    max_dt_s: 0.2

  # ---------------------------------------------------------------------------------------
  # Default: the paper's structure (eqs. (2)-(6), (3), (16)-(19)) with the departures below.
  # Initial values from the analysis in design.md section 7; the lead tunes them from
  # simulation measurements.
  adaptive:
    name: adaptive
    kappa_1: [2.5, 2.5, 3.0, 2.0, 2.0, 2.0]      # paper (no departure)
    kappa_2: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]      # paper (no departure)
    compensator: adaptive
    kappa_d: [2.7, 2.7, 3.0]                     # paper (no departure)
    # DEPARTURE: bias terms c1..c3 (constant regressor columns). At hover x_ddot_ref = x_dot = 0,
    # so eq. (18) cannot produce any steady command: the payload's weight share, trim errors and
    # steady wind / drag-plate forces otherwise stay as a steady velocity error of c / kappa_D.
    bias_terms: true
    # DEPARTURE: gains that actually adapt. With the paper's per-second gains Theta moves
    # ~1e-4 per second (design.md section 7): over a one-minute task it is a fixed compensator.
    # Sizing: the update is kappa * regressor * v, and v shrinks as tracking improves; with
    # |x_ddot_ref| ~ 1 m/s^2 and |v| ~ 0.05 m/s, a 20 % change of a_i (~0.08) in ~10 s needs
    # kappa_a ~ 0.2; b_i likewise with |x_dot| ~ 1 m/s. Measured on the ideal plant eq. (15)
    # with A 20 % high and B 20 % low (tests/test_core_controller.py set-up, circle T = 6 s):
    # a1 went 0.39 -> 0.45 (true 0.47) in 40 s; position error 30-40 s: 0.6 cm vs 1.4 cm (paper).
    # z gains are lower: vertical excitation is small and a3/b3 describe the autopilot's own loop.
    # The bias gains make an integral on v with a slow pole at ~kappa_c / kappa_D ~ 0.15 1/s
    # (overdamped with A ~ 0.4); raise them for faster weight/wind rejection. Noise note: the
    # analytic x_ddot_ref and v share the measured velocity noise, which biases a_i downwards
    # by about kappa_a * kappa_1 * kappa_2 * sigma_v^2 per second (2e-4 /s at sigma_v = 2 cm/s).
    # (For comparison: the paper's gains read per sample at 30 Hz are 3e-2 diag(1, .1, 1, .1, 2, 5)
    # per second.)
    #             a1   b1   a2   b2   a3   b3   c1   c2   c3
    kappa_theta: [0.2, 0.1, 0.2, 0.1, 0.1, 0.1, 0.4, 0.4, 0.4]
    adaptation_time_base: per_second
    # DEPARTURE: projection onto intervals. Eq. (19) alone drifts under noise and unmodelled
    # swing; the box keeps A positive (the control law divides nothing, but a non-positive a_i
    # inverts the feed-forward) and bounds what misidentification (+-20 %, task 2), payload
    # mass (a_i grows with M) and drag plates (b_i) can require. Generous on purpose.
    parameter_bounds: projection
    #          a1    b1   a2    b2   a3    b3   c1    c2    c3
    theta_min: [0.15, 0.0, 0.15, 0.0, 0.10, 0.5, -0.3, -0.3, -0.5]
    theta_max: [1.20, 0.8, 1.20, 0.8, 0.80, 2.0, 0.3, 0.3, 0.5]
    # DEPARTURE: hold an axis' parameters while its command saturates: eq. (15) does not hold
    # when the command is clipped, so adapting then only winds the parameters up.
    freeze_adaptation_when_saturated: true
    acceleration_reference: analytic             # paper's intent, computed exactly
    acceleration_filter_tau_s: 0.05
    # DEPARTURE: reference shaping through the cable directions (pendulum flatness). The
    # unshaped reference has an error floor of ~ l a / g while accelerating (12 cm at
    # 1.6 m/s^2 with l = 0.8 m), which no feedback on the vehicles can remove.
    shaping: cable_flatness
    max_dt_s: 0.2
    # Climb-rate emulation for THRUST (PX4) autopilots (the paper's Bebop has its own):
    # tau_z = a3 / b3 = 0.25 / 1.01 s reproduces the paper's identified z model; the hover
    # thrust integral absorbs the payload weight and its task-5 changes.
    thrust:
      tau_z_s: 0.25
      hover_thrust_gain: 0.2
      hover_thrust_min: 0.1
      hover_thrust_max: 0.9
      max_vertical_acc_m_s2: 5.0

  # ---------------------------------------------------------------------------------------
  # PID baseline the paper compares against: same formation + kinematic layers as 'paper', a
  # FIXED compensator with the nominal identified A, B (never adapted, so task 2's
  # misidentification hurts it as the paper says) plus PID on the velocity error v, per axis.
  # Initial gains: kp = kappa_D of the paper (so that with ki = kd = 0 it is exactly the
  # paper's compensator with frozen parameters); the lead runs a gain search.
  # Shaping is off, as in the paper's comparison; turn it on to compare shaped controllers.
  pid:
    name: pid
    kappa_1: [2.5, 2.5, 3.0, 2.0, 2.0, 2.0]
    kappa_2: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    compensator: pid
    kappa_d: [2.7, 2.7, 3.0]                     # unused by the PID compensator
    kappa_theta: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # unused: nothing adapts
    bias_terms: false
    parameter_bounds: none
    acceleration_reference: analytic
    shaping: none
    max_dt_s: 0.2
    pid:
      kp: [2.7, 2.7, 3.0]              # [normalized command per m/s]
      ki: [0.8, 0.8, 0.8]              # [per m] on int(v dt), an integral position-offset correction
      kd: [0.1, 0.1, 0.05]             # [per m/s^2] on filtered dv/dt
      integral_limit: [0.3, 0.3, 0.5]  # anti-windup: |ki int v| <= this [normalized command]
      derivative_tau_s: 0.05
