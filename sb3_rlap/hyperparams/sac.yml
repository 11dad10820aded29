# SB3's own SAC, the baseline of RLAP-MOP on SAC (rlap_mop_sac.yml), on this package's envs. For any
# other env `sb3-rlap train --algo sac` reads rl-zoo3's own sac.yml. Settings: the paper's budget,
# network, batch, buffer and tau (as ddpg.yml), one learning rate as in SB3, SAC's automatic entropy
# coefficient (no action noise: SAC explores by its entropy).

sb3_rlap/MOCartPole-v0: &cartpole
  n_timesteps: 6000
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=[50])"
  learning_rate: !!float 1e-3
  gamma: 0.99
  buffer_size: 6000
  batch_size: 64
  learning_starts: 200
  tau: 0.01

sb3_rlap/mo-cartpole-v0:
  <<: *cartpole
  env_wrapper: sb3_rlap.common.wrappers.linear_reward

# v1 (docs/calibration.md): the same settings; the env's unstated constants were calibrated to the
# paper's DDPG level.
sb3_rlap/MOCartPole-v1:
  <<: *cartpole

sb3_rlap/mo-cartpole-v1:
  <<: *cartpole
  env_wrapper: sb3_rlap.common.wrappers.linear_reward
