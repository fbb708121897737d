# QuarterCarMRAuto-v0: the setting for semi-active control research. A passenger-car corner
# (preset "passenger": 400/50 kg, 20/250 kN/m, tyre lift-off, +-80 mm end stops; its passive
# reference is the preset's 1500 N s/m damper) with a vehicle-scale MR damper sized for it
# (preset "auto_mr": the paper's Bouc-Wen form, 0.35-0.38 kN s/m equivalent damping at 0 V and
# 3.5-4.4 kN s/m at 5 V over 0.1-0.3 m/s piston speeds; docs/identification.md), its current driver (a first-order lag of
# time constant 15 ms: Koo, Goncalves & Ahmadian 2003 measured 15.4 ms switching on and 13.9 ms
# off on a vehicle MR damper) and random ISO 8608 roads and obstacles. The reward is the
# benchmark's comfort measure: the ISO 2631-1 W_k-weighted body acceleration, plus tyre-load
# and travel terms.
vehicle: passenger
damper: auto_mr
damper_input: relative
road: null
v_max: 5.0
voltage_lag: 66.7            # 1/s: tau = 15 ms
control_dt: 0.01
sim_dt: 0.001
episode_seconds: 10.0
normalized_action: false
observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force]
info_keys: [t, z_s, dz_s, z_u, dz_u, ddz_s, ddz_u, travel, dtravel, voltage, road, force, tyre_force, contact_force,
            a_w, a_w_rms, tyre_load_rms, tyre_lift_off]
reward:
  w_z: 0.0
  z_ref: 0.02
  w_a: 0.0
  a_ref: 1.0                 # m/s^2: r = -(a_w/a_ref)^2 - ...
  w_aw: 1.0
  w_tyre: 0.25
  tyre_ref: 0.25             # dynamic tyre load ratio F_t / ((m_s + m_u) g)
  w_travel: 1.0
  travel_limit: 0.07         # m (end stops at 0.08 m)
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
    weight: 0.15
    height: {uniform: [0.03, 0.08]}
    length: {uniform: [0.5, 1.0]}
    speed: {uniform: [5.0, 15.0]}
    position: {uniform: [5.0, 60.0]}
    base: {probability: 0.5, class: {choice: [A, B]}, method: filtered_noise}
