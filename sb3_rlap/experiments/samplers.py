"""Optuna search spaces for rl-zoo3's ``-optimize``: one sampler per algorithm of this package.

Samplers return constructor keyword arguments; :func:`convert_rlap_params` maps a finished trial's raw
``trial.params`` to the same keyword arguments (rl-zoo3 uses it for ``--trial-id``). Which algorithm
takes which sampler is in :mod:`sb3_rlap.registry`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch as th

from sb3_rlap.experiments.hyperparams import action_noise

if TYPE_CHECKING:
    import optuna

# Network choices: rl-zoo3's off-policy ones plus the paper's single hidden layer of 50 units.
NET_ARCHS: dict[str, list[int]] = {"paper": [50], "small": [64, 64], "medium": [256, 256], "big": [400, 300]}
# Sampled because a sampled ``policy_kwargs`` replaces the YAML's, which holds the paper's RMSprop.
OPTIMIZERS: dict[str, type[th.optim.Optimizer]] = {"rmsprop": th.optim.RMSprop, "adam": th.optim.Adam}


def _sample_ddpg_space(trial: optuna.Trial, noise: bool = True) -> dict[str, Any]:
    """rl-zoo3's DDPG/TD3 space (same names and ranges), the paper's net and optimiser, and the actor's lr;
    without ``noise`` rl-zoo3's SAC space plus the same additions."""
    params: dict[str, Any] = {
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 0.0001, 0.03, log=True),
        "batch_size_pow": trial.suggest_int("batch_size_pow", 2, 11),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 0.002, log=True),
        "actor_learning_rate": trial.suggest_float("actor_learning_rate", 1e-5, 0.002, log=True),
        "train_freq": trial.suggest_int("train_freq", 1, 10),
        "tau": trial.suggest_float("tau", 0.001, 0.08, log=True),
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCHS)),
        "optimizer": trial.suggest_categorical("optimizer", list(OPTIMIZERS)),
    }
    if noise:
        params["noise_type"] = trial.suggest_categorical("noise_type", ["ornstein-uhlenbeck", "normal", None])
        params["noise_std"] = trial.suggest_float("noise_std", 0, 0.5)
    trial.set_user_attr("gamma", 1 - params["one_minus_gamma"])
    trial.set_user_attr("batch_size", 2 ** params["batch_size_pow"])
    return params


#: The sampled settings that go to the planner (``planner_kwargs``).
PLANNER_KEYS = ("population_size", "n_generations", "n_candidates")


def _sample_planner_space(trial: optuna.Trial) -> dict[str, Any]:
    """The planner's and the imitation term's parameters, shared by RLAP-SOP and RLAP-MOP."""
    return {
        # Planning cost grows with population_size * n_generations: keep the top of the range usable.
        "population_size": trial.suggest_categorical("population_size", [20, 30, 50, 100]),
        "n_generations": trial.suggest_categorical("n_generations", [5, 10, 20, 40]),
        "danger_fraction": trial.suggest_float("danger_fraction", 0.5, 0.95),
        # 0 switches the imitation pull off (it can hurt with a fast actor).
        "msd_coef": trial.suggest_categorical("msd_coef", [0.0, 0.1, 0.3, 1.0]),
        "msd_coef_growth": trial.suggest_float("msd_coef_growth", 1e-5, 1e-2, log=True),
        "planned_batch_size": trial.suggest_categorical("planned_batch_size", [16, 32, 64, 128, 256]),
    }


