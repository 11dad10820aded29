"""The algorithms that ``sb3-rlap train / enjoy / benchmark`` know, in one place.

rl-zoo3's registration (:mod:`sb3_rlap.experiments.zoo`), the benchmark (its ``--algos``, hyperparameter
files and t-test pairs) and its report (labels, colours, order) all read :data:`REGISTRY`. Adding a
variant is its folder (``sb3_rlap/rlap_sop_td3/`` is one), its ``hyperparams/{name}.yml`` and one entry
here.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stable_baselines3 import SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3, RLAP_SOP, RLAP_SOP_TD3, DDPGBaseline
from sb3_rlap.experiments.hyperparams import HYPERPARAMS_DIR
from sb3_rlap.experiments.samplers import (
    sample_ddpg_baseline_params,
    sample_rlap_mop_params,
    sample_rlap_mop_sac_params,
    sample_rlap_sop_params,
)


@dataclass(frozen=True)
class Algorithm:
    """One algorithm as rl-zoo3 and the benchmark see it.

    :param name: its name for ``--algo`` / ``--algos``; its hyperparameters are ``hyperparams/{name}.yml``
    :param cls: the class
    :param label: its name in tables and figures
    :param color: its matplotlib colour in figures
    :param reference: the algorithm the benchmark compares it with (Welch t-test, Cohen's d, probability
        of improvement): RLAP-MOP on the same base; ``None`` for RLAP-MOP itself
    :param sampler: its Optuna sampler for rl-zoo3's ``-optimize``; ``None`` for an algorithm rl-zoo3
        already has (SB3's TD3 and SAC), which is then not registered and keeps rl-zoo3's sampler
    """

    name: str
    cls: type[BaseAlgorithm]
    label: str
    color: str
    reference: str | None = None
    sampler: Callable[..., dict[str, Any]] | None = None

    @property
    def hyperparams_file(self) -> str:
        """This package's hyperparameter file for the algorithm (rl-zoo3's format)."""
        return os.path.join(HYPERPARAMS_DIR, f"{self.name}.yml")


# In the order of the benchmark's tables and figures: each base, its RLAP-SOP, its RLAP-MOP.
REGISTRY: dict[str, Algorithm] = {
    entry.name: entry
    for entry in (
        # ``ddpg`` is the paper's baseline (SB3's DDPG plus an actor learning rate); it replaces SB3's DDPG in rl-zoo3.
        Algorithm("ddpg", DDPGBaseline, "DDPG", "tab:blue", "rlap_mop", sample_ddpg_baseline_params),
        Algorithm("rlap_sop", RLAP_SOP, "RLAP-SOP", "tab:orange", "rlap_mop", sample_rlap_sop_params),
        Algorithm("rlap_mop", RLAP_MOP, "RLAP-MOP", "tab:green", None, sample_rlap_mop_params),
        Algorithm("td3", TD3, "TD3", "tab:purple", "rlap_mop_td3"),
        Algorithm("rlap_sop_td3", RLAP_SOP_TD3, "RLAP-SOP (TD3)", "tab:olive", "rlap_mop_td3", sample_rlap_sop_params),
        Algorithm("rlap_mop_td3", RLAP_MOP_TD3, "RLAP-MOP (TD3)", "tab:red", None, sample_rlap_mop_params),
        Algorithm("sac", SAC, "SAC", "tab:brown", "rlap_mop_sac"),
        Algorithm("rlap_mop_sac", RLAP_MOP_SAC, "RLAP-MOP (SAC)", "tab:pink", None, sample_rlap_mop_sac_params),
    )
}


def zoo_algorithms() -> dict[str, Algorithm]:
    """The entries registered with rl-zoo3: this package's classes (those with a sampler)."""
    return {name: entry for name, entry in REGISTRY.items() if entry.sampler is not None}


def algorithms() -> dict[str, type[BaseAlgorithm]]:
    """The algorithms of this package by their rl-zoo3 names (``ddpg`` is the paper's baseline)."""
    return {name: entry.cls for name, entry in zoo_algorithms().items()}


def benchmark_algorithms() -> dict[str, type[BaseAlgorithm]]:
    """Everything the benchmark can train: this package's algorithms and SB3's TD3 and SAC."""
    return {name: entry.cls for name, entry in REGISTRY.items()}
