# `qcar sweep --space ppo_auto`: PPO on QuarterCarMRAuto-v0, the space of `qcar search --algo ppo`
# (agents/search.py), each configuration trained from two seeds; the score is the mean final
# validation return. The base entry is configs/agents/ppo.yaml's; best.yaml is in its format.
algo: ppo
env: QuarterCarMRAuto-v0
timesteps: 1000000
eval_freq: 250000
trials: 12
seeds: [0, 1]
sampler_seed: 0
space:
  gamma: {choice: [0.9, 0.95, 0.98, 0.99]}
  gae_lambda: {choice: [0.8, 0.9, 0.95]}
  learning_rate: {loguniform: [5.0e-5, 1.0e-3]}
  n_steps: {choice: [64, 128, 256]}
  batch_size: {choice: [1024, 2048, 4096]}
  n_epochs: {choice: [5, 10, 20]}
  clip_range: {choice: [0.1, 0.2, 0.3]}
  width: {choice: [64, 128, 256]}
  log_std_init: {uniform: [-3.0, -0.5]}
templates:
  policy_kwargs: "dict(log_std_init={log_std_init:.3f}, squash_output=True, ortho_init=False, net_arch=dict(pi=[{width}, {width}], vf=[{width}, {width}]))"
