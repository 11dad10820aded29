"""rl-zoo3 integration: RLAP-SOP, RLAP-MOP and the paper's DDPG baseline as rl-zoo3 algorithms.

``sb3-rlap train`` / ``sb3-rlap enjoy`` call :func:`register_with_rl_zoo3` and then run rl-zoo3's own
``train()`` / ``enjoy()``, so every rl-zoo3 flag works. Scripts that drive rl-zoo3 themselves call it
once before using rl-zoo3::

    from sb3_rlap.experiments.zoo import register_with_rl_zoo3

    register_with_rl_zoo3()
    from rl_zoo3.train import train

    train()  # reads sys.argv, e.g. --algo rlap_mop --env sb3_rlap/MOCartPole-v0

What registration changes in rl-zoo3 (for the running process only):

- ``rl_zoo3.ALGOS`` (the dict that ``rl_zoo3.train``, ``rl_zoo3.exp_manager`` and ``rl_zoo3.enjoy``
  share) gains ``rlap_mop``, ``rlap_sop`` and ``ddpg`` = :class:`sb3_rlap.DDPGBaseline`, which
  *replaces* SB3's ``DDPG``: the paper's baseline needs separate actor and critic learning rates,
  which SB3's ``DDPG`` cannot take (pass ``override_ddpg=False`` to keep SB3's);
- ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER`` / ``HYPERPARAMS_CONVERTER`` gain this module's
  Optuna samplers and converters for the same three names;
- without ``--conf-file``, the hyperparameters of these algorithms come from this package's
  ``hyperparams/{algo}.yml`` (installed as package data, so any working directory and a
  non-editable install work), by a small wrapper around ``ExperimentManager.__init__``. For
  ``ddpg`` and an env that our ``ddpg.yml`` has no entry for, rl-zoo3's own ``ddpg.yml`` is used if
  it has one (``--env Pendulum-v1`` keeps working);
- the ``sb3_rlap/*`` Gymnasium envs are registered (importing ``sb3_rlap`` does that too, so
  ``--gym-packages sb3_rlap`` also works).

Samplers return constructor keyword arguments; converters map a finished trial's raw
``trial.params`` to the same keyword arguments (rl-zoo3 uses them for ``--trial-id``).
"""

from __future__ import annotations

import functools
import inspect
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch as th
import yaml

from sb3_rlap.envs import register_envs
from sb3_rlap.experiments.hyperparams import HYPERPARAMS_DIR, action_noise, algorithms, baseline_algorithms

if TYPE_CHECKING:
    import optuna

# Network choices: rl-zoo3's off-policy ones plus the paper's single hidden layer of 50 units.
NET_ARCHS: dict[str, list[int]] = {"paper": [50], "small": [64, 64], "medium": [256, 256], "big": [400, 300]}
# Sampled because a sampled ``policy_kwargs`` replaces the YAML's, which holds the paper's RMSprop.
OPTIMIZERS: dict[str, type[th.optim.Optimizer]] = {"rmsprop": th.optim.RMSprop, "adam": th.optim.Adam}

# Algorithms whose default hyperparameter file is ours (filled by register_with_rl_zoo3).
_OUR_CONFIG_ALGOS: set[str] = set()


# ------------------------------------------------------------------------------ Optuna search spaces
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


