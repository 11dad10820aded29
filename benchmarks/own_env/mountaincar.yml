# RLAP-MOP vs the DDPG baseline on MO-Gymnasium's mo-mountaincarcontinuous-v0 (docs/own_env.md).
# rl-zoo3's DDPG settings for MountainCarContinuous-v0 (Ornstein-Uhlenbeck noise 0.5, lr 1e-3, batch 256)
# with a budget and a network that fit this 2-core machine: 5000 steps, net_arch [64, 64].
ddpg:
  mo-mountaincarcontinuous-v0: &ddpg
    n_timesteps: 5000
    policy: 'MlpPolicy'
    env_wrapper: sb3_rlap.common.wrappers.linear_reward
    policy_kwargs: "dict(net_arch=[64, 64])"
    learning_rate: !!float 1e-3
    batch_size: 256
    learning_starts: 100
    noise_type: 'ornstein-uhlenbeck'
    noise_std: 0.5
rlap_mop:
  mo-mountaincarcontinuous-v0:
    <<: *ddpg
    # The position's limits; the velocity is left unbounded. Defaults for everything else.
    state_bounds: [[-1.2, -.inf], [0.6, .inf]]
    planner: torch
