# SAC hyperparameters in the RL Baselines3 Zoo format (keyed by env id), read both by
# `qcar train --algo sac` and by `python -m rl_zoo3.train --algo sac --env QuarterCarMR-v0
# --gym-packages qcar_env --conf-file configs/agents/sac.yaml`.
QuarterCarMR-v0: &sac_default
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    normalized_action: true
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
  <<: *sac_default
