# Example scenario for `--scenario`: still air for 10 s of the mission, then a 1 m/s breeze
# from the west (air moving towards +x) with 0.3 m/s gusts, and a 100 g mass that falls onto
# the bar 10 cm off centre at t = 20 s. Event times are on the mission clock and must fall
# inside the mission it is combined with.

name: gusty-wind
description: Breeze with gusts from t = 10 s, 100 g added off centre at t = 20 s.

events:
  - type: set_wind
    t_s: 10.0
    velocity_m_s: [1.0, 0.0, 0.0]
    gust_std_m_s: 0.3
  - type: add_mass
    t_s: 20.0
    offset_m: 0.10
    mass_kg: 0.100
