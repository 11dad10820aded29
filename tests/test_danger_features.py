"""Danger on bounded features of the observation (issue 20): the API, its checks, saving, the proximity wrapper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.common.wrappers import BoundProximityObjectives
from tests.conftest import CARTPOLE, tiny_kwargs

UNBOUNDED = np.array([[-np.inf] * 4, [np.inf] * 4])


def energy(obs: np.ndarray) -> np.ndarray:
    """A feature of the cart-pole's state: theta^2 + theta_dot^2, ``(n, 4) -> (n, 1)``."""
    return (obs[:, 0] ** 2 + obs[:, 1] ** 2)[:, None]


def test_a_state_is_in_danger_beyond_the_fraction_of_a_feature_bound() -> None:
    region = DangerRegion(None, 0.8, 4, energy, [[-1.0], [1.0]])
    obs = np.array([[0.5, 0.0, 0, 0], [0.0, 0.95, 0, 0], [0.1, 0.1, 9, 9]])
    np.testing.assert_array_equal(region(obs), [False, True, False])  # 0.25, 0.9025 > 0.8, 0.02
    both = DangerRegion([[-1, -np.inf, -1, -np.inf], [1, np.inf, 1, np.inf]], 0.8, 4, energy, [[-1.0], [1.0]])
    np.testing.assert_array_equal(both(obs), [False, True, True])  # the third: x = 9 beyond its state bound


@pytest.mark.parametrize(
    "features, bounds, match",
    [
        (energy, [[-1.0, 1.0]], r"feature_bounds must have shape \(2, k\)"),
        (energy, [[np.nan], [1.0]], "must not contain NaN"),
        (energy, [[1.0], [-1.0]], "low > high"),
        (energy, [[-1.0, -1.0], [1.0, 1.0]], r"returned shape \(2, 1\)"),
        (lambda obs: obs[0], [[-1.0], [1.0]], "returned shape"),
        (lambda obs: 1 / 0, [[-1.0], [1.0]], "danger_features failed .*ZeroDivisionError"),
        ("energy", [[-1.0], [1.0]], "must be a function"),
        (energy, None, "come together"),
    ],
)
def test_bad_features_fail_at_construction(features, bounds, match) -> None:
    with pytest.raises(ValueError, match=match):
        RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(danger_features=features, feature_bounds=bounds))


def test_features_alone_can_define_the_region_and_are_saved_with_the_model(tmp_path) -> None:
    model = RLAP_MOP(
        "MlpPolicy",
        CARTPOLE,
        **tiny_kwargs(state_bounds=UNBOUNDED, danger_features=energy, feature_bounds=[[-0.01], [0.01]]),
    )
    model.learn(150)
    assert model.total_planned_steps > 0  # the feature bound is tight: it plans
    model.save(tmp_path / "model")
    loaded = RLAP_MOP.load(tmp_path / "model")
    obs = np.array([[0.1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(loaded.danger_region(obs), [True, False])
    np.testing.assert_array_equal(loaded.feature_bounds, [[-0.01], [0.01]])


def test_no_bounds_at_all_is_an_error() -> None:
    with pytest.raises(ValueError, match="no bounded dimension"):
        RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(state_bounds=UNBOUNDED))


def test_the_proximity_wrapper_adds_one_objective_per_bounded_feature() -> None:
    env = BoundProximityObjectives(gym.make(CARTPOLE), UNBOUNDED, danger_features=energy, feature_bounds=[[-1], [1]])
    assert env.reward_space.shape == (3,) and env.planning_only_objectives == [2]
    env.reset(seed=0)
    obs, *_, info = env.step(np.zeros(1))
    np.testing.assert_allclose(info["vector_reward"][2], np.exp(-10 * energy(obs[None])[0, 0]), rtol=1e-6)
