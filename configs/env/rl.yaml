# QuarterCarMRRL-v0: QuarterCarMR-v0 as the RL agents of configs/agents/ppo.yaml and sac.yaml
# train on it: normalised action, the ISO/obstacle road mixture (iso_roads.yaml), an observation
# with the damper's force and internal state, and a pure body-acceleration reward. Its own id so
# that the RL Zoo's evaluation env gets it too (docs/training.md: the zoo drops env_kwargs there).
config: iso_roads
normalized_action: true
observation: [z_s, dz_s, z_u, dz_u, ddz_s, travel, dtravel, voltage, force, damper_state_0]
reward: {w_z: 0.0, w_a: 1.0, a_ref: 1.0}
