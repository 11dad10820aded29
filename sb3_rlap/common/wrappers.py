"""Scalarising an MO-Gymnasium env the way RLAP reads it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from mo_gymnasium.wrappers import LinearReward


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
