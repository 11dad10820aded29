# RLAP-SOP (sb3_rlap.RLAP_SOP). Paper settings (Pan et al. 2019, section 4) where the paper gives
# them; the rest (batch size, buffer, noise, tau, generations, H) are ours (docs/design.md, "Decisions the paper leaves open").
# `learning_rate` is the critic's, `actor_learning_rate` the actor's.

# Any continuous MO-Gymnasium env: scalarise with unit weights, rewards in info["vector_reward"].
# The env needs a `state_bounds` attribute, or pass one: -params state_bounds:"[[...], [...]]".
default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper: sb3_rlap.common.wrappers.linear_reward
  noise_type: 'normal'
  noise_std: 0.1

sb3_rlap/MOCartPole-v0: &cartpole
  n_timesteps: 6000
  policy: 'MlpPolicy'
  # One hidden layer of 50 units for actor and critic (the reward model copies the critic's), RMSprop.
  policy_kwargs: "dict(net_arch=[50], optimizer_class=th.optim.RMSprop)"
  learning_rate: !!float 1e-3
  actor_learning_rate: !!float 2.5e-5
  gamma: 0.99
  buffer_size: 6000
  batch_size: 64
  learning_starts: 200
  tau: 0.01
  noise_type: 'normal'
  noise_std: 0.1
  msd_coef: 1.0
  msd_coef_growth: !!float 1e-3
  planner_kwargs: {population_size: 50, n_generations: 20}
  planned_batch_size: 64
  danger_fraction: 0.8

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

sb3_rlap/Palpation-v0: &palpation
  n_timesteps: 10000
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=[50], optimizer_class=th.optim.RMSprop)"
  learning_rate: !!float 2.5e-5
  actor_learning_rate: !!float 2.5e-5
  gamma: 0.99
  buffer_size: 10000
  batch_size: 64
  learning_starts: 200
  tau: 0.01
  noise_type: 'normal'
  noise_std: 0.1
  msd_coef: 1.0
  msd_coef_growth: !!float 3e-4
  planner_kwargs: {population_size: 50, n_generations: 20}
  planned_batch_size: 64
  danger_fraction: 0.8

sb3_rlap/mo-palpation-v0:
  <<: *palpation
  env_wrapper: sb3_rlap.common.wrappers.linear_reward

# v1 (docs/calibration.md): the same settings; the env's constants closest to the paper's DDPG level.
sb3_rlap/Palpation-v1:
  <<: *palpation

sb3_rlap/mo-palpation-v1:
  <<: *palpation
  env_wrapper: sb3_rlap.common.wrappers.linear_reward

# v2 (docs/palpation.md): the paper's success (the band reached) and danger on F, dn and d_alpha; the same
# settings, the env's constants calibrated with DDPG runs only (docs/calibration.md).
sb3_rlap/Palpation-v2:
  <<: *palpation

sb3_rlap/mo-palpation-v2:
  <<: *palpation
  env_wrapper: sb3_rlap.common.wrappers.linear_reward
