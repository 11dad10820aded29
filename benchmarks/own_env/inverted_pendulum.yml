# RLAP-MOP vs the DDPG baseline on Gymnasium's InvertedPendulum-v5 (docs/own_env.md), both on the env
# wrapped in BoundProximityObjectives (the critic's reward stays the env's own): bounds on the pole
# angle (|theta| > 0.2 rad ends the episode) and the rail (|x| <= 1 m), objectives [alive, x, theta].
# SB3's DDPG defaults with Gaussian noise 0.1, a budget and a network that fit this 2-core machine.
ddpg:
  InvertedPendulum-v5: &ddpg
    n_timesteps: 5000
    policy: 'MlpPolicy'
    env_wrapper:
      - sb3_rlap.common.wrappers.BoundProximityObjectives:
          state_bounds: [[-1.0, -0.2, -.inf, -.inf], [1.0, 0.2, .inf, .inf]]
    policy_kwargs: "dict(net_arch=[64, 64])"
    learning_starts: 100
    noise_type: 'normal'
    noise_std: 0.1
rlap_mop:
  InvertedPendulum-v5:
    <<: *ddpg
    # The angle's proximity objective decides among the Q-filtered candidates (the alive reward is constant).
    planner_kwargs: {primary_objective: 2}
    planner: torch
