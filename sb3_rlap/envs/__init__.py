"""Environments of the paper, registered with Gymnasium when ``sb3_rlap`` is imported.

Each task comes in two forms: the MO-Gymnasium form (``sb3_rlap/mo-*``: vector reward and
``reward_space``) and the Stable-Baselines3 form (scalar reward, the sum of all objectives, with
the vector in ``info["vector_reward"]``), made by MO-Gymnasium's ``LinearReward`` with unit weights.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator, register, registry

from sb3_rlap.common.wrappers import UnitLinearReward
from sb3_rlap.envs.cartpole import MOCartPoleEnv


def make_scalarized(entry_point: str) -> Callable[..., gym.Env]:
    """Return a factory that builds the MO env at ``entry_point`` and wraps it in ``UnitLinearReward``."""

    def make(**kwargs: Any) -> gym.Env:
        return UnitLinearReward(load_env_creator(entry_point)(**kwargs))  # type: ignore[arg-type]

    return make


_TASKS = {
    "MOCartPole-v0": ("mo-cartpole-v0", "sb3_rlap.envs.cartpole:MOCartPoleEnv"),
    "MOCartPole-v1": ("mo-cartpole-v1", "sb3_rlap.envs.cartpole:MOCartPoleV1Env"),
    "Palpation-v0": ("mo-palpation-v0", "sb3_rlap.envs.palpation:MOPalpationEnv"),
    "Palpation-v1": ("mo-palpation-v1", "sb3_rlap.envs.palpation:MOPalpationV1Env"),
    "Palpation-v2": ("mo-palpation-v2", "sb3_rlap.envs.palpation:MOPalpationV2Env"),
}


def register_envs() -> None:
    """Register both forms of every task (idempotent)."""
    for scalar_id, (mo_id, entry_point) in _TASKS.items():
        if f"sb3_rlap/{mo_id}" not in registry:
            # Gymnasium's passive checker expects scalar rewards; mo_gymnasium.make() disables it too.
            register(id=f"sb3_rlap/{mo_id}", entry_point=entry_point, disable_env_checker=True)
        if f"sb3_rlap/{scalar_id}" not in registry:
            register(id=f"sb3_rlap/{scalar_id}", entry_point=make_scalarized(entry_point))


__all__ = ["MOCartPoleEnv", "UnitLinearReward", "make_scalarized", "register_envs"]
