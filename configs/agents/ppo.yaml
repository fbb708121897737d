# PPO hyperparameters in the RL Baselines3 Zoo format (keyed by env id), read both by
# `qcar train --algo ppo` and by `python -m rl_zoo3.train --algo ppo --env QuarterCarMR-v0
# --gym-packages qcar_env --conf-file configs/agents/ppo.yaml`.
QuarterCarMR-v0: &ppo_default
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    normalized_action: true
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

QuarterCarMRSpencer-v0:
  <<: *ppo_default
