# Gains of the classical semi-active controllers (agents/controllers.py, docs/controllers.md).
# Every key is optional: a missing key keeps the dataclass default shown here; unknown keys are
# errors. `null` for c_sky / gain / kp means "2·zeta·sqrt(k_s·m_s) of the env's vehicle".
# Units SI: N s/m for damping levels, V for voltages, Hz, m, s.
# ref_amplitude / ref_frequency: the reference sine (relative displacement) on which c_min and
# c_max (equivalent damping at 0 V and v_max) are measured for the damping -> voltage map.

skyhook_onoff:          # Karnopp et al. 1974: v_high if dz_s*dz_def >= 0 else v_low
  v_low: 0.0
  v_high: null          # null: the env's v_max
groundhook:             # v_high if -dz_u*dz_def >= 0 else v_low
  v_low: 0.0
  v_high: null
add:                    # Savaresi et al. 2005: v_high if ddz_s*dz_def > 0 else v_low
  v_low: 0.0
  v_high: null
sh_add:                 # Savaresi & Spelta 2007: skyhook below crossover_hz, ADD above
  crossover_hz: 1.5
  v_low: 0.0
  v_high: null
skyhook_continuous:     # Sammier et al. 2003: c = clip(c_sky dz_s/dz_def, c_min, c_max)
  c_sky: null
  zeta_sky: 0.7
  ref_amplitude: 0.02
  ref_frequency: 1.5
hybrid:                 # Goncalves & Ahmadian 2003: F = G [alpha s_sky + (1 - alpha) s_gnd]
  gain: null            # null: 2*zeta*sqrt(k_s m_s)
  alpha: 0.8
  zeta: 0.35
  ref_amplitude: 0.02
  ref_frequency: 1.5
pid:                    # PID on body velocity; force demand -> clipped damping -> volts
  kp: null
  ki: 80000.0           # N/m: a "sky spring" about k_s
  kd: 0.0
  tau_i: 2.0
  i_limit: 0.05
  zeta: 0.7
  ref_amplitude: 0.02
  ref_frequency: 1.5
clipped_optimal:        # Dyke et al. 1996: LQR force f_c; v_high if (f_c - f) f > 0
  q_acc: 1.0
  q_travel: 400.0
  q_tyre: 0.0
  q_vel: 100.0
  r_force: 1.0e-9
  v_low: 0.0
  v_high: null

# Gains per setting (reserved key `settings`, keep it the file's last key): setting name ->
# agent -> gain overrides, merged over the per-agent gains above; selected by a benchmark
# suite's `gains: <setting>` (a row's own `params` still win) or make_agent(name, setting=...).
settings:
  # auto: tuned by `python -m agents.tune` (2026-12-24, 62 s):
  # grid search on suite 'auto', validation seeds [1000, 1001, 1002], 10 s episodes, scenarios
  # iso_B_36kmh, iso_B_72kmh, iso_B_108kmh, iso_C_36kmh, iso_C_72kmh, iso_C_108kmh, iso_D_36kmh, iso_D_72kmh, iso_D_108kmh:
  # min mean a_w / a_w(passive) s.t. mean rms tyre load <= 1.1x passive (every scenario).
  # Comments: mean a_w change vs passive over those scenarios, worst tyre-load ratio.
  # adaptive_pid: tuned by `python -m agents.tune --laws adaptive_pid` (2026-12-24, 20 s), same problem
  auto:
    skyhook_onoff: {v_low: 0.5625, v_high: 2.25}  # a_w -6.9 %, tyre <= 1.10x passive; iso_C_72kmh a_w -7.5 %, tyre 1.10x
    skyhook_continuous: {c_sky: 28517.39475}  # a_w -2.4 %, tyre <= 1.10x passive; iso_C_72kmh a_w -2.8 %, tyre 1.09x
    groundhook: {v_low: 0.59375, v_high: 1.6875}  # a_w -4.9 %, tyre <= 1.10x passive; iso_C_72kmh a_w -5.8 %, tyre 1.09x
    hybrid: {alpha: 0.7, gain: 3659.576157}  # a_w -7.0 %, tyre <= 1.10x passive; iso_C_72kmh a_w -7.7 %, tyre 1.09x
    add: {v_low: 1.34375, v_high: 3.125}  # a_w -6.5 %, tyre <= 1.10x passive; iso_C_72kmh a_w -7.4 %, tyre 1.10x
    sh_add: {crossover_hz: 2.811707, v_low: 0.8125, v_high: 3.25}  # a_w -8.5 %, tyre <= 1.10x passive; iso_C_72kmh a_w -8.6 %, tyre 1.10x
    pid: {kp: 40000.0, ki: 2500.0, kd: 261.505663}  # a_w -3.2 %, tyre <= 1.10x passive; iso_C_72kmh a_w -3.7 %, tyre 1.09x
    adaptive_pid: {gamma: 3.0, sigma: 0.1, kp: 10000.0, ki: 2500.0, kd: 300.0}  # a_w -4.8 %, tyre <= 1.10x passive; iso_C_72kmh a_w -5.4 %, tyre 1.09x
    clipped_optimal: {q_tyre: 1250.0, q_vel: 15.0, q_travel: 948.549482, v_low: 0.625, v_high: 4.8125}  # a_w -9.1 %, tyre <= 1.10x passive; iso_C_72kmh a_w -9.1 %, tyre 1.10x
