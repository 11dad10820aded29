# The paper's DDPG baseline (sb3_rlap.DDPGBaseline, registered as `ddpg` by sb3-rlap): SB3's DDPG plus a
# separate actor learning rate, which SB3's DDPG cannot take. It shares no code with RLAP; the same networks,
# optimiser and two learning rates as the RLAP entries. `learning_rate` is the critic's, `actor_learning_rate`
# the actor's.

# Any continuous MO-Gymnasium env: scalarise with unit weights, rewards in info["vector_reward"].
default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper: sb3_rlap.common.wrappers.linear_reward
  noise_type: 'normal'
  noise_std: 0.1

sb3_rlap/MOCartPole-v0: &cartpole
  n_timesteps: 6000
  policy: 'MlpPolicy'
  # One hidden layer of 50 units for actor and critic, RMSprop.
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
