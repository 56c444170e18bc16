# An X500-class pair (Holybro X500 V2 and the like: 500 mm frame, 2216-920 KV motors, 10" props,
# 4S, about 2 kg ready to fly) on PX4 in OFFBOARD, taking attitude + collective thrust
# (SET_ATTITUDE_TARGET), carrying a 2 m, 1 kg aluminium bar on 1 m cables (payload-to-vehicles
# ratio 0.25) in a large flight hall.
#
# The identified model follows from the limits and the physics by the calibration formulas of
# sitl/params.py (checked by tests/test_airframes.py against an identification flight of the
# simulated vehicle, sitl.identification):
#   a1 = a2 = 1 / (g max_tilt)              = 1 / (9.81 * 0.6109)  = 0.167
#   b1 = b2 = a1 * drag / mass              = 0.167 * 0.6 / 2.0    = 0.050
#   a3 = tau_z / max_climb (emulated loop)  = 0.25 / 1.5           = 0.167
#   b3 = 1 / max_climb                      = 1 / 1.5              = 0.667
# (an identification flight of the simulated vehicle finds a1 about 6 % higher: the 0.21 s
# attitude lag adds drag / mass * lag, see sitl/identification.py).
#
# Sections:
#   vehicles     what the ground station knows of each vehicle (MAVLink id, identified model)
#   payload      bar and cables as the controller knows them (a mission may override the cable)
#   limits       the room and the motion limits missions are checked against
#   simulation   the simulated truth used by `groundstation sim` (never by a real flight)

name: X500-class pair (PX4, collective-thrust OFFBOARD)
description: Two 2 kg X500-class PX4 vehicles, 35 deg tilt, attitude + collective thrust at 100 Hz, a 2 m / 1 kg bar.

vehicles:
  - name: x500-1             # the paper's x_1: origin of the virtual structure
    sysid: 1
    model:
      autopilot: thrust
      mass_kg: 2.0
      max_tilt_deg: 35.0       # u_theta = u_phi = 1 <-> 35 deg (PX4's MPC_TILTMAX_AIR 45 deg leaves margin)
      max_climb_rate_m_s: 1.5  # u_z = 1 <-> 1.5 m/s of the emulated climb-rate loop
      identified_a: [0.167, 0.167, 0.167]
      identified_b: [0.050, 0.050, 0.667]
      hover_thrust: 0.45       # initial estimate (0.39 alone, 0.49 with half the bar), adapted in flight
      yaw_deg: 0.0
      attitude_tau_s: 0.21     # roll/pitch lag 2 zeta / omega_n (omega_n 7 rad/s, zeta 0.75)
      attitude_damping_ratio: 0.75 # its damping ratio: the predictor models a second-order response
  - name: x500-2
    sysid: 2
    model:
      autopilot: thrust
      mass_kg: 2.0
      max_tilt_deg: 35.0
      max_climb_rate_m_s: 1.5
      identified_a: [0.167, 0.167, 0.167]
      identified_b: [0.050, 0.050, 0.667]
      hover_thrust: 0.45
      yaw_deg: 0.0
      attitude_tau_s: 0.25     # a slower tune (omega_n 6.5 rad/s, zeta 0.8)
      attitude_damping_ratio: 0.8

payload:
  bar_length_m: 2.0            # = rho_des, the distance between the vehicles (10" props: ~0.75 m clear)
  cable_length_m: 1.0
  bar_mass_kg: 1.0   # known to the controller: half hangs from each vehicle (cable_feedforward)

limits:                        # a 10 x 10 x 5 m flight hall
  max_acc_m_s2: 5.0            # tan(35 deg) g = 6.9 m/s^2 at the tilt limit
  max_speed_m_s: 3.5
  ceiling_z_m: 5.0
  room_x_m: [-5.0, 5.0]
  room_y_m: [-5.0, 5.0]
  wall_margin_m: 0.5

control_rate_hz: 100.0         # PX4 OFFBOARD over a wired or 5 GHz link

estimator:                     # vehicle velocity from mocap positions
  method: linear_fit
  window_s: 0.05

flight_plan:
  takeoff_s: 5.0               # 1 m cables: a longer climb until taut
  settle_s: 1.0
  lift_s: 5.0
  hold_s: 2.0
  setdown_s: 5.0
  land_s: 5.0
  bar_rest_height_m: 0.012     # the bar's radius

simulation:
  command_latency_s: 0.01      # ground station -> PX4 over MAVLink (UDP), each setpoint
  command_jitter_s: 0.005
  mocap: {rate_hz: 120.0, latency_s: 0.01, pos_noise_m: 0.0005, att_noise_rad: 0.002}
  physics:
    physics_rate_hz: 1000.0
    vehicles:
      - attitude_natural_frequency_rad_s: 7.0   # 2 zeta / omega_n = 0.21 s
        attitude_damping_ratio: 0.75
        max_thrust_n: 50.0                      # 4 x 1.27 kgf: hover 0.39 alone
        thrust_scale: 1.0
        thrust_time_constant_s: 0.05            # 10" props spin up slower
        drag_coefficients_n_s_m: [0.6, 0.6, 0.4]
        collision_radius_m: 0.35                # frame + props
      - attitude_natural_frequency_rad_s: 6.5   # 0.25 s
        attitude_damping_ratio: 0.8
        max_thrust_n: 50.0
        thrust_scale: 0.97
        thrust_time_constant_s: 0.05
        drag_coefficients_n_s_m: [0.62, 0.62, 0.42]
        collision_radius_m: 0.35
    bar: {radius_m: 0.012}     # a 25 mm tube; length and mass: payload above
    cables: {stiffness_n_m: 4000.0, damping_n_s_m: 2.0, max_tension_n: 150.0}   # length: payload above; a cord rated for 3 x one vehicle's thrust
