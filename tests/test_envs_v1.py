"""MOCartPole-v1: registered in both forms, bounds on all four states (velocity bounds danger-only), v0 unchanged."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sb3_rlap.envs.cartpole import MOCartPoleEnv, MOCartPoleV1Env


@pytest.mark.parametrize("env_id", ["sb3_rlap/MOCartPole-v1", "sb3_rlap/mo-cartpole-v1"])
def test_v1_is_registered_in_both_forms(env_id):
    env = gym.make(env_id)
    assert isinstance(env.unwrapped, MOCartPoleV1Env)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,)
    _, reward, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    if env_id.startswith("sb3_rlap/mo-"):
        assert np.shape(reward) == (2,)
    else:
        assert isinstance(reward, float)
        assert reward == pytest.approx(float(np.sum(info["vector_reward"])))


def test_v1_state_bounds_are_finite_on_all_four_dims():
    env = gym.make("sb3_rlap/MOCartPole-v1").unwrapped
    bounds = np.asarray(env.state_bounds)
    assert bounds.shape == (2, 4)
    assert np.all(np.isfinite(bounds))
    assert np.all(bounds[0] < 0) and np.all(bounds[1] > 0)
    np.testing.assert_allclose(bounds[1], [env.bound_theta, env.bound_theta_dot, env.bound_x, env.bound_x_dot])
    # The velocity bounds lie inside the (generous) observation box.
    assert np.all(bounds[1] < env.observation_space.high)


def test_v1_constants_match_its_docstring_values():
    env = MOCartPoleV1Env()
    doc = MOCartPoleV1Env.__doc__ or ""
    for value in (env.max_force, env.bound_theta_dot, env.bound_x_dot):
        assert f"{value:g}" in doc


@pytest.mark.parametrize("dim", [1, 3])
def test_velocity_bounds_do_not_terminate(dim):
    env = MOCartPoleV1Env()
    env.reset(seed=0)
    state = np.zeros(4)
    state[dim] = 1.5 * env.state_bounds[1, dim]  # beyond the velocity bound; theta and x at 0
    env.state = state
    obs, _, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
    assert abs(obs[dim]) > env.state_bounds[1, dim]
    assert abs(obs[0]) < env.bound_theta and abs(obs[2]) < env.bound_x
    assert not terminated and not truncated


def test_v1_still_terminates_on_theta_and_x():
    env = MOCartPoleV1Env()
    for dim, bound in ((0, env.bound_theta), (2, env.bound_x)):
        env.reset(seed=0)
        state = np.zeros(4)
        state[dim] = 1.01 * bound
        env.state = state
        assert env.step(np.zeros(1, dtype=np.float32))[2]


def test_v0_constants_are_unchanged():
    env = gym.make("sb3_rlap/MOCartPole-v0").unwrapped
    assert type(env) is MOCartPoleEnv
    assert (env.bound_theta, env.bound_x, env.max_force, env.dt, env.max_steps, env.init_noise) == (
        0.3,
        0.8,
        30.0,
        0.02,
        200,
        0.05,
    )
    inf = np.inf
    np.testing.assert_array_equal(env.state_bounds, [[-0.3, -inf, -0.8, -inf], [0.3, inf, 0.8, inf]])
    physics = (env.gravity, env.pole_mass, env.cart_mass, env.pole_half_length, env.cart_friction, env.pole_friction)
    assert physics == (9.81, 2.2, 1.3282, 0.304, 22.915, 0.007056)
    assert isinstance(gym.make("sb3_rlap/mo-cartpole-v0").unwrapped, MOCartPoleEnv)


def test_v1_shares_v0_physics():
    v0, v1 = MOCartPoleEnv(), MOCartPoleV1Env()
    state = np.array([0.05, -0.2, 0.1, 0.3])
    np.testing.assert_allclose(v0._derivatives(state, 10.0), v1._derivatives(state, 10.0))


def test_palpation_v0_defaults_unchanged_by_the_calibration_arguments():
    from sb3_rlap.envs.palpation import OBS_SCALE, MOPalpationEnv

    env = gym.make("sb3_rlap/mo-palpation-v0").unwrapped
    np.testing.assert_array_equal(env.max_velocities, [0.008] * 3 + [0.2] * 3 + [0.002])
    np.testing.assert_array_equal(env.obs_scale, OBS_SCALE)
    obs, _ = env.reset(seed=3)
    np.testing.assert_allclose(obs, (env.state * OBS_SCALE).astype(np.float32))
    slow = MOPalpationEnv(max_lateral_speed=0.001, obs_scale=[100.0] * 3 + [1.0] * 3 + [100.0])
    np.testing.assert_array_equal(slow.max_velocities, [0.001, 0.001, 0.008] + [0.2] * 3 + [0.002])
    np.testing.assert_allclose(slow.state_bounds[1, [0, 1, 3, 4]], [0.5, 0.5, 0.3, 0.3])


@pytest.mark.parametrize("env_id", ["sb3_rlap/Palpation-v1", "sb3_rlap/mo-palpation-v1"])
def test_palpation_v1_is_v0_with_the_calibrated_bound_and_rotation_speed(env_id):
    from sb3_rlap.envs.palpation import MOPalpationEnv

    v1 = gym.make(env_id).unwrapped
    v0 = MOPalpationEnv()
    assert v1.bound_normal == 0.01 and v0.bound_normal == 0.005
    np.testing.assert_array_equal(v1.max_velocities, [0.008] * 3 + [0.05] * 3 + [0.002])
    np.testing.assert_allclose(v1.state_bounds[1, :2], [10.0, 10.0])  # planning from 8 mm of lateral offset
    # Everything else is v0's: the same start and the same step under the same action.
    same = MOPalpationEnv(bound_normal=0.01, max_angular_speed=0.05)
    obs, _ = v1.reset(seed=5)
    np.testing.assert_array_equal(obs, same.reset(seed=5)[0])
    action = np.full(7, 0.5, dtype=np.float32)
    np.testing.assert_array_equal(v1.step(action)[0], same.step(action)[0])


def test_palpation_v1_has_the_v0_hyperparameters_for_every_algorithm():
    from sb3_rlap.experiments.hyperparams import load_hyperparams

    for algo in ("ddpg", "rlap_sop", "rlap_mop"):
        assert load_hyperparams(algo, "sb3_rlap/Palpation-v1") == load_hyperparams(algo, "sb3_rlap/Palpation-v0")
