# SAC hyperparameters in the RL Baselines3 Zoo format (keyed by env id), read by `qcar train
# --algo sac [--env ID]` and by the RL Zoo; the env ids and configs as in ppo.yaml:
#   python -m rl_zoo3.train --algo sac --env QuarterCarMRRL-v0 --gym-packages qcar_env \
#       --conf-file configs/agents/sac.yaml [--eval-freq N] [-optimize ...]
QuarterCarMRRL-v0: &sac_iso
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 4
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128])"

QuarterCarMR-v0:
  <<: *sac_iso
  env_kwargs: {config: rl}

QuarterCarMRSpencerRL-v0: &sac_spencer
  n_envs: 4
  n_timesteps: !!float 1.5e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 4
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128])"

QuarterCarMRSpencer-v0:
  <<: *sac_spencer
  env_kwargs: {config: spencer_rl}

# the control-research setting (configs/env/auto.yaml, its own reward); a residual policy on
# clipped_optimal as in ppo.yaml (qcar-train only: `qcar train --algo sac --env QuarterCarMRAuto-v0`)
QuarterCarMRAuto-v0: &sac_auto
  n_envs: 8
  n_timesteps: !!float 1.5e5
  policy: MlpPolicy
  residual: {base: clipped_optimal, setting: auto, scale: 0.5}
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    normalized_action: true
    observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force, damper_state_0, a_w, road]
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.97
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[256, 256])"

# the same with the road preview (configs/env/auto_preview.yaml)
QuarterCarMRAutoPreview-v0: *sac_auto
