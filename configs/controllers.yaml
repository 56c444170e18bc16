# Controller presets for groundstation.core.params.ControllerParams.
#
# Parameter vector per vehicle (eq. (18)): [a1, b1, a2, b2, a3, b3], extended with bias terms
# [c1, c2, c3] when bias_terms is true. The initial A, B come from the vehicle config
# (identified_a / identified_b, paper Section VI: A = diag(0.39, 0.40, 0.25),
# B = diag(0.21, 0.20, 1.01)) unless theta_initial is given.
# Units: kappa_1 [m/s per m, rad/s per rad], kappa_2 [1/m, 1/rad], kappa_d [normalized command
# per m/s], kappa_theta [parameter unit per (regressor * m/s) per second, or per sample].
#
# Scale-free presets (groundstation/core/scaling.py): the normalized command u = [pitch / max_tilt,
# roll / max_tilt, climb / max_climb] makes every number that multiplies or bounds u depend on
# the vehicle (a1 = 1 / (g max_tilt): 0.39 at 15 deg, 0.19 at 30 deg). Each preset below is
# written for the paper's normalization, `reference_limits` (15 deg, 1 m/s, hover thrust 0.5);
# for a vehicle with other limits kappa_d, kappa_theta, theta_min/theta_max (all nine
# parameters) and the PID gains are multiplied per axis by max_tilt_ref / max_tilt (x, y) and
# max_climb_ref / max_climb (z), the hover-thrust gain and bounds by hover_thrust /
# hover_thrust_ref, so that they mean the same in physical units (tilt per m/s of velocity
# error, the model per m/s^2) on every airframe. Only the limits enter, never the identified
# model: a scenario's model_error moves neither the gains nor the box. On the shipped configs
# (15 deg, 1 m/s, hover thrust 0.5) every factor is exactly 1.

default: adaptive

