"""The algorithms of this package and the SB3 bases they are compared with, in one place.

The package's exports (``sb3_rlap.RLAP_MOP``, ...), the API page of the algorithms, rl-zoo3's registration
(:mod:`sb3_rlap.experiments.zoo`), the benchmark's ``--algos`` and its report (labels, colours, order, the
t-test pairs) all read :data:`VARIANTS`. A new variant is its folder (``sb3_rlap/rlap_sop_td3/`` is one), its
``hyperparams/{name}.yml`` and one entry here.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

HYPERPARAMS_DIR = os.path.join(os.path.dirname(__file__), "hyperparams")


@dataclass(frozen=True)
class Variant:
    """One algorithm as the package, rl-zoo3 and the benchmark see it.

    :param name: its name for ``--algo`` / ``--algos``; its hyperparameters are ``hyperparams/{name}.yml``
    :param path: where its class is, ``"module:Class"``; classes of ``sb3_rlap`` are the package's exports
    :param label: its name in tables and figures
    :param color: its matplotlib colour in figures
    :param reference: the algorithm the benchmark compares it with (Welch t-test, Cohen's d, probability
        of improvement): RLAP-MOP on the same base; ``None`` for RLAP-MOP itself
    :param sampler: the name of its Optuna sampler in :mod:`sb3_rlap.experiments.samplers` for rl-zoo3's
        ``-optimize``; ``None`` for an algorithm rl-zoo3 already has (SB3's TD3 and SAC), which is then not
        registered and keeps rl-zoo3's sampler
    :param hyperparams: its rl-zoo3 hyperparameter file; ``None``: the package's ``hyperparams/{name}.yml``
    """

    name: str
    path: str
    label: str
    color: str
    reference: str | None = None
    sampler: str | None = None
    hyperparams: str | None = None

    @property
    def class_name(self) -> str:
        return self.path.partition(":")[2]

    @property
    def exported(self) -> bool:
        """Whether it is this package's class (exported as ``sb3_rlap.{class_name}``), not one of SB3's."""
        return self.path.startswith("sb3_rlap.")

    @property
    def cls(self) -> type[BaseAlgorithm]:
        """The class (its module imported on first use)."""
        module, _, name = self.path.partition(":")
        return getattr(importlib.import_module(module), name)

    @property
    def hyperparams_file(self) -> str:
        """Its hyperparameter file (rl-zoo3's format)."""
        return self.hyperparams or os.path.join(HYPERPARAMS_DIR, f"{self.name}.yml")


# In the order of the benchmark's tables and figures: each base, its RLAP-SOP, its RLAP-MOP.
VARIANTS: dict[str, Variant] = {
    entry.name: entry
    for entry in (
        # ``ddpg`` is the paper's baseline (SB3's DDPG plus an actor learning rate); it replaces SB3's DDPG in rl-zoo3.
        Variant(
            "ddpg", "sb3_rlap.ddpg_baseline:DDPGBaseline", "DDPG", "tab:blue", "rlap_mop", "sample_ddpg_baseline_params"
        ),
        Variant(
            "rlap_sop", "sb3_rlap.rlap_sop:RLAP_SOP", "RLAP-SOP", "tab:orange", "rlap_mop", "sample_rlap_sop_params"
        ),
        Variant("rlap_mop", "sb3_rlap.rlap_mop:RLAP_MOP", "RLAP-MOP", "tab:green", None, "sample_rlap_mop_params"),
        Variant("td3", "stable_baselines3:TD3", "TD3", "tab:purple", "rlap_mop_td3"),
        Variant(
            "rlap_sop_td3",
            "sb3_rlap.rlap_sop_td3:RLAP_SOP_TD3",
            "RLAP-SOP (TD3)",
            "tab:olive",
            "rlap_mop_td3",
            "sample_rlap_sop_params",
        ),
        Variant(
            "rlap_mop_td3",
            "sb3_rlap.rlap_mop_td3:RLAP_MOP_TD3",
            "RLAP-MOP (TD3)",
            "tab:red",
            None,
            "sample_rlap_mop_params",
        ),
        Variant("sac", "stable_baselines3:SAC", "SAC", "tab:brown", "rlap_mop_sac"),
        Variant(
            "rlap_mop_sac",
            "sb3_rlap.rlap_mop_sac:RLAP_MOP_SAC",
            "RLAP-MOP (SAC)",
            "tab:pink",
            None,
            "sample_rlap_mop_sac_params",
        ),
    )
}


def exported_variants() -> dict[str, Variant]:
    """The entries whose classes are this package's exports, by class name."""
    return {entry.class_name: entry for entry in VARIANTS.values() if entry.exported}
