# The Spencer et al. (1997) MR damper's loops (their test: 2.5 Hz sine, +-15 mm; here 0, 1 and
# 2.25 V, noise-free from the project's `spencer` model) fitted with the Bouc-Wen form of the
# paper (eqs. (9)-(11), n = 2, beta = 0, a = 1, f0 = 0; the default free set).
#
#   qcar identify --config configs/identify/spencer_bouc_wen.yaml   # -> results/identify/spencer_bouc_wen/
#
# docs/identification.md shows the report: the form cannot follow the Spencer damper's
# velocity-locked "roll-off" near the reversals, so gamma runs towards an immediate switch.
name: spencer_bouc_wen
description: the Spencer et al. 1997 damper (0 / 1 / 2.25 V, 2.5 Hz, +-15 mm) in the Bouc-Wen form
model: bouc_wen
start: {gamma: 3.0e+5, beta: 0.0, a: 1.0, n: 2.0, k0: 500.0, c0a: 2000.0, c0b: 500.0, alpha_a: 5.0e+4,
        alpha_b: 1.5e+5, f0: 0.0}
free: [gamma, k0, c0a, c0b, alpha_a, alpha_b]
# gamma up to 1e10 1/m^2 (y_ss/A = 10 um): RK4 with 40 sub-steps of 25 us is stable up to
# 2.78 / (2 sqrt(gamma) 25 us) = 0.56 m/s, above the loops' 0.236 m/s
bounds: {gamma: [1.0, 1.0e+10]}
substeps: 40
starts: 4
seed: 0
discard: 0.4               # s: the first cycle
target:
  damper: spencer
records:
  voltages: [0.0, 1.0, 2.25]
  strokes:
    - {frequency: 2.5, amplitude: 0.015}
  cycles: 3
  dt: 0.001
  substeps: 20             # RK4 sub-steps of the synthesis
out: results/identify/spencer_bouc_wen