presets:
  # ---------------------------------------------------------------------------------------
  # The paper exactly as published (Sections II-VI): eqs. (2)-(6) formation and kinematic law
  # with the Section VI gains, eqs. (16)-(19) adaptive compensator. Nothing bounded, no bias
  # terms, no shaping, no delay compensation, per-axis command limits. Where the paper is silent
  # or ambiguous, these are the readings this preset makes (docs/design.md section 3):
  #   * command scalings (Section V): u_theta = pitch / 15 deg, u_phi = roll / 15 deg with the
  #     sign of eq. (14) (M = [[c_psi, s_psi], [s_psi, -c_psi]]: u_phi > 0 tilts the thrust to
  #     -y), u_z = climb rate / (1 m/s); each clipped to [-1, 1] (tilt_limit: per_axis, so a
  #     diagonal command may tilt up to 21 deg); on a thrust autopilot u_z is the ground
  #     station's emulated climb-rate loop (thrust below).
  #   * R_psi of eq. (16) with the MEASURED yaw of each vehicle for a climb-rate autopilot (its
  #     roll and pitch act in the current body heading), the commanded heading for a thrust
  #     autopilot (PX4's attitude setpoint is in the frame of its own yaw); the heading is held
  #     constant (yaw_deg of the vehicle config: the paper leaves it free).
  #   * world-frame adaptation: eq. (15) w = A x_ddot + B x_dot with w = R_psi u, and the
  #     regressor eq. (18) of world-frame x_ddot_ref, x_dot: A, B are diagonal per WORLD axis.
  #   * angle wrapping: the formation errors of alpha_F, beta_F (and the bar yaw) are taken on
  #     the circle, never by plain subtraction.
  #   * kappa_Theta 6x6 diagonal (the paper prints a 3x3 with six entries), applied per second
  #     of measurement time (eq. (19) integrated with the measurement timestamps).
  #   * x_ddot_ref analytic: the derivative of eq. (3) and of J^{-1} (the paper's "obtained by
  #     differentiating" is acceleration_reference: filtered_difference).
  #   * on another airframe, its gains keep their physical meaning (reference_limits above).
  paper:
    name: paper
    tilt_limit: per_axis                         # Section V: each of roll, pitch within 15 deg
    reference_limits: {max_tilt_deg: 15.0, max_climb_rate_m_s: 1.0, hover_thrust: 0.5}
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
  # Default: the paper's structure (eqs. (2)-(6), (3), (16)-(19)) with the departures marked
  # DEPARTURE below. Each is measured in docs/tuning.md (ablation table: the departure turned
  # off, everything else kept, all paper tasks). Gains: bench/tune_adaptive.py on task 1 finds a
  # flat optimum (kappa_D 1.2, kappa_b 1.0, kappa_c 0.1: 8.5 mm vs 11 mm with these values) that
  # is fragile on task 5 (1.15 m cables: 36 mm RMS, recovery 5.7 s, b1 driven into its bound);
  # the values here are the search's start point, kept because they hold on every task.
  adaptive:
    name: adaptive
    reference_limits: {max_tilt_deg: 15.0, max_climb_rate_m_s: 1.0, hover_thrust: 0.5}
    # DEPARTURE: the combined tilt acos(cos roll cos pitch) is limited to max_tilt, as an
    # autopilot's tilt limit does (the paper limits roll and pitch each: on a diagonal its
    # commands tilt up to 21 deg, 28 % more horizontal authority than this).
    tilt_limit: combined
    # DEPARTURE (gains): kappa_1 and kappa_D re-tuned for the loop delay (~0.2 s from capture to
    # tilt). The paper's kappa_D = 2.7 is a velocity-loop crossover of kappa_D / a1 ~ 7 rad/s,
    # which has no phase margin left behind that delay (limit cycle at ~1 Hz, docs/design.md
    # section 7). Lower kappa_D and higher kappa_1 on x_F, y_F; beta_F keeps the paper's gain (it
    # carries the vehicle-to-vehicle height difference, task 5's unbalanced load). alpha_F and
    # rho_F: x_F is vehicle 1's position (fed back until origin_share below), so vehicle 2's
    # sideways and lengthwise position loops ran at kappa_1 of alpha_F and rho_F (rad/s per
    # rad = m/s per m at the bar's end); gains of 0.5 left vehicle 2 six times slower than
    # vehicle 1. From the generalization
    # benchmark's tuning set (bench/generalize.py --set tune, seeds 0-15, both pairs, geometric
    # mean of the payload RMS): 0.5 -> 1.0 took it 0.055 -> 0.047 m (Bebop-like pair) and
    # 0.047 -> 0.040 m (PX4 pair); 1.5-2.0 were no better then and the bar's twist mode (bifilar
    # pendulum, ~1.3 Hz) starts to show (paper task 1 yaw RMS 0.3 -> 0.6 deg already at 1.0).
    # 2026-12-24, with the second-order attitude model in the predictor (delay_compensation
    # below), the loop took more gain on the generalization benchmark: kappa_D 0.9 and alpha_F,
    # rho_F 1.25 gave 5-8 % lower payload RMS on tuning seeds 0-31 of all three pairs and bar yaw
    # p95 4.1 -> 3.3 deg (Bebop-like). Not taken: on paper task 1 the bar's twist mode (1.45 Hz)
    # then grows through the whole flight (yaw error 0.1 deg at 10 s, 4.5 deg at 80 s; RMS 0.6 ->
    # 1.3-1.8 deg), either gain alone raises the RMS to 0.9 deg, and kappa_D 1.0-1.5 makes an
    # off-centre load's twist unstable on the tuning set (6.7 deg yaw RMS). The twist mode, not
    # the vehicles' tracking, bounds these gains (docs/tuning.md section 3).
    # x_F, y_F: the same small-signal gain kappa_1 kappa_2 = 3 /s as before, but the feedback
    # speed kappa_1 tanh(kappa_2 e) saturates at 1 m/s instead of 3 m/s (DEPARTURE: kappa_2 =
    # 3 instead of the paper's 1). A plan that starts a curve at full speed (a velocity step,
    # which `check` warns about) no longer makes the vehicles chase it at several m/s and
    # overshoot. Tuning set (seeds 0-15): the one crash of both pairs (seed 12, an abrupt circle
    # with tangent yaw: the bar spun and hit a wall) is gone, an abrupt lemniscate drops 10 %;
    # the paper tasks are unchanged to the millimetre. Saturating at 0.4-0.6 m/s measured a few
    # per cent better on that set but holds a bar stopped by the operator's pause (a velocity
    # step to zero) less tightly (0.11 m 2 s after the pause instead of < 0.1 m).
    #         x_F  y_F  z_F  alpha beta  rho
    kappa_1: [1.0, 1.0, 3.0, 1.0,  2.0,  1.0]
    kappa_2: [3.0, 3.0, 1.0, 1.0, 1.0, 1.0]
    compensator: adaptive
    kappa_d: [0.8, 0.8, 3.0]
    # DEPARTURE: bias terms c1..c3 (constant regressor columns). At hover x_ddot_ref = x_dot = 0,
    # so eq. (18) cannot produce any steady command: trim errors and steady wind / drag-plate
    # forces otherwise stay as a steady velocity error of c / kappa_D.
    bias_terms: true
    # DEPARTURE: gains that actually adapt. With the paper's per-second gains Theta moves
    # ~1e-4 per second (docs/design.md section 7): over a one-minute task it is a fixed compensator.
    # Measured (docs/tuning.md): a1, a2 = 1 / (g tan(max tilt)) do not depend on the payload (the
    # autopilot's vertical loop scales the thrust with the load), b1, b2 = drag / ((m_vehicle +
    # its share of the payload) g max_tilt) do: 0.21 -> 0.16 expected with 335 g (measured
    # 0.21 -> 0.13-0.16), 0.13-0.14 with task 5's 575 g. So b adapts fastest, a slowly (it still
    # moves towards task 2's 20 % error), c1, c2 like an integral; c3 = 0: a climb-rate
    # autopilot already integrates the weight, and a second integrator on the same error winds
    # up and unwinds slowly (task 5 recovery 12 s instead of 4.5 s with 0.4).
    #             a1    b1   a2    b2   a3   b3   c1   c2   c3
    kappa_theta: [0.05, 0.3, 0.05, 0.3, 0.1, 0.1, 0.4, 0.4, 0.0]
    # DEPARTURE: b1, b2 start at the configured bar's load. The identified model is the
    # vehicle's own (the paper's), or the load it was identified with (identified_load_kg,
    # which `identify` writes); b = drag / ((m + load) g tan max_tilt), so a vehicle carrying
    # half of a 244 g bar starts at 0.17 instead of 0.21 (scaling.drag_for_load). Started too
    # high, the excess b x_dot runs the vehicles ahead of their velocity reference until b
    # adapts (a spin in place: the whole line 12 deg ahead of its plan at 87 deg/s; docs/tuning.md
    # section 8). Tuning seeds, geometric mean of the payload RMS: Bebop-like (0-31) 0.0381 ->
    # 0.0351 m (bar yaw p50 1.35 -> 1.19, p95 3.99 -> 3.96 deg), PX4 (0-31) 0.0324 -> 0.0308
    # (2.91 -> 2.78 deg), 250-class (0-15) 0.0311 -> 0.0305, X500 (0-15) 0.0547 -> 0.0528. A
    # faster b instead (kappa 0.6 / 1.0) measured 0.0366 / 0.0356 m (Bebop-like) with one more
    # mission at the tilt limit and the X500's bar yaw p95 6.95 / 7.26 deg.
    drag_for_load: true
    adaptation_time_base: per_second
    # DEPARTURE: projection onto intervals. Eq. (19) alone drifts under noise and unmodelled
    # swing: after task5-abrupt's step halt the pendulum swing drives b1 down (to 0.03 without
    # the box; with kappa_a = 0.2 a1 ran from 0.39 to 0.85). a1, a2 within about +-40 % of
    # 1 / (g max_tilt) = 0.39 (a1 g max_tilt in [0.64, 1.41]); b1, b2 from a quarter to 2.5
    # times the identified drag term (b1 g max_tilt = drag / mass in [0.13, 1.3] 1/s: payload
    # mass lowers b, drag plates raise it); a3 = tau_z / max_climb with tau_z in [0.15, 0.5] s,
    # b3 max_climb in [0.5, 2]; c within 30 % (x, y: 4.5 deg of tilt) and 50 % of the reference
    # command range. Stated for the reference limits, scaled to each vehicle's (above); an
    # identified model outside the scaled box widens it to include that value.
    parameter_bounds: projection
    #          a1    b1    a2    b2    a3    b3   c1    c2    c3
    theta_min: [0.25, 0.05, 0.25, 0.05, 0.15, 0.5, -0.3, -0.3, -0.5]
    theta_max: [0.55, 0.5,  0.55, 0.5,  0.5,  2.0, 0.3,  0.3,  0.5]
    # Not used: holding an axis' parameters while its command saturates
    # (freeze_adaptation_when_saturated) changed nothing measurable on any paper task (the
    # commands of this preset do not saturate); the projection box is what bounds the parameters.
    freeze_adaptation_when_saturated: false
    acceleration_reference: analytic             # paper's intent, computed exactly
    acceleration_filter_tau_s: 0.05
    # DEPARTURE: reference shaping through the cable directions (pendulum flatness). The
    # unshaped reference has an error floor of ~ l a / g while accelerating (12 cm at
    # 1.6 m/s^2 with l = 0.8 m), which no feedback on the vehicles can remove. A rotation of
    # the bar is shaped with a uniform bar's inertia (groundstation/core/shaping.py).
    shaping: cable_flatness
    max_dt_s: 0.2
    # DEPARTURE: delay compensation (groundstation/core/predictor.py). The controller acts on the
    # vehicle state predicted `horizon_s` ahead through the commands already sent (model eq. (15)
    # with the adapted parameters, the link latency and the attitude response) and tracks
    # the payload reference previewed by the same time. Eq. (19) stays as published, on the
    # controller's own (predicted) signals: pairing each regressor with the velocity measured
    # later for its prediction target (delayed_adaptation: true) measured no different.
    # horizon_from_latency: the latency, the horizon and the speed of the horizontal loop come
    # from the flight's loop latency (capture -> setpoint acting: mocap latency + mean wait for the
    # control tick + command link + mean jitter), derived once from the pair config's delays and,
    # live, from the measured latency (groundstation/core/latency.py, docs/tuning.md section 8).
    # latency_s and horizon_s below are the reference they are derived from: the paper set-up's
    # loop (mocap 10 ms + frame age at the tick ~4 ms + link 30 ms + mean jitter 5 ms = 49 ms)
    # with the horizon tuned for it (bench/tune_adaptive.py). A loop of latency L at most 0.05 s
    # keeps them (every shipped pair config); a longer one predicts across L, 0.05 / s beyond it,
    # with the horizontal gains (kappa_d and kappa_1 on x, y, the a, b adaptation gains) times
    # s = max(0.05 / L, min_gain_scale) and the c1, c2 gains times s^2: a latency that is 50 %
    # off stays a small part of the loop's time scale. Set horizon_from_latency: false to fly
    # latency_s and horizon_s as they stand.
    # attitude_tau_s: 2 zeta / omega_n of the autopilot's attitude response (0.147 / 0.16 s),
    # for a vehicle whose config does not state its own (vehicles[i].model.attitude_tau_s); the
    # predictor models this lag itself, so it is not part of the latency.
    # attitude_damping_ratio: zeta of that response, for a vehicle whose config does not state
    # its own: the predictor models the second-order response as a delay and a shorter lag over
    # the outer loops' band (0.105 s + 0.042 s for 0.147 s at zeta 0.7), instead of one 0.15 s
    # lag whose gain is 14 % low and phase 5 deg short at 4 rad/s (predictor.py). Measured on
    # the generalization benchmark's tuning seeds 0-15 (docs/tuning.md section 3): payload RMS
    # geometric mean 0.043 -> 0.040 m (Bebop-like pair), p95 0.086 -> 0.076 m, bar yaw p95
    # 4.3 -> 3.8 deg; 0 = the first-order lag alone.
    # velocity_lag_s: half the 50 ms linear-fit window of the velocity estimator.
    delay_compensation:
      enabled: true
      latency_s: 0.05
      horizon_s: 0.1
      attitude_tau_s: 0.15
      attitude_damping_ratio: 0.7
      velocity_lag_s: 0.025
      delayed_adaptation: false
      horizon_from_latency: true
      min_gain_scale: 0.5
      # DEPARTURE: a pair whose attitude response lags more than attitude_reference_tau_s runs
      # the horizontal gains times s = max(reference / tau, min_gain_scale), the bias gains
      # times s^2 (groundstation/core/latency.py): the X500-class pair (0.25 s) at 0.68, every
      # other shipped pair at 1. Measured with the X500 pair on random missions of the
      # generalization benchmark, with the first-order lag model and the reference at the
      # 0.15 s these gains were tuned with (tuning seeds 0-9 + held-out 1000-1011): without it 9
      # crashes in 22, with a 0.2 s reference (s = 0.8) 5, with 0.15 s none; the price was
      # accuracy on aggressive missions (the 4.1 m/s^2 circle 0.06 -> 0.16 m RMS; docs/tuning.md
      # section 6). With the second-order attitude model (2026-12-24), tuning seeds 0-63:
      # 0.17 s has the same 2 crashes as 0.15 s (seeds 56 and 60: 0.5 m cables, vehicle-bar
      # contact) and 8-9 % lower payload RMS, the circle 0.141 -> 0.109 m; 0.19 s added a crash
      # (seed 3, at the set-down).
      attitude_gain_scaling: true
      attitude_reference_tau_s: 0.17
      # DEPARTURE: a vehicle whose attitude response lags more (less) than attitude_tau_s takes
      # its feed-forward acceleration from the shaped reference 0.5 s per second of the
      # difference later (earlier) than the reference it tracks (groundstation/core/
      # controller.py): the X500-class pair 0.03 / 0.05 s later, the 250-class pair 0.03 /
      # 0.025 s earlier, the Bebop-like and PX4 pairs (0.15 s) none. The delay compensation
      # leaves a slower vehicle's feed-forward late, and the kinematic loop's correction of that
      # lag put the X500s 32-44 ms ahead of their reference on the 4.1 m/s^2 circle (0.109 m RMS;
      # with the lead 10-12 ms ahead and 0.042 m). Tuning seeds 0-31, X500 pair: payload RMS
      # geometric mean 0.070 -> 0.065 m, p50 0.078 -> 0.072 m, p95 0.142 -> 0.158 m (two gusty
      # Lissajous missions near the cables' pendulum frequency swing more); 1.0 s/s was worse
      # than 0.5 (docs/tuning.md section 6). 250-class pair, the lead negative: tuning seeds 0-15
      # geometric mean 0.043 -> 0.040 m, p95 0.077 -> 0.069 m; held-out p50 0.043 -> 0.037 m.
      feedforward_lead_per_lag: 0.5
    # DEPARTURE: the cables' reaction in the feed-forward (groundstation/core/shaping.py,
    # cable_feedforward_f). The autopilot's vertical loop carries each vehicle's share of the bar,
    # so the thrust tilted for an acceleration also pushes that share, which the cable hands on
    # only as fast as the bar follows; shaped, the vehicles lead the bar through every change of
    # acceleration. The feed-forward becomes a_v - mu (a_v - a_end), mu = m_s / (m_v + m_s), m_s
    # half the configured bar mass (payload.bar_mass_kg), m_v the vehicle's model.mass_kg, a_end
    # the acceleration of its end of the bar (the ends as point masses). Tuning seeds 0-15
    # (docs/tuning.md section 3, departure 8): payload RMS geometric mean 0.0394 -> 0.0374 m
    # (Bebop-like pair), 0.0357 -> 0.0336 m (PX4 pair); a heavy bar's lemniscate (seed 7) 0.039 ->
    # 0.021 m. Twice the share was worse (0.0401 m).
    cable_feedforward: true
    # DEPARTURE: a disturbance observer (groundstation/core/disturbance.py): the horizontal
    # acceleration the predictor's model misses between two measurements, followed at rate_rad_s
    # and cancelled in the command and in the predictor's model; one estimate for both vehicles
    # (common: the wind is the same on both, and the bar's twist is then not in it). Wind on the
    # vehicles was the largest cause of payload error on the generalization benchmark (no wind:
    # the tuning set's geometric mean 0.039 -> 0.028 m); the bias terms c adapt to a change of it
    # too slowly. 0.5 rad/s stays below the cables' pendulum modes, whose pull it would otherwise
    # cancel too (1-2 rad/s: heavy bars swing, 0.04 -> 0.09 m); per vehicle it fed the twist
    # (paper task 1's bar yaw 0.6 -> 1.1 deg). Its rate is slowed with the loop for a long
    # latency; a pair slowed for its attitude lag flies without it (X500 pair: 2 crashes in 32
    # tuning missions with it, none without). Limit: half the vehicle's acceleration at its tilt
    # limit. Tuning seeds 0-15, with the feed-forward above (docs/tuning.md section 3, departure
    # 9): geometric mean 0.0374 -> 0.0352 m (Bebop-like pair), 0.0336 -> 0.0321 m (PX4 pair).
    disturbance_observer:
      enabled: true
      rate_rad_s: 0.5
      limit_fraction: 0.5
      common: true
    # DEPARTURE: a second feedback on the line's yaw error alpha_F, low-passed (gain_1_s times
    # the error through a first-order lag of tau_s, the error held within limit_rad): gain at a
    # turn's frequencies, little at the bar's twist mode, which bounds kappa_1 of alpha_F
    # (above). Chosen on the generalization benchmark's tuning seeds 0-31 (Bebop-like pair):
    # payload RMS geometric mean 0.0421 -> 0.0411 m, bar yaw p50 1.42 -> 1.23 deg, p95 3.82 ->
    # 3.77 deg; paper tasks the same or better (task 4 bar yaw 1.41 -> 1.06 deg); a spin in
    # place at 89 deg/s 7.5 -> 4.7 deg. A gain of 1 was worse on the tuning set (docs/tuning.md).
    line_yaw_low_band:
      gain_1_s: 0.5
      tau_s: 0.6
      limit_rad: 0.3
    # DEPARTURE: eq. (3) feeds back the position of the vehicles' midpoint, not vehicle 1's
    # (x_F): origin_share 0.5 of rho_F from vehicle 1, where the planned payload hangs. With x_F
    # fed back at 3 /s and alpha_F, rho_F at 1 /s, an error of vehicle 1 alone moves vehicle 2
    # at 2 /s (through x_F, less through alpha_F: eq. (5)), an error of vehicle 2 alone moves
    # only vehicle 2, at 1 /s: the payload's gain is 5 /s or 1 /s depending on which vehicle
    # errs (a turning bar: vehicle 1 lags on its circle, vehicle 2 leads). About the midpoint
    # both see 2 /s on their own error and 1 /s on the other's, and the payload 3 /s. The line's
    # components, eq. (5) and the logged q_tilde are the paper's (kinematic.kinematic_reference).
    # Tuning seeds 0-31, geometric mean of the payload RMS: Bebop-like 0.0410 -> 0.0381 m (p50
    # 0.0433 -> 0.0414; bar yaw p95 3.73 -> 3.99 deg), PX4 0.0356 -> 0.0324 m (bar yaw p95
    # 3.25 -> 2.91 deg); 250-class (0-15) 0.0341 -> 0.0311 m; X500 (0-15) 0.0597 -> 0.0547 m,
    # (16-31) 0.0705 -> 0.0690 m. A share of 0.4 measured the same within 1 %, 0.3 half-way.
    origin_share: 0.5
    # Climb-rate emulation for THRUST (PX4) autopilots (the paper's Bebop has its own):
    # tau_z = a3 / b3 = 0.25 / 1.01 s reproduces the paper's identified z model; the hover
    # thrust integral absorbs the payload weight and its task-5 changes. Gain and bounds are
    # for a hover thrust of 0.5 (reference_limits) and scale with the vehicle's (0.2 per m = 0.4
    # hover thrusts per m; bounds 0.2 and 1.8 hover thrusts, inside the thrust limits).
    thrust:
      tau_z_s: 0.25
      hover_thrust_gain: 0.2
      hover_thrust_min: 0.1
      hover_thrust_max: 0.9
      max_vertical_acc_m_s2: 5.0

  # ---------------------------------------------------------------------------------------
  # PID baseline the paper compares against: same formation + kinematic layers as 'paper', a
  # FIXED compensator with the nominal identified A, B (never adapted, so task 2's
  # misidentification hurts it as the paper says) plus PID on the velocity error v, per axis:
  #   w = A_nom x_ddot_ref + B_nom x_dot + kp v + ki int(v dt) + kd dv/dt   (groundstation/core/pid.py)
  # Gains: bench/tune_pid.py on paper task 1 (87 simulations, docs/tuning.md): a coarse grid
  # (kp_xy x kappa_1 xy x kappa_1 shape, 42 points), a coordinate search over all ten gains, and
  # the 8 best re-flown on two more seeds; best worst-seed task-1 RMS payload error with no
  # crash and the bar's orientation error under 10 deg; then fixed for every task. Since v = e_dot + kappa_1 e on each axis, this is a PID on the position
  # error e with P = kp kappa_1 + ki, I = ki kappa_1, D = kp (+ the a kappa_1 e_dot damping that
  # A_nom x_ddot_ref carries): the search moved the damping from kp to kappa_1 (kp 2.7 -> 0.1,
  # kappa_1 2.5 -> 4). Lower alpha_F / rho_F gains keep the bar's twist mode (~1.3 Hz) damped.
  # Shaping and delay compensation are off, as in the paper's comparison.
  pid:
    name: pid
    reference_limits: {max_tilt_deg: 15.0, max_climb_rate_m_s: 1.0, hover_thrust: 0.5}
    tilt_limit: combined                         # as `adaptive` (a departure from the paper)
    #         x_F  y_F  z_F  alpha beta rho
    kappa_1: [4.0, 4.0, 3.0, 0.75, 0.5, 0.75]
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
      kp: [0.1, 0.1, 3.0]              # [normalized command per m/s]
      ki: [0.8, 0.8, 0.8]              # [per m] on int(v dt), an integral position-offset correction
      kd: [0.1, 0.1, 0.05]             # [per m/s^2] on filtered dv/dt
      integral_limit: [0.3, 0.3, 0.5]  # anti-windup: |ki int v| <= this [normalized command]
      derivative_tau_s: 0.05
