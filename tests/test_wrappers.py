"""BoundsScaledObservation: observations scaled by the task's bounds, and RLAP's dangerous region with them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import tiny_kwargs
from stable_baselines3.common.noise import NormalActionNoise

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.common.wrappers import BoundsScaledObservation


def test_palpation_observations_become_order_one_and_the_bounds_plus_minus_one():
    raw = gym.make("sb3_rlap/Palpation-v0")
    env = BoundsScaledObservation(gym.make("sb3_rlap/Palpation-v0"))
    bounded = np.isfinite(env.state_bounds).all(axis=0)
    assert bounded.tolist() == [True, True, False, True, True, False, False]  # x, y, roll, pitch
    assert np.array_equal(env.state_bounds[:, bounded], np.tile([[-1.0], [1.0]], bounded.sum()))
    # Unbounded dimensions with a finite workspace (z, yaw, cable) map that box to [-1, 1].
    assert np.allclose(env.observation_space.low[~bounded], -1) and np.allclose(env.observation_space.high[~bounded], 1)
    raw_obs, _ = raw.reset(seed=3)
    obs, _ = env.reset(seed=3)
    assert np.allclose(obs * env.scale + env.center, raw_obs, atol=1e-5)
    assert np.abs(obs).max() < 2 < np.abs(raw_obs).max()  # O(1) instead of millimetres and degrees
    for _ in range(5):
        action = raw.action_space.sample()
        raw_obs, *_ = raw.step(action)
        obs, *_ = env.step(action)
        assert env.observation_space.contains(obs)
        assert np.allclose(obs * env.scale + env.center, raw_obs, atol=1e-4)


def test_rlap_judges_danger_on_the_scaled_bounds_as_on_the_raw_ones():
    env = BoundsScaledObservation(gym.make("sb3_rlap/Palpation-v0"))
    noise = NormalActionNoise(np.zeros(7), 0.1 * np.ones(7))
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs(action_noise=noise, planning_objectives=[0, 1, 2]))
    assert np.array_equal(model.state_bounds, env.state_bounds)
    raw_danger = DangerRegion(env.unwrapped.state_bounds, model.danger_fraction)
    raw = np.random.default_rng(0).uniform(-6.0, 6.0, size=(200, 7)) * [1, 1, 5, 4, 4, 20, 1]
    scaled = (raw - env.center) / env.scale
    assert 0 < raw_danger(raw).sum() < len(raw)
    assert np.array_equal(model.danger_region(scaled), raw_danger(raw))
    model.learn(150)  # trains through the wrapper
    assert model.num_timesteps == 150


def test_an_env_without_state_bounds_is_refused():
    with pytest.raises(ValueError, match=r"BoundsScaledObservation needs .* state_bounds attribute"):
        BoundsScaledObservation(gym.make("Pendulum-v1"))
