# The paper's comparison (Eshkabilov, section 4, Figures 10-19): the passive suspension of eq. (1)
# against the four MR models (Tables 2-5) at the fixed 5 V the paper uses, on its five
# excitations, plus the classical controllers on the default Bouc-Wen damper (0..5 V).
# Rows `fixed_5v@<model>`: agent fixed_5v, damper <model> (the `damper` column).
# Wiring: the physical relative one (damper driven by z_s - z_u). The paper's Simulink wiring
# (sprung-mass input) is `damper_input: sprung`: copy this file and change it (qcar reproduce
# covers the paper's figures with that wiring).
name: paper
description: >
  The paper's excitations (uniform random noise, 75 mm step, 75 mm sines at 2.1 and 20.8 Hz,
  20.8 Hz sine plus Gaussian noise) on its quarter car (Table 1): passive vs. Bingham, Dahl, LuGre
  and Bouc-Wen at 5 V (the paper's comparison), and the classical controllers on Bouc-Wen.
env:
  vehicle: eshkabilov
  damper: bouc_wen
  damper_input: relative
  episode_seconds: 20.0
  control_dt: 0.01
  sim_dt: 0.001
seeds: 5
first_seed: 0
skip: 0.0
scenarios:
  paper_noise: paper_noise
  paper_step: paper_step
  paper_sine_2.1: paper_sine_2.1
  paper_sine_20.8: paper_sine_20.8
  paper_sine_noise: paper_sine_noise
agents:
  - passive
  - fixed_5v@bingham
  - fixed_5v@dahl
  - fixed_5v@lugre
  - fixed_5v@bouc_wen
  - fixed_0v
  - skyhook_onoff
  - skyhook_continuous
  - groundhook
  - hybrid
  - add
  - sh_add
  - pid
  - clipped_optimal
  # the clairvoyant optimum on the Bouc-Wen damper (the headroom column); from a constant 0 V,
  # 10 s of L-BFGS-B per episode (~5 of this suite's ~6 min)
  - {agent: oracle, params: {starts: [zero], time_limit: 10.0, tyre_factor: 1.1}}
hysteresis: {amplitude: 0.02, frequency: 2.1}
