"""Env wrappers: scalarising an MO-Gymnasium env the way RLAP reads it, and scaling observations by bounds."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3.common.monitor import Monitor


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
