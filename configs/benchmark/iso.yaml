# ISO 8608 random roads (classes B-D, three speeds) and discrete obstacles: every classical
# controller on the default env (the paper's quarter car, Bouc-Wen MR damper 0..5 V), and the
# realistic setting of QuarterCarMRSpencer-v0 (scenarios "car_*": passenger car, Spencer damper
# 0..2.25 V with its 190 1/s current driver, tyre lift-off and end stops).
name: iso
description: >
  ISO 8608 classes B, C and D (filtered white noise, mean Gd(n0) of the class) at 36, 72 and
  108 km/h, a haversine bump, a pothole and a speed hump, on the default env (Eshkabilov quarter
  car, Bouc-Wen damper, relative wiring, no current-driver lag). Random roads skip the first
  second of the metrics.
env:
  vehicle: eshkabilov
  damper: bouc_wen
  damper_input: relative
  episode_seconds: 10.0
  control_dt: 0.01
  sim_dt: 0.001
seeds: 10
first_seed: 0
skip: 0.0
scenarios:
  iso_B_36kmh:  {road: {kind: iso8608, class: B, speed: 10.0}, skip: 1.0}
  iso_B_72kmh:  {road: {kind: iso8608, class: B, speed: 20.0}, skip: 1.0}
  iso_B_108kmh: {road: {kind: iso8608, class: B, speed: 30.0}, skip: 1.0}
  iso_C_36kmh:  {road: {kind: iso8608, class: C, speed: 10.0}, skip: 1.0}
  iso_C_72kmh:  {road: {kind: iso8608, class: C, speed: 20.0}, skip: 1.0}
  iso_C_108kmh: {road: {kind: iso8608, class: C, speed: 30.0}, skip: 1.0}
  iso_D_36kmh:  {road: {kind: iso8608, class: D, speed: 10.0}, skip: 1.0}
  iso_D_72kmh:  {road: {kind: iso8608, class: D, speed: 20.0}, skip: 1.0}
  iso_D_108kmh: {road: {kind: iso8608, class: D, speed: 30.0}, skip: 1.0}
  bump_on_B:    {road: {kind: bump, height: 0.08, length: 0.6, speed: 10.0, position: 10.0,
                        base: {kind: iso8608, class: B}}}
  pothole:      {road: {kind: pothole, height: 0.06, length: 0.6, speed: 10.0, position: 10.0}}
  speed_hump:   {road: {kind: speed_hump, height: 0.08, length: 3.7, speed: 8.0, position: 8.0}}
  car_iso_B_72kmh: {road: {kind: iso8608, class: B, speed: 20.0}, skip: 1.0, env: &car
                      {vehicle: passenger, damper: spencer, v_max: 2.25, voltage_lag: 190.0}}
  car_iso_C_72kmh: {road: {kind: iso8608, class: C, speed: 20.0}, skip: 1.0, env: *car}
  car_iso_D_36kmh: {road: {kind: iso8608, class: D, speed: 10.0}, skip: 1.0, env: *car}
  car_bump:        {road: {kind: bump, height: 0.08, length: 0.6, speed: 10.0, position: 10.0}, env: *car}
agents: [passive, fixed_0v, fixed_max, skyhook_onoff, skyhook_continuous, groundhook, hybrid, add, sh_add, pid,
         clipped_optimal, ppo, sac,
         # the clairvoyant optimum (the headroom column), from a constant 0 V, 5 s of L-BFGS-B per
         # episode: ~15 of this suite's ~16 min
         {agent: oracle, params: {starts: [zero], time_limit: 5.0, tyre_factor: 1.1}}]
hysteresis: {amplitude: 0.02, frequency: 1.5}
