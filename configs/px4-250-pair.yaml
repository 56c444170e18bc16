# A 250-class pair (250 mm frame, 2306-2450 KV motors, 5" props, 4S, about 0.7 kg with battery
# and companion-free flight controller) on PX4 in OFFBOARD, taking attitude + collective thrust
# (SET_ATTITUDE_TARGET), carrying a 1.2 m, 250 g carbon tube on 0.7 m cables (payload-to-
# vehicles ratio 0.18).
#
# The identified model follows from the limits and the physics by the calibration formulas of
# sitl/params.py (checked by tests/test_airframes.py against an identification flight of the
# simulated vehicle, sitl.identification):
#   a1 = a2 = 1 / (g max_tilt)              = 1 / (9.81 * 0.6109)  = 0.167
#   b1 = b2 = a1 * drag / mass              = 0.167 * 0.2 / 0.7    = 0.048
#   a3 = tau_z / max_climb (emulated loop)  = 0.25 / 1.5           = 0.167
#   b3 = 1 / max_climb                      = 1 / 1.5              = 0.667
#
# Sections:
#   vehicles     what the ground station knows of each vehicle (MAVLink id, identified model)
#   payload      bar and cables as the controller knows them (a mission may override the cable)
#   limits       the room and the motion limits missions are checked against
#   simulation   the simulated truth used by `groundstation sim` (never by a real flight)

name: 250-class pair (PX4, collective-thrust OFFBOARD)
description: Two 0.7 kg 250-class PX4 vehicles, 35 deg tilt, fast attitude loop, attitude + collective thrust at 100 Hz, a 1.2 m / 250 g bar.

vehicles:
  - name: quad250-1          # the paper's x_1: origin of the virtual structure
    sysid: 1
    model:
      autopilot: thrust
      mass_kg: 0.7
      max_tilt_deg: 35.0       # u_theta = u_phi = 1 <-> 35 deg
      max_climb_rate_m_s: 1.5  # u_z = 1 <-> 1.5 m/s of the emulated climb-rate loop
      identified_a: [0.167, 0.167, 0.167]
      identified_b: [0.048, 0.048, 0.667]
      hover_thrust: 0.3        # initial estimate (0.27 alone, 0.32 with half the bar), adapted in flight
      yaw_deg: 0.0
      attitude_tau_s: 0.09     # roll/pitch lag 2 zeta / omega_n (omega_n 15 rad/s, zeta 0.7)
      attitude_damping_ratio: 0.7  # its damping ratio: the predictor models a second-order response
  - name: quad250-2
    sysid: 2
    model:
      autopilot: thrust
      mass_kg: 0.7
      max_tilt_deg: 35.0
      max_climb_rate_m_s: 1.5
      identified_a: [0.167, 0.167, 0.167]
      identified_b: [0.048, 0.048, 0.667]
      hover_thrust: 0.3
      yaw_deg: 0.0
      attitude_tau_s: 0.10     # omega_n 14 rad/s, zeta 0.72
      attitude_damping_ratio: 0.72

payload:
  bar_length_m: 1.2            # = rho_des, the distance between the vehicles
  cable_length_m: 0.7
  bar_mass_kg: 0.25   # known to the controller: half hangs from each vehicle (cable_feedforward)

limits:                        # the default 6 x 6 x 3 m room
  max_acc_m_s2: 4.0
  max_speed_m_s: 2.5

control_rate_hz: 100.0

estimator:
  method: linear_fit
  window_s: 0.05

flight_plan:
  takeoff_s: 4.0
  settle_s: 1.0
  lift_s: 4.0
  hold_s: 2.0
  setdown_s: 4.0
  land_s: 4.0
  bar_rest_height_m: 0.008     # the bar's radius

simulation:
  command_latency_s: 0.01
  command_jitter_s: 0.005
  mocap: {rate_hz: 120.0, latency_s: 0.01, pos_noise_m: 0.0005, att_noise_rad: 0.002}
  physics:
    physics_rate_hz: 1000.0
    vehicles:
      - attitude_natural_frequency_rad_s: 15.0  # 2 zeta / omega_n = 0.093 s
        attitude_damping_ratio: 0.7
        max_thrust_n: 25.0                      # 4 x 0.64 kgf: hover 0.27 alone
        thrust_scale: 1.0
        thrust_time_constant_s: 0.02
        drag_coefficients_n_s_m: [0.2, 0.2, 0.12]
        collision_radius_m: 0.18
      - attitude_natural_frequency_rad_s: 14.0  # 0.103 s
        attitude_damping_ratio: 0.72
        max_thrust_n: 25.0
        thrust_scale: 0.97
        thrust_time_constant_s: 0.02
        drag_coefficients_n_s_m: [0.21, 0.21, 0.125]
        collision_radius_m: 0.18
    bar: {radius_m: 0.008}     # a 16 mm carbon tube; length and mass: payload above
    cables: {stiffness_n_m: 2000.0, damping_n_s_m: 1.0}   # length: payload above
