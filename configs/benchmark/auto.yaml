# The headroom benchmark on QuarterCarMRAuto-v0 (configs/env/auto.yaml): a passenger-car corner
# with the vehicle-scale MR damper auto_mr and its 15 ms current driver. Every classical law with
# the gains tuned for this car (controllers.yaml `settings: auto:`, `python -m agents.tune`),
# the same laws on the ideal variable damper, the best passive damper (tuned on the validation
# seeds) and the clairvoyant optimum (the `headroom` column measures each row against it).
# The oracle row dominates the run time (~40 s per seed and scenario on 2 cores: ~25 min; the
# mpc_preview row ~30 s per scenario);
# `qcar benchmark --suite auto --agents passive,passive_best,skyhook_onoff --seeds 1` is quick.
name: auto
description: >
  Passenger-car corner (400/50 kg, tyre lift-off, end stops) with the vehicle-scale MR damper
  auto_mr (0..5 V, 15 ms current driver), ISO 8608 classes B, C and D at 36, 72 and 108 km/h and
  two obstacles, W_k-weighted comfort over the whole 10 s record. Rows: the passive suspension
  (c_s = 1500 N s/m), the best constant damper on the validation seeds, constant voltages, the
  classical laws with the `auto` gains on auto_mr and on the ideal variable damper
  (300..4000 N s/m), the shipped PPO and SAC agents without and with road preview,
  receding-horizon control over the preview (mpc_preview) and the clairvoyant oracle (tyre load
  within 1.1x passive).
env:
  config: auto
seeds: 3
first_seed: 0
validation_seeds: {first: 1000, count: 3}
skip: 0.0
gains: auto
scenarios:
  iso_B_36kmh:  {kind: iso8608, class: B, speed: 10.0}
  iso_B_72kmh:  {kind: iso8608, class: B, speed: 20.0}
  iso_B_108kmh: {kind: iso8608, class: B, speed: 30.0}
  iso_C_36kmh:  {kind: iso8608, class: C, speed: 10.0}
  iso_C_72kmh:  {kind: iso8608, class: C, speed: 20.0}
  iso_C_108kmh: {kind: iso8608, class: C, speed: 30.0}
  iso_D_36kmh:  {kind: iso8608, class: D, speed: 10.0}
  iso_D_72kmh:  {kind: iso8608, class: D, speed: 20.0}
  iso_D_108kmh: {kind: iso8608, class: D, speed: 30.0}
  bump: bump                # 80 mm haversine bump at 10 m/s, hit at 1 s
  pothole: pothole          # pothole at 10 m/s
agents:
  - passive
  - passive_best
  - fixed_0v
  - fixed_5v
  - skyhook_onoff
  - skyhook_continuous
  - groundhook
  - hybrid
  - add
  - sh_add
  - pid
  - adaptive_pid
  - clipped_optimal
  # learned control (agents/pretrained/<algo>/<env id>/, residual policies on clipped_optimal):
  # without preview, and with the 0.05-0.5 s road preview of QuarterCarMRAutoPreview-v0
  - ppo
  - sac
  - {agent: ppo, label: ppo_preview, params: {env: QuarterCarMRAutoPreview-v0}}
  - {agent: sac, label: sac_preview, params: {env: QuarterCarMRAutoPreview-v0}}
  # receding-horizon control over the same 0.5 s preview on the plant's own model
  - mpc_preview
  - {agent: oracle, params: {starts: [mid, skyhook], maxiter: 400, time_limit: 20.0, tyre_factor: 1.1}}
  - skyhook_onoff@variable
  - skyhook_continuous@variable
  - groundhook@variable
  - hybrid@variable
  - add@variable
  - sh_add@variable
  - pid@variable
  - adaptive_pid@variable
  - clipped_optimal@variable
  # the clairvoyant bound of the ideal damper too (doubles the run time; headroom of the
  # @variable rows is then measured against it):
  # - {agent: oracle, damper: variable, params: {starts: [mid, skyhook], time_limit: 20.0}}
hysteresis: {amplitude: 0.02, frequency: 1.5}
