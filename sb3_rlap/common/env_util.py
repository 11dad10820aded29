"""Making the env RLAP trains on: an id is made, an MO-Gymnasium env is scalarised the way RLAP reads it."""

from __future__ import annotations

import gymnasium as gym
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.type_aliases import GymEnv

from sb3_rlap.common.wrappers import UnitLinearReward


def scalarize_mo_env(env: GymEnv | str | None, verbose: int = 0) -> GymEnv | None:
    """Make ``env`` if it is an id; wrap an MO-Gymnasium env (vector reward) in ``LinearReward`` (unit weights,
    the vector in ``info["vector_reward"]``) unless it already is.

    :param env: an env, an env id or ``None``
    :param verbose: SB3's verbosity (1: say when the env is wrapped)
    """
    if env is None:
        return None
    env = maybe_make_env(env, verbose)
    if isinstance(env, gym.Env) and hasattr(env.unwrapped, "reward_space") and not is_wrapped(env, LinearReward):
        env = UnitLinearReward(env)
        if verbose >= 1:
            print("Wrapping the MO-Gymnasium env in LinearReward (unit weights): scalar reward = sum of objectives")
    return env
