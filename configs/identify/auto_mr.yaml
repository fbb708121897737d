# auto_mr: a vehicle-scale MR damper for the passenger-car corner (vehicle preset "passenger":
# m_s 400 kg, k_s 20 kN/m, replacing its 1500 N s/m passive damper), identified in the paper's
# Bouc-Wen form (eqs. (9)-(11), n = 2, beta = 0, 0-5 V) from the target characteristic below.
#
#   qcar identify --config configs/identify/auto_mr.yaml       # -> results/identify/auto_mr/
#
# The fitted values are the "auto_mr" entry of qcar_env/dampers/presets.py (rounded to 4
# significant digits); docs/identification.md explains the choices and shows the report.
name: auto_mr
description: vehicle-scale MR damper (Bouc-Wen form) fitted to a Bingham-plastic target
model: bouc_wen
# the fixed values are design choices, not fitted: a = 1 (A, gamma and alpha act only through
# A/gamma-scaled products, so one is fixed), n = 2 and beta = 0 (the project's form), k0 = 0 and
# f0 = 0 (the target has no gas spring and no offset), and gamma = 4e4 1/m^2 (y_ss = 5 mm): the
# stiffness bound of RK4 at the env's 1 ms step, 2 gamma y_ss x 2 m/s x 1 ms = 0.80 < 1. Freed, gamma
# runs to whatever upper bound it is given (the target switches sharper than this form can).
start: {gamma: 40000.0, beta: 0.0, a: 1.0, n: 2.0, k0: 0.0, c0a: 250.0, c0b: 250.0, alpha_a: 5000.0,
        alpha_b: 23000.0, f0: 0.0}
free: [c0a, c0b, alpha_a, alpha_b]
bounds: {c0a: [10.0, 5000.0], c0b: [1.0, 5000.0], alpha_a: [10.0, 1.0e+6], alpha_b: [10.0, 1.0e+6]}
starts: 6
seed: 0
spread: 10.0
weights: relative          # every record counts alike (the 0 V records as much as the 5 V ones)
discard: 0.6667            # s: the first cycle (the model starts from y = 0)
# the target: F = c(u) v + F_y(u) tanh(v / v0), c and F_y affine in u between 0 V and u_max
target:
  law: bingham_plastic
  c_0v: 250.0              # N s/m at 0 V
  c_max: 1500.0            # N s/m at 5 V (the passive damper's coefficient)
  fy_0v: 25.0              # N: field-off yield (seal friction + residual MR yield)
  fy_max: 600.0            # N at 5 V
  v0: 0.02                 # m/s
  u_max: 5.0
records:                   # synthetic test-rig records: every stroke at every voltage, noise-free
  voltages: [0.0, 1.25, 2.5, 3.75, 5.0]
  strokes:                 # sine strokes, piston-speed amplitude V = 2 pi f X
    - {frequency: 1.5, velocity: 0.1}
    - {frequency: 1.5, velocity: 0.2}
    - {frequency: 1.5, velocity: 0.3}
    - {frequency: 1.5, velocity: 0.5}
    - {frequency: 1.5, velocity: 1.0}
  cycles: 2
  dt: 0.001
  noise: 0.0
checks:                    # the design table of the report: c_eq and peak force, target vs fit
  frequency: 1.5
  velocities: [0.05, 0.1, 0.2, 0.3, 0.5, 1.0]
  voltages: [0.0, 5.0]
out: results/identify/auto_mr
