# QuarterCarMRSpencerRL-v0: QuarterCarMRSpencer-v0 (spencer.yaml) as the RL agents of
# configs/agents/ppo.yaml and sac.yaml train on it: normalised action, the damper force in the
# observation, a body-acceleration reward with the travel penalty (this reward replaces
# spencer.yaml's whole, as env_kwargs would). Its own id for the RL Zoo (docs/training.md).
config: spencer
normalized_action: true
observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force]
reward: {w_z: 0.0, w_a: 1.0, a_ref: 1.0, w_travel: 1.0, travel_limit: 0.07}
