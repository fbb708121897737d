# Default arguments of QuarterCarMR-v0 (every key is optional; unknown keys are errors).
# Units: SI (m, s, V, N).
vehicle: eshkabilov          # preset name, or a mapping {preset: ..., m_s: ...}
damper: bouc_wen             # passive | bingham | dahl | lugre | bouc_wen | spencer, or {model: ..., <param>: ...}
damper_input: relative       # relative (z_s - z_u, physical) | sprung (the paper's Simulink wiring)
road: null                   # null: draw from road_mixture every reset; or a scenario name / road spec
v_max: null                  # V; null = the damper's rated maximum (5 V for the paper's models, 2.25 V for spencer)
voltage_lag: null            # 1/s; null = no current-driver lag
control_dt: 0.01             # s
sim_dt: 0.001                # s
episode_seconds: 10.0        # s
normalized_action: false
observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage]
obs_noise: {}                # signal -> Gaussian std in the signal's unit
# info_keys: the signals in the step info; left out (or "default"): z_s, dz_s, z_u, dz_u, ddz_s,
# voltage, road, force, tyre_force, t (config.DEFAULT_INFO_KEYS), and tyre_lift_off for a vehicle
# with tyre lift-off;
# all: every signal (the energy integrals e_road, e_visc, e_mr are computed only when reported);
# []: none (the fastest steps)
reward:
  w_z: 1.0
  z_ref: 0.02                # m
  w_a: 1.0
  a_ref: 1.0                 # m/s^2
  w_travel: 0.0
  travel_limit: 0.1          # m
  w_voltage: 0.0
randomize: {}                # e.g. {vehicle: {m_s: {uniform: [0.8, 1.2]}}, damper: {alpha_b: {uniform: [0.9, 1.1]}}} (scale factors)
# Per-episode road randomisation: weights over kinds, and ranges for their parameters.
road_mixture:
  iso8608:
    weight: 0.45
    class: {choice: [B, C, D]}
    speed: {uniform: [10.0, 30.0]}
    method: filtered_noise
  sine:
    weight: 0.1
    amplitude: {log_uniform: [0.002, 0.03]}
    frequency: {log_uniform: [0.5, 20.8]}
  step:
    weight: 0.05
    height: {uniform: [0.02, 0.075]}
    t0: {uniform: [0.5, 3.0]}
    rise_time: 0.01
  white_noise:
    weight: 0.05
    amplitude: {uniform: [0.01, 0.075]}
    sample_time: 0.02
  sine_noise:
    weight: 0.05
    amplitude: {log_uniform: [0.002, 0.02]}
    frequency: {log_uniform: [0.5, 20.8]}
    noise_std: {uniform: [0.002, 0.0125]}
    sample_time: 0.02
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
