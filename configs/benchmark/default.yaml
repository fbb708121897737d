# The quick benchmark: what `qcar benchmark` with no arguments runs (well under 2 minutes on
# 2 cores, numba warm-up included). Every classical controller on the project's default env
# (the paper's quarter car, Bouc-Wen MR damper, relative wiring), against the passive suspension.
name: default
description: >
  Quick check: all classical semi-active controllers and the pretrained PPO and SAC agents on the
  default env (Eshkabilov quarter car,
  Bouc-Wen MR damper at 0..5 V, no current-driver lag) on four roads, 3 seeds.
env:
  vehicle: eshkabilov
  damper: bouc_wen
  damper_input: relative
  episode_seconds: 10.0
  control_dt: 0.01
  sim_dt: 0.001
seeds: 3
first_seed: 0
skip: 0.0
scenarios:
  paper_step: paper_step            # 75 mm step at 1 s (settling time from t0)
  paper_noise: paper_noise          # the paper's uniform random road, 75 mm peak-to-peak
  iso_C: {road: iso_C, skip: 1.0}   # ISO 8608 class C at 20 m/s
  bump: bump                        # 80 mm haversine bump at 10 m/s, hit at 1 s
agents: [passive, fixed_0v, fixed_5v, skyhook_onoff, skyhook_continuous, groundhook, hybrid, add, sh_add, pid,
         clipped_optimal, ppo, sac]
hysteresis: {amplitude: 0.02, frequency: 1.5}
