# SB3's own TD3, the baseline of RLAP-MOP on TD3 (rlap_mop_td3.yml), on this package's envs. For any
# other env `sb3-rlap train --algo td3` reads rl-zoo3's own td3.yml. Settings: the paper's budget,
# network, batch, buffer, tau and noise (as ddpg.yml), one learning rate for actor and critic as in
# SB3, TD3's own delay and target smoothing.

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
  noise_type: 'normal'
  noise_std: 0.1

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
