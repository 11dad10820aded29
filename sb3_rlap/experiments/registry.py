"""The registry's algorithms (:data:`sb3_rlap.registry.VARIANTS`) as ``sb3-rlap train / enjoy / benchmark``
see them: rl-zoo3's registration (:mod:`sb3_rlap.experiments.zoo`), the benchmark (its ``--algos``,
hyperparameter files and t-test pairs) and its report (labels, colours, order) read :data:`REGISTRY`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_rlap.experiments import samplers
from sb3_rlap.registry import VARIANTS, Variant

#: The package's registry itself: an entry added there is known here.
REGISTRY: dict[str, Variant] = VARIANTS


def sampler_of(entry: Variant) -> Callable[..., dict[str, Any]] | None:
    """The entry's Optuna sampler for rl-zoo3's ``-optimize`` (``None`` for rl-zoo3's own algorithms)."""
    return getattr(samplers, entry.sampler) if entry.sampler is not None else None


def zoo_algorithms() -> dict[str, Variant]:
    """The entries registered with rl-zoo3: this package's classes (those with a sampler)."""
    return {name: entry for name, entry in REGISTRY.items() if entry.sampler is not None}


def algorithms() -> dict[str, type[BaseAlgorithm]]:
    """The algorithms of this package by their rl-zoo3 names (``ddpg`` is the paper's baseline)."""
    return {name: entry.cls for name, entry in zoo_algorithms().items()}


def benchmark_algorithms() -> dict[str, type[BaseAlgorithm]]:
    """Everything the benchmark can train: this package's algorithms and SB3's TD3 and SAC."""
    return {name: entry.cls for name, entry in REGISTRY.items()}
