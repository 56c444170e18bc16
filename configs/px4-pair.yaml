# A PX4-class pair: each autopilot runs PX4 in OFFBOARD and takes SET_ATTITUDE_TARGET with a
# collective thrust (no climb-rate input). The ground station emulates the Bebop's climb-rate loop
# and adapts a hover-thrust estimate (payload weight) so that the paper's model still applies.
# The airframes are the same small quadrotors as in the paper's setup, so the identified A, B and
# the physics are those of bebop2-pair.yaml.
#
# Sections:
#   vehicles     what the ground station knows of each vehicle (MAVLink id, identified model)
#   payload      bar and cables as the controller knows them (a mission may override the cable)
#   simulation   the simulated truth used by `groundstation sim` (never by a real flight)

name: PX4-class pair (collective-thrust OFFBOARD)
description: Two PX4-class vehicles taking attitude + collective thrust (SET_ATTITUDE_TARGET), 100 Hz control, mocap.

vehicles:
  - name: uav1               # the paper's x_1: origin of the virtual structure
    sysid: 1
    model:
      autopilot: thrust
      mass_kg: 0.5
      max_tilt_deg: 15.0       # u_theta = u_phi = 1 <-> 15 deg (paper Section V)
      max_climb_rate_m_s: 1.0  # u_z = 1 <-> 1 m/s of the emulated climb-rate loop
      identified_a: [0.39, 0.40, 0.25]   # paper Section VI, one vehicle without payload
      identified_b: [0.21, 0.20, 1.01]
      hover_thrust: 0.5        # initial hover-thrust estimate, adapted in flight
      yaw_deg: 0.0             # commanded heading (the paper leaves yaw free)
      attitude_tau_s: 0.15     # roll/pitch lag 2 zeta / omega_n (simulated: 0.147 s and 0.16 s)
      attitude_damping_ratio: 0.7  # its damping ratio: the predictor models a second-order response
  - name: uav2
    sysid: 2
    model:
      autopilot: thrust
      mass_kg: 0.5
      max_tilt_deg: 15.0
      max_climb_rate_m_s: 1.0
      identified_a: [0.39, 0.40, 0.25]
      identified_b: [0.21, 0.20, 1.01]
      hover_thrust: 0.5
      yaw_deg: 0.0
      attitude_tau_s: 0.15
      attitude_damping_ratio: 0.7

payload:
  bar_length_m: 1.45           # = rho_des, the distance between the vehicles
  cable_length_m: 0.8          # l of eq. (2); task 5 overrides it with 1.15
  bar_mass_kg: 0.155   # known to the controller: half hangs from each vehicle (cable_feedforward)

control_rate_hz: 100.0         # PX4 OFFBOARD over a wired or 5 GHz link

estimator:                     # vehicle velocity from mocap positions
  method: linear_fit
  window_s: 0.05

flight_plan:                   # around every mission (see groundstation/flightplan.py)
  takeoff_s: 4.0
  settle_s: 1.0
  lift_s: 4.0
  hold_s: 2.0
  setdown_s: 4.0
  land_s: 4.0

simulation:
  command_latency_s: 0.01      # ground station -> PX4 over MAVLink (UDP), each setpoint
  command_jitter_s: 0.005      # extra uniform delay in [0, 5 ms], order kept
  mocap: {rate_hz: 120.0, latency_s: 0.01, pos_noise_m: 0.0005, att_noise_rad: 0.002}
  # What only the simulator needs. The vehicles' mass, autopilot kind, tilt and climb-rate
  # limits come from vehicles[i].model, the bar and cables from payload (stating them here again is
  # an error): the simulated truth is what the ground station believes, unless a scenario's
  # model_error or truth entry says otherwise.
  physics:
    physics_rate_hz: 1000.0
    vehicles:
      # Small differences between the two airframes, as real ones have.
      - attitude_natural_frequency_rad_s: 9.5   # ~0.15 s effective attitude lag
        attitude_damping_ratio: 0.7
        max_thrust_n: 11.0
        thrust_scale: 1.0
        drag_coefficients_n_s_m: [0.27, 0.255, 0.10]
        climb_rate_time_constant_s: 0.25
      - attitude_natural_frequency_rad_s: 9.0
        attitude_damping_ratio: 0.72
        max_thrust_n: 11.0
        thrust_scale: 0.97
        drag_coefficients_n_s_m: [0.28, 0.265, 0.105]
        climb_rate_time_constant_s: 0.25
    bar: {radius_m: 0.006}   # length and mass: payload above
    cables: {stiffness_n_m: 2000.0, damping_n_s_m: 1.0}   # length: payload above
