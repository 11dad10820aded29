"""Palpation-v2 (issue 20): the paper's success, the held rate beside it, danger on F, dn and d_alpha."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import sb3_rlap  # noqa: F401
from sb3_rlap import RLAP_MOP
from sb3_rlap.common.training_failures import is_failure
from sb3_rlap.envs.palpation import MOPalpationV1Env, proportional_controller


def rollout(env: gym.Env, policy, seed: int) -> list[tuple[np.ndarray, dict]]:
    obs, info = env.reset(seed=seed)
    steps, done = [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps.append((obs, info))
        done = terminated or truncated
    return steps


def test_the_features_are_the_env_quantities() -> None:
    env = gym.make("sb3_rlap/Palpation-v2")
    rng = np.random.default_rng(0)
    noisy = lambda obs: np.clip(proportional_controller(obs, env) + rng.normal(0, 0.5, 7), -1, 1)  # noqa: E731
    for seed in range(4):
        for obs, info in rollout(env, noisy, seed):
            force, dn, angle = env.unwrapped.danger_features(obs[None])[0]
            expected = [info["force"], 1e3 * info["dn"], np.degrees(info["d_alpha"])]
            np.testing.assert_allclose([force, dn, angle], expected, atol=1e-4)


def test_success_is_reaching_the_band_and_held_is_the_v1_rate() -> None:
    env = gym.make("sb3_rlap/Palpation-v2")
    _, last = rollout(env, lambda obs: proportional_controller(obs, env), seed=0)[-1]
    assert last["is_success"] and last["is_success_held"] and not last["failure"]
    # Through the band and on: press down at full speed once in contact, past bound_F.
    press = lambda obs: np.array([0, 0, -1, 0, 0, 0, 0], dtype=np.float32)  # noqa: E731
    steps = rollout(env, press, seed=0)
    _, last = steps[-1]
    assert any(info["in_band"] for _, info in steps)
    assert last["is_success"] and not last["is_success_held"] and last["failure"]
    assert last["force"] > env.unwrapped.bound_force
    # ... which still counts as a training failure, though the paper calls it a success.
    assert is_failure(last) and not is_failure({"is_success": True})


def test_v2_keeps_v1s_physics_and_bounds_no_raw_dimension() -> None:
    v1, v2 = gym.make("sb3_rlap/mo-palpation-v1").unwrapped, gym.make("sb3_rlap/mo-palpation-v2").unwrapped
    assert isinstance(v2, MOPalpationV1Env)
    assert not np.isfinite(v2.state_bounds).any()
    np.testing.assert_allclose(v2.feature_bounds[1], [v2.bound_force, 1e3 * v2.bound_normal, np.degrees(0.3)])
    obs1, _ = v1.reset(seed=3)
    obs2, _ = v2.reset(seed=3)
    np.testing.assert_array_equal(obs1, obs2)
    # The one calibrated constant: lateral TCP speed 2.75 mm/s (v1: 8), the normal axis unchanged.
    np.testing.assert_allclose(v2.max_velocities[:3], [0.00275, 0.00275, 0.008])
    np.testing.assert_allclose(v1.max_velocities[:3], [0.008, 0.008, 0.008])


def test_rlap_plans_on_the_env_features() -> None:
    model = RLAP_MOP(
        "MlpPolicy", "sb3_rlap/Palpation-v2", planner="torch", planner_kwargs=dict(n_generations=2), seed=0
    )
    base = model.env.envs[0].unwrapped  # type: ignore[union-attr]
    assert model.danger_region.feature_bounds is not None
    obs = np.zeros((2, 7), dtype=np.float32)
    obs[1, 2] = -14.0  # the TCP 14 mm below the target: the straight finger presses far past bound_F
    assert base.danger_features(obs)[1, 0] > base.bound_force
    np.testing.assert_array_equal(model.danger_region(obs), [False, True])
