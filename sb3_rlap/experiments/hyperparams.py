"""The package's hyperparameter files (rl-zoo3's format) and models built from them.

rl-zoo3 reads the same files for ``sb3-rlap train``; this module serves the scripts that build
models without rl-zoo3 (examples, the benchmark).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_rlap.registry import HYPERPARAMS_DIR


def load_hyperparams(algo: str, env_id: str, path: str | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` (else ``default``) in ``path`` (default: this package's ``{algo}.yml``)."""
    path = path or os.path.join(HYPERPARAMS_DIR, f"{algo}.yml")
    with open(path) as file:
        entries = yaml.safe_load(file)
    if env_id in entries:
        return dict(entries[env_id])
    if "default" in entries:
        return dict(entries["default"])
    raise KeyError(f"{path} has no entry for {env_id!r} and no 'default' entry")


def action_noise(noise_type: str | None, noise_std: float, action_dim: int) -> ActionNoise | None:
    """rl-zoo3's ``noise_type``/``noise_std`` as an SB3 action-noise object (``None``: no noise).

    :raises ValueError: for a noise type other than ``normal`` and ``ornstein-uhlenbeck``
    """
    if noise_type is None or noise_std <= 0:
        return None
    mean, sigma = np.zeros(action_dim), noise_std * np.ones(action_dim)
    if noise_type == "normal":
        return NormalActionNoise(mean, sigma)
    if noise_type == "ornstein-uhlenbeck":
        return OrnsteinUhlenbeckActionNoise(mean, sigma)
    raise ValueError(f"unknown noise_type {noise_type!r}: use 'normal' or 'ornstein-uhlenbeck'")


def model_kwargs(hyperparams: dict[str, Any], action_dim: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split an rl-zoo3 entry into the algorithm's keyword arguments and the rest.

    Converts ``noise_type``/``noise_std`` to ``action_noise``, evaluates ``policy_kwargs`` strings (with
    ``th``, ``nn`` and ``np`` in scope) and resolves ``env_wrapper`` (a name, a ``{name: kwargs}`` dict or a
    list of them) with rl-zoo3's own ``get_wrapper_class`` and schedule strings with its own preprocessing.

    :return: ``(kwargs, extra)`` where ``extra`` holds ``n_timesteps``, ``policy`` and ``env_wrapper``
    """
    from rl_zoo3.exp_manager import ExperimentManager
    from rl_zoo3.utils import get_wrapper_class

    params = ExperimentManager._preprocess_schedules(dict(hyperparams))
    extra: dict[str, Any] = {
        key: params.pop(key) for key in ("n_timesteps", "policy", "env_wrapper", "n_envs") if key in params
    }
    noise_type, noise_std = params.pop("noise_type", None), params.pop("noise_std", 0.1)
    if noise_type is not None:
        params["action_noise"] = action_noise(noise_type, noise_std, action_dim)
    if isinstance(params.get("policy_kwargs"), str):
        params["policy_kwargs"] = eval(params["policy_kwargs"], {"th": th, "nn": th.nn, "np": np, "dict": dict})
    if "env_wrapper" in extra:
        extra["env_wrapper"] = get_wrapper_class(extra)
    return params, extra
