"""The multi-objective cart-pole: checkers, conventions, physics and solvability."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env

from sb3_rlap.envs.cartpole import MOCartPoleEnv


def pd_controller(obs: np.ndarray) -> np.ndarray:
    """A PD law F = 150 theta + 15 theta' + 20 x + 20 x' (newtons, 30 N per unit action)."""
    theta, theta_dot, x, x_dot = obs
    return np.clip([(150 * theta + 15 * theta_dot + 20 * x + 20 * x_dot) / 30.0], -1, 1).astype(np.float32)


def rollout(env: gym.Env, policy, seed: int) -> tuple[float, int, dict]:
    obs, _ = env.reset(seed=seed)
    discounted, discount, steps = 0.0, 1.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        discounted += discount * float(np.sum(reward))
        discount *= 0.99
        steps += 1
        if terminated or truncated:
            return discounted, steps, info


@pytest.mark.parametrize("env_id", ["sb3_rlap/MOCartPole-v0", "sb3_rlap/MOCartPole-v1"])
def test_sb3_form_passes_sb3_checker_without_warnings(env_id):
    env = gym.make(env_id)  # (making v0 warns that v1 exists: gymnasium's note, not the env's)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_gymnasium_checker_on_the_sb3_form():
    env = gym.make("sb3_rlap/MOCartPole-v0", disable_env_checker=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The checker only notes that the scalarising wrapper is there; its close check re-makes the env
        # from a spec whose recorded wrapper arguments hold an array, which gymnasium cannot compare.
        warnings.filterwarnings("ignore", message=".*different from the unwrapped.*")
        gym_check_env(env.env, skip_render_check=True, skip_close_check=True)


def test_sb3_form_scalar_is_the_sum_of_the_vector():
    env = gym.make("sb3_rlap/MOCartPole-v0")
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([0.3], dtype=np.float32))
    assert isinstance(reward, float)
    assert reward == np.sum(info["vector_reward"])
    assert info["vector_reward"].shape == (2,)


def test_mo_form_rewards_lie_in_reward_space():
    env = gym.make("sb3_rlap/mo-cartpole-v0")
    assert env.unwrapped.reward_space.shape == (2,)
    env.reset(seed=1)
    for _ in range(50):
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert env.unwrapped.reward_space.contains(reward)
        if terminated or truncated:
            env.reset()


def test_state_bounds_match_the_failure_bounds():
    env = MOCartPoleEnv()
    np.testing.assert_array_equal(env.state_bounds[:, [0, 2]], [[-0.3, -0.8], [0.3, 0.8]])
    assert np.isinf(env.state_bounds[:, [1, 3]]).all()
    env.reset(seed=0)
    env.state = np.array([0.31, 0.0, 0.0, 0.0])
    _, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert terminated and not truncated and info["is_success"] is False


def test_same_seed_same_trajectory():
    a, b = MOCartPoleEnv(), MOCartPoleEnv()
    actions = np.random.default_rng(0).uniform(-1, 1, size=(30, 1)).astype(np.float32)
    for env in (a, b):
        env.reset(seed=3)
    for action in actions:
        np.testing.assert_array_equal(a.step(action)[0], b.step(action)[0])


def test_upright_and_centred_is_an_equilibrium():
    env = MOCartPoleEnv(init_noise=0.0)
    env.reset(seed=0)
    obs, reward, *_ = env.step(np.zeros(1, dtype=np.float32))
    np.testing.assert_allclose(obs, 0.0, atol=1e-12)
    np.testing.assert_allclose(reward, [1.0, 1.0])


def test_pole_falls_towards_its_lean_and_a_push_moves_the_cart():
    env = MOCartPoleEnv(init_noise=0.0)
    env.reset(seed=0)
    env.state = np.array([0.05, 0.0, 0.0, 0.0])
    obs, *_ = env.step(np.zeros(1, dtype=np.float32))
    assert obs[0] > 0.05 and obs[1] > 0  # gravity increases the lean
    env.state = np.zeros(4)
    obs, *_ = env.step(np.ones(1, dtype=np.float32))
    assert obs[3] > 0 and obs[1] < 0  # pushing +x accelerates the cart and tips the pole back


def test_pd_controller_balances_from_every_test_start_and_random_does_not():
    env = MOCartPoleEnv()
    results = [rollout(env, pd_controller, seed) for seed in range(20)]
    assert all(info["is_success"] for _, _, info in results)
    assert 100 < np.mean([er for er, _, _ in results]) < 173.3
    rng = np.random.default_rng(0)
    random_lengths = [rollout(env, lambda _: rng.uniform(-1, 1, size=1).astype(np.float32), s)[1] for s in range(20)]
    assert np.mean(random_lengths) < 60


def test_half_the_force_cannot_catch_the_pole_from_the_danger_region():
    weak, strong = MOCartPoleEnv(max_force=15.0), MOCartPoleEnv()
    for env in (weak, strong):
        env.reset(seed=0)
        env.state = np.array([0.25, 0.0, 0.0, 0.0])
    weak_info = rollout_from_state(weak)
    strong_info = rollout_from_state(strong)
    assert not weak_info["is_success"] and strong_info["is_success"]


def rollout_from_state(env: MOCartPoleEnv) -> dict:
    obs = env.state.astype(np.float32)
    while True:
        obs, _, terminated, truncated, info = env.step(pd_controller(obs))
        if terminated or truncated:
            return info


def test_render_draws_the_scene():
    env = MOCartPoleEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (200, 400, 3) and frame.dtype == np.uint8
    assert (frame != 255).any()
