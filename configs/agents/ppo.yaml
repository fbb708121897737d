# PPO hyperparameters in the RL Baselines3 Zoo format (keyed by env id), read by `qcar train
# --algo ppo [--env ID]` and by the RL Zoo. The agents' env arguments (normalised action, the
# ISO/obstacle road mixture, an observation with the damper's force and internal state, a pure
# body-acceleration reward) live in named env configs: configs/env/rl.yaml, registered as
# QuarterCarMRRL-v0, and spencer_rl.yaml (QuarterCarMRSpencerRL-v0). The RL Zoo runs those ids,
# whose entries need no env_kwargs (rl-zoo3 2.9.2 builds its evaluation env without the file's
# env_kwargs; docs/training.md):
#   python -m rl_zoo3.train --algo ppo --env QuarterCarMRRL-v0 --gym-packages qcar_env \
#       --conf-file configs/agents/ppo.yaml [--eval-freq N] [-optimize ...]
# The entries of QuarterCarMR-v0 and QuarterCarMRSpencer-v0 (`qcar train`'s default, the shipped
# agents) are the same entries with env_kwargs naming those configs: the same env. In the zoo they
# need `--env-kwargs config:"'rl'"` (or "'spencer_rl'"), which reaches its evaluation env too.
QuarterCarMRRL-v0: &ppo_iso
  n_envs: 32
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 128
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

QuarterCarMR-v0:
  <<: *ppo_iso
  env_kwargs: {config: rl}

# the realistic setting (configs/env/spencer_rl.yaml on spencer.yaml)
QuarterCarMRSpencerRL-v0: &ppo_spencer
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 128
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

QuarterCarMRSpencer-v0:
  <<: *ppo_spencer
  env_kwargs: {config: spencer_rl}

# the control-research setting (configs/env/auto.yaml, its own reward: W_k comfort, tyre load,
# travel). qcar-train only (`qcar train --algo ppo --env QuarterCarMRAuto-v0`): a residual policy,
# a key rl_zoo3 does not know (it stops before training: "unexpected keyword argument
# 'residual'"). The action in [-1, 1] adds up to +-scale * v_max to the voltage of
# clipped_optimal with the `auto` gains (agents/residual.py), so training starts from the best
# classical law. The
# observation adds the damper's hysteretic state, the W_k-weighted acceleration and the road
# height (which clipped_optimal reads) to the sensed signals. A tanh-squashed policy with
# state-dependent exploration (gSDE): an unsquashed Gaussian drifted past the action bounds and
# collapsed to a constant voltage. docs/results.md lists what else was tried.
QuarterCarMRAuto-v0: &ppo_auto
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  residual: {base: clipped_optimal, setting: auto, scale: 0.5}
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    normalized_action: true
    observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force, damper_state_0, a_w, road]
  n_steps: 128
  batch_size: 2048
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, ortho_init=False, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# the same with the road preview (configs/env/auto_preview.yaml: ten points to 0.5 s, appended
# to the observation by the env)
QuarterCarMRAutoPreview-v0: *ppo_auto