def _sample_planner_space(trial: optuna.Trial) -> dict[str, Any]:
    """The planner's and the imitation term's parameters, shared by RLAP-SOP and RLAP-MOP."""
    return {
        # Planning cost grows with population_size * n_generations: keep the top of the range usable.
        "population_size": trial.suggest_categorical("population_size", [20, 30, 50, 100]),
        "n_generations": trial.suggest_categorical("n_generations", [5, 10, 20, 40]),
        "danger_fraction": trial.suggest_float("danger_fraction", 0.5, 0.95),
        # 0 switches the imitation pull off (SPEC section 1: it can hurt with a fast actor).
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
    if "n_candidates" in params and "population_size" in params:
        params["n_candidates"] = min(params["n_candidates"], params["population_size"])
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
    """Sampler for RLAP-SOP: the DDPG baseline's space plus the planner's.

    :param trial: the Optuna trial
    :param n_actions: action dimension (for the noise object)
    :param n_envs: number of training envs (unused)
    :param additional_args: rl-zoo3's extra arguments (unused)
    :return: keyword arguments for :class:`sb3_rlap.RLAP_SOP`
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


SAMPLERS = {
    "rlap_mop": sample_rlap_mop_params,
    "rlap_sop": sample_rlap_sop_params,
    "rlap_mop_td3": sample_rlap_mop_params,
    "rlap_mop_sac": sample_rlap_mop_sac_params,
    "ddpg": sample_ddpg_baseline_params,
}
CONVERTERS = {name: convert_rlap_params for name in SAMPLERS}


# ---------------------------------------------------------------------------------- default configs
def _zoo_hyperparams_dir() -> Path:
    """Where rl-zoo3 looks for its own ``hyperparams/`` (the same rule as its ``ExperimentManager``)."""
    import rl_zoo3.exp_manager

    package = Path(rl_zoo3.exp_manager.__file__).parent
    return package / "hyperparams" if (package / "hyperparams").is_dir() else package.parent / "hyperparams"


def _has_entry(path: str | Path, env_id: str) -> bool:
    try:
        with open(path) as file:
            entries = yaml.safe_load(file) or {}
    except OSError:
        return False
    return env_id in entries


def default_config_file(algo: str, env_id: str) -> str | None:
    """The hyperparameter file that ``sb3-rlap train`` reads without ``--conf-file``.

    :param algo: rl-zoo3 algorithm name
    :param env_id: Gymnasium env id
    :return: this package's ``{algo}.yml`` for the registered algorithms (for ``ddpg``, rl-zoo3's own
        file where only that one has an entry for ``env_id``); ``None`` for other algorithms
    """
    if algo not in _OUR_CONFIG_ALGOS:
        return None
    ours = os.path.join(HYPERPARAMS_DIR, f"{algo}.yml")
    if not _has_entry(ours, env_id):
        zoo = _zoo_hyperparams_dir() / f"{algo}.yml"
        if _has_entry(zoo, env_id):
            return str(zoo)
    return ours


def _patch_default_config(manager_cls: type) -> None:
    """Make ``manager_cls.__init__`` default ``config`` to :func:`default_config_file` (idempotent)."""
    original = getattr(manager_cls, "__init__")  # noqa: B009  (mypy refuses __init__ read off a class object)
    if getattr(original, "_sb3_rlap_default_config", False):
        return
    signature = inspect.signature(original)

    @functools.wraps(original)
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        bound = signature.bind(self, *args, **kwargs)
        if bound.arguments.get("config") is None:
            config = default_config_file(bound.arguments["algo"], str(bound.arguments["env_id"]))
            if config is not None:
                bound.arguments["config"] = config
        original(*bound.args, **bound.kwargs)

    __init__._sb3_rlap_default_config = True  # type: ignore[attr-defined]
    setattr(manager_cls, "__init__", __init__)  # noqa: B010  (as above)


def _update_everywhere(name: str, canonical: dict[str, Any], entries: dict[str, Any]) -> None:
    """Update ``canonical`` and any other dict that a loaded rl-zoo3 module binds to ``name``.

    rl-zoo3's modules import the same dict objects (``from rl_zoo3.utils import ALGOS``), so updating
    in place reaches them all; the loop guards against a module that ever holds a copy.
    """
    canonical.update(entries)
    for module_name, module in list(sys.modules.items()):
        if module_name.split(".")[0] != "rl_zoo3" or module is None:
            continue
        bound = getattr(module, name, None)
        if isinstance(bound, dict) and bound is not canonical:
            bound.update(entries)


# ------------------------------------------------------------------------------------ registration
def register_with_rl_zoo3(override_ddpg: bool = True) -> None:
    """Register RLAP-SOP, RLAP-MOP (on DDPG, TD3 and SAC) and the DDPG baseline, their samplers,
    hyperparameter files and envs.

    Idempotent; affects the running process only. See the module docstring for what changes.

    :param override_ddpg: register :class:`sb3_rlap.DDPGBaseline` as ``ddpg`` (replacing SB3's
        ``DDPG``, with its sampler and this package's ``ddpg.yml``); ``False`` leaves rl-zoo3's
        ``ddpg`` untouched
    """
    try:
        import rl_zoo3
        import rl_zoo3.exp_manager
        import rl_zoo3.hyperparams_opt
    except ImportError as error:
        raise ImportError(
            f"sb3_rlap's rl-zoo3 integration needs rl-zoo3 and optuna: pip install 'sb3_rlap[experiments]' ({error})"
        ) from error

    register_envs()
    ours = algorithms()
    if not override_ddpg:
        del ours["ddpg"]
    _update_everywhere("ALGOS", rl_zoo3.ALGOS, ours)
    _update_everywhere(
        "HYPERPARAMS_SAMPLER", rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER, {k: SAMPLERS[k] for k in ours}
    )
    _update_everywhere(
        "HYPERPARAMS_CONVERTER", rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER, {k: CONVERTERS[k] for k in ours}
    )
    # SB3's own TD3 and SAC stay rl-zoo3's; only their entries for this package's envs come from our files.
    _OUR_CONFIG_ALGOS.update(ours, baseline_algorithms())
    _patch_default_config(rl_zoo3.exp_manager.ExperimentManager)


__all__ = [
    "convert_rlap_params",
    "default_config_file",
    "register_with_rl_zoo3",
    "sample_ddpg_baseline_params",
    "sample_rlap_mop_params",
    "sample_rlap_mop_sac_params",
    "sample_rlap_sop_params",
]
