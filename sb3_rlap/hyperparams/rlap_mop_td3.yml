# RLAP-MOP on SB3's TD3 (sb3_rlap.RLAP_MOP_TD3): td3.yml's settings plus RLAP-MOP's planner and MSD
# term at the paper's values (rlap_mop.yml), with the torch planner (the same NSGA-II as pymoo's,
# tests/test_torch_planner.py, and faster).

# Any continuous MO-Gymnasium env: scalarise with unit weights, rewards in info["vector_reward"].
# The env needs a `state_bounds` attribute, or pass one: -params state_bounds:"[[...], [...]]".
default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper: sb3_rlap.common.wrappers.linear_reward
  noise_type: 'normal'
  noise_std: 0.1
  planner: torch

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
  msd_coef: 1.0
  msd_coef_growth: !!float 1e-3
  planner_kwargs: {population_size: 50, n_generations: 20, n_candidates: 5}
  planned_batch_size: 64
  danger_fraction: 0.8
  planner: torch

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
