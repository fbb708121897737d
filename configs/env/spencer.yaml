# QuarterCarMRSpencer-v0: the realistic setting. A passenger-car corner (preset "passenger":
# tyre lift-off and +-80 mm end stops) with the Spencer et al. (1997) MR damper, 0-2.25 V, its
# current driver (eta = 190 1/s) and random roads (ISO 8608 B-D at 10-30 m/s and obstacles).
vehicle: passenger
damper: spencer
damper_input: relative
road: null
v_max: 2.25
voltage_lag: 190.0
control_dt: 0.01
sim_dt: 0.001
episode_seconds: 10.0
normalized_action: false
observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force]
# the physical signals (the travel, the wheel acceleration and the total contact force besides the
# default info keys) and the lift-off flag: a car whose tyre can lift off
info_keys: [t, z_s, dz_s, z_u, dz_u, ddz_s, ddz_u, travel, dtravel, voltage, road, force, tyre_force, contact_force,
            tyre_lift_off]
reward:
  w_z: 1.0
  z_ref: 0.02
  w_a: 1.0
  a_ref: 1.0
  w_travel: 1.0
  travel_limit: 0.07
  w_voltage: 0.0
road_mixture:
  iso8608:
    weight: 0.7
    class: {choice: [B, C, D]}
    speed: {uniform: [10.0, 30.0]}
    method: filtered_noise
  bump:
    weight: 0.15
    height: {uniform: [0.03, 0.1]}
    length: {uniform: [0.5, 1.0]}
    speed: {uniform: [5.0, 15.0]}
    position: {uniform: [5.0, 60.0]}
    base: {probability: 0.5, class: {choice: [A, B]}, method: filtered_noise}
  pothole:
    weight: 0.1
    height: {uniform: [0.03, 0.08]}
    length: {uniform: [0.5, 1.0]}
    speed: {uniform: [5.0, 15.0]}
    position: {uniform: [5.0, 60.0]}
    base: {probability: 0.5, class: {choice: [A, B]}, method: filtered_noise}
  speed_hump:
    weight: 0.05
    height: {uniform: [0.05, 0.1]}
    length: 3.7
    speed: {uniform: [4.0, 10.0]}
    position: {uniform: [5.0, 40.0]}