def convert_rlap_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """Map raw Optuna parameters (``trial.params``) to keyword arguments of the RLAP algorithms.

    Noise stays as rl-zoo3's ``noise_type``/``noise_std`` keys (rl-zoo3 builds the noise object once
    it knows the action size); "no noise" becomes ``normal`` with ``noise_std = 0``, which rl-zoo3
    can express (a ``None`` noise type would reach the constructor).

    :param sampled_params: raw parameters as :func:`sample_rlap_mop_params` and friends suggest them
    :return: keyword arguments (plus ``noise_type``/``noise_std``)
    """
    params = dict(sampled_params)
    if "one_minus_gamma" in params:
        params["gamma"] = 1 - params.pop("one_minus_gamma")
    if "batch_size_pow" in params:
        params["batch_size"] = 2 ** params.pop("batch_size_pow")
    if "train_freq" in params:
        # One gradient step per env step, as rl-zoo3 does for DDPG/TD3.
        params["gradient_steps"] = params["train_freq"]
    policy_kwargs: dict[str, Any] = {}
    if "net_arch" in params:
        policy_kwargs["net_arch"] = NET_ARCHS[params.pop("net_arch")]
    if "optimizer" in params:
        policy_kwargs["optimizer_class"] = OPTIMIZERS[params.pop("optimizer")]
    if policy_kwargs:
        params["policy_kwargs"] = policy_kwargs
    if "noise_type" in params and params["noise_type"] is None:
        params.update(noise_type="normal", noise_std=0.0)
    planner_kwargs = {key: params.pop(key) for key in PLANNER_KEYS if key in params}
    if planner_kwargs:
        params["planner_kwargs"] = planner_kwargs
    return params


def _with_action_noise(params: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Replace ``noise_type``/``noise_std`` with the ``action_noise`` object (``None``: no noise)."""
    noise_type, noise_std = params.pop("noise_type", None), params.pop("noise_std", 0.0)
    # Set explicitly, so that "no noise" overrides the YAML's noise instead of silently keeping it.
    params["action_noise"] = action_noise(noise_type, noise_std, n_actions)
    return params


def sample_ddpg_baseline_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """Sampler for the DDPG baseline: rl-zoo3's DDPG/TD3 space plus ``actor_learning_rate`` and the optimiser.

    :param trial: the Optuna trial
    :param n_actions: action dimension (for the noise object)
    :param n_envs: number of training envs (unused)
    :param additional_args: rl-zoo3's extra arguments (unused: no HER here)
    :return: keyword arguments for :class:`sb3_rlap.DDPGBaseline`
    """
    return _with_action_noise(convert_rlap_params(_sample_ddpg_space(trial)), n_actions)


def sample_rlap_sop_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """Sampler for RLAP-SOP (and RLAP-SOP on TD3): the DDPG baseline's space plus the planner's.

    :param trial: the Optuna trial
    :param n_actions: action dimension (for the noise object)
    :param n_envs: number of training envs (unused)
    :param additional_args: rl-zoo3's extra arguments (unused)
    :return: keyword arguments for :class:`sb3_rlap.RLAP_SOP` or :class:`sb3_rlap.RLAP_SOP_TD3`
    """
    raw = {**_sample_ddpg_space(trial), **_sample_planner_space(trial)}
    return _with_action_noise(convert_rlap_params(raw), n_actions)


def sample_rlap_mop_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """Sampler for RLAP-MOP (and RLAP-MOP on TD3): RLAP-SOP's space plus ``n_candidates``.

    :param trial: the Optuna trial
    :param n_actions: action dimension (for the noise object)
    :param n_envs: number of training envs (unused)
    :param additional_args: rl-zoo3's extra arguments (unused)
    :return: keyword arguments for :class:`sb3_rlap.RLAP_MOP` or :class:`sb3_rlap.RLAP_MOP_TD3`
    """
    raw = {**_sample_ddpg_space(trial), **_sample_mop_space(trial)}
    return _with_action_noise(convert_rlap_params(raw), n_actions)


def sample_rlap_mop_sac_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """Sampler for RLAP-MOP on SAC: rl-zoo3's SAC space (no action noise: SAC explores by its entropy), the
    actor's lr and optimiser, and RLAP-MOP's planner space.

    :param trial: the Optuna trial
    :param n_actions: action dimension (unused)
    :param n_envs: number of training envs (unused)
    :param additional_args: rl-zoo3's extra arguments (unused)
    :return: keyword arguments for :class:`sb3_rlap.RLAP_MOP_SAC`
    """
    return convert_rlap_params({**_sample_ddpg_space(trial, noise=False), **_sample_mop_space(trial)})


def _sample_mop_space(trial: optuna.Trial) -> dict[str, Any]:
    """The planner's space plus ``n_candidates`` (the paper's n)."""
    # A fixed range below the smallest population (20): the search space stays static for TPE.
    return {**_sample_planner_space(trial), "n_candidates": trial.suggest_int("n_candidates", 1, 10)}
