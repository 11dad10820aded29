"""Env wrappers: scalarising an MO-Gymnasium env the way RLAP reads it, scaling observations by bounds, and
objectives that see the bounds."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3.common.monitor import Monitor

from sb3_rlap.common.danger_region import FeatureFunction


class UnitLinearReward(LinearReward):
    """MO-Gymnasium's ``LinearReward`` with unit weights (scalar reward = sum of the objectives).

    Unlike ``LinearReward`` it checks every reward vector against the env's ``reward_space`` (a
    clear error instead of a failed dot product) and gives each step its own info objects
    (``LinearReward`` puts the same weight array in every info, which Gymnasium's checker flags).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env, weight=np.ones(env.unwrapped.reward_space.shape))  # type: ignore[attr-defined]

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        reward = np.asarray(reward)
        if reward.shape != self.w.shape:
            raise ValueError(
                f"the env returned a reward vector of shape {reward.shape} but its reward_space has shape "
                f"{self.w.shape}: make the env's reward_space match the rewards it returns"
            )
        info["vector_reward"] = reward
        info["reward_weights"] = self.w.copy()
        return observation, float(np.dot(reward, self.w)), terminated, truncated, info


def linear_reward(env: gym.Env) -> gym.Env:
    """rl-zoo3 ``env_wrapper`` for MO-Gymnasium envs: unit-weight ``LinearReward`` *beneath* SB3's ``Monitor``.

    rl-zoo3 (through SB3's ``make_vec_env``) applies ``env_wrapper`` outside the ``Monitor``, which
    cannot sum vector rewards (``float(reward)`` fails); so ``env_wrapper:
    mo_gymnasium.wrappers.LinearReward`` crashes on the first step. Use
    ``env_wrapper: sb3_rlap.common.wrappers.linear_reward`` instead: scalar reward = sum of the objectives,
    the vector in ``info["vector_reward"]``.

    :param env: the env rl-zoo3 built (normally a ``Monitor``)
    :return: ``env`` with :class:`UnitLinearReward` inside its ``Monitor``
    """
    if isinstance(env, Monitor):
        # Monitor keeps no copy of the inner env's spaces (Gymnasium wrappers read them through .env).
        env.env = UnitLinearReward(env.env)
        return env
    return UnitLinearReward(env)


class BoundsScaledObservation(gym.ObservationWrapper):
    """Observations centred and scaled by the task's own bounds, with ``state_bounds`` scaled alike.

    A dimension with finite ``state_bounds`` maps its bounds to +-1 (the dangerous region then starts at
    ``+-danger_fraction``); another with a finite observation-space box maps that box to [-1, 1]; the rest
    are left as they are. Observations in physical units (millimetres, degrees) are O(10) and saturate a
    freshly initialised tanh actor, whose gradients then vanish; this keeps them O(1) without VecNormalize's
    running statistics. Use it as rl-zoo3's ``env_wrapper`` (``sb3_rlap.common.wrappers.BoundsScaledObservation``).

    :param env: an env with a 1-D Box observation space and a ``state_bounds`` attribute
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.observation_space
        try:
            bounds = np.asarray(env.get_wrapper_attr("state_bounds"), dtype=np.float64)
        except AttributeError:
            bounds = None
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1 or bounds is None:
            raise ValueError(
                f"BoundsScaledObservation needs a 1-D Box observation space and a state_bounds attribute, got "
                f"{space} and state_bounds={bounds}"
            )
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        by_state = np.isfinite(bounds).all(axis=0)
        by_space = ~by_state & np.isfinite(low) & np.isfinite(high)
        ref_low = np.where(by_state, bounds[0], np.where(by_space, low, -1.0))
        ref_high = np.where(by_state, bounds[1], np.where(by_space, high, 1.0))
        self.center = (ref_low + ref_high) / 2.0
        self.scale = np.where(ref_high > ref_low, (ref_high - ref_low) / 2.0, 1.0)
        self.state_bounds = (bounds - self.center) / self.scale
        self.observation_space = gym.spaces.Box(
            ((low - self.center) / self.scale).astype(space.dtype),
            ((high - self.center) / self.scale).astype(space.dtype),
            dtype=space.dtype,  # type: ignore[arg-type]
        )

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return ((observation - self.center) / self.scale).astype(self.observation_space.dtype)


class BoundProximityObjectives(gym.Wrapper):
    """Appends the paper's bound-proximity objectives to the reward vector, for planning only.

    For each bounded dimension ``i`` of ``state_bounds`` the vector reward gains
    ``exp(-10 |s'_i - c_i| / half_width_i)`` of the next state (centre ``c_i``, the paper's form of its
    rewards), so that the planner can steer away from the bounds even where the env's own objectives
    say nothing about them. The scalar reward, which the critic learns from, stays the env's own, bit
    for bit. The vector is ``info["vector_reward"]``: the env's own objectives (its scalar reward for a
    plain Gymnasium env; the vector an MO env scalarised by ``LinearReward`` wrote), then one objective
    per bounded dimension. ``reward_space`` and ``state_bounds`` describe it for RLAP.

    :param env: a Gymnasium env with a 1-D Box observation space (an MO-Gymnasium env: wrap it in
        :class:`UnitLinearReward` first)
    :param state_bounds: ``(2, obs_dim)`` low/high, ``+-inf`` for unbounded dimensions (default: the env's
        ``state_bounds`` attribute); they need not end the episode
    :param reward_key: the info key of the vector reward
    :param danger_features: bounded features of the observation, ``obs (n, obs_dim) -> (n, k)``, each bounded
        feature adding one objective ``exp(-10 |f_j - c_j| / half_width_j)`` after the state dimensions' (default:
        the env's ``danger_features`` attribute, if it has one), as RLAP's ``danger_features``
    :param feature_bounds: ``(2, k)`` low/high of the features (default: the env's ``feature_bounds``)
    """

    def __init__(
        self,
        env: gym.Env,
        state_bounds: np.ndarray | list | None = None,
        reward_key: str = "vector_reward",
        danger_features: FeatureFunction | None = None,
        feature_bounds: np.ndarray | list | None = None,
    ):
        super().__init__(env)
        from sb3_rlap.common.danger_region import check_features, validate_state_bounds

        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"BoundProximityObjectives needs a 1-D Box observation space, got {space}")
        if state_bounds is None:
            try:
                state_bounds = env.get_wrapper_attr("state_bounds")
            except AttributeError as error:
                raise ValueError(
                    "BoundProximityObjectives needs bounds: pass state_bounds=[[low...], [high...]] (+-inf for "
                    "unbounded dimensions) or give the env a state_bounds attribute"
                ) from error
        if danger_features is None and feature_bounds is None and hasattr(env.unwrapped, "danger_features"):
            danger_features, feature_bounds = (
                env.get_wrapper_attr("danger_features"),
                env.get_wrapper_attr("feature_bounds"),
            )
        self.danger_features = danger_features
        self.feature_bounds = (
            None if danger_features is None else check_features(danger_features, feature_bounds, space.shape[0])  # type: ignore[arg-type]
        )
        has_features = self.feature_bounds is not None and np.isfinite(self.feature_bounds).all(axis=0).any()
        self.state_bounds = validate_state_bounds(state_bounds, space.shape[0], require_bounded=not has_features)
        self.reward_key = reward_key
        bounded = np.isfinite(self.state_bounds).all(axis=0)
        self.bounded_dims = np.flatnonzero(bounded)
        low, high = self.state_bounds[:, self.bounded_dims]
        self.center, self.half_width = (low + high) / 2.0, (high - low) / 2.0
        self.bounded_features = (
            np.array([], dtype=int)
            if self.feature_bounds is None
            else np.flatnonzero(np.isfinite(self.feature_bounds).all(axis=0))
        )
        if len(self.bounded_features):
            f_low, f_high = self.feature_bounds[:, self.bounded_features]  # type: ignore[index]
            self.feature_center, self.feature_half_width = (f_low + f_high) / 2.0, (f_high - f_low) / 2.0
        try:
            inner = env.get_wrapper_attr("reward_space")
        except AttributeError:
            inner = gym.spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32)
        self.n_env_objectives = int(np.prod(inner.shape))
        k = len(self.bounded_dims) + len(self.bounded_features)
        self.reward_space = gym.spaces.Box(
            np.concatenate([inner.low.reshape(-1), np.zeros(k)]).astype(np.float32),
            np.concatenate([inner.high.reshape(-1), np.ones(k)]).astype(np.float32),
            dtype=np.float32,  # type: ignore[arg-type]
        )
        #: Indices of the objectives that only the planner and the reward model see.
        self.planning_only_objectives = list(range(self.n_env_objectives, self.n_env_objectives + k))

    def proximity(self, observation: np.ndarray) -> np.ndarray:
        """The bound-proximity objectives of a state, one per bounded dimension, then one per bounded feature."""
        observation = np.asarray(observation, dtype=np.float64)
        distance = np.abs(observation[self.bounded_dims] - self.center)
        proximity = np.exp(-10.0 * distance / self.half_width)
        if not len(self.bounded_features):
            return proximity
        assert self.danger_features is not None
        features = np.asarray(self.danger_features(observation[None]), dtype=np.float64)[0, self.bounded_features]
        feature_proximity = np.exp(-10.0 * np.abs(features - self.feature_center) / self.feature_half_width)
        return np.concatenate([proximity, feature_proximity])

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        own = np.asarray(info.get(self.reward_key, reward), dtype=np.float64).reshape(-1)
        info[self.reward_key] = np.concatenate([own, self.proximity(observation)])
        return observation, reward, terminated, truncated, info
