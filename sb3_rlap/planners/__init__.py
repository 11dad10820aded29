"""Planner backends over the scaled action box, independent of Stable-Baselines3."""

from __future__ import annotations

import numpy as np

from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    Planner,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
)
from sb3_rlap.planners.pymoo_backend import PymooGAPlanner, PymooNSGA2Planner
from sb3_rlap.planners.torch_backend import TorchGAPlanner, TorchNSGA2Planner

PLANNER_BACKENDS = ("pymoo", "torch")


def make_mop_planner(backend: str, **kwargs) -> MultiObjectivePlanner:
    """NSGA-II planner of ``backend`` (see :class:`MultiObjectivePlanner` for ``kwargs``)."""
    if backend == "pymoo":
        return PymooNSGA2Planner(**kwargs)
    if backend == "torch":
        return TorchNSGA2Planner(**kwargs)
    raise ValueError(f"planner_backend must be one of {PLANNER_BACKENDS}, got {backend!r}")


def make_sop_planner(
    backend: str, action_dim: int, population_size: int, n_generations: int, objective_weights: np.ndarray
) -> SingleObjectivePlanner:
    """Single-objective GA planner of ``backend``."""
    if backend == "pymoo":
        return PymooGAPlanner(action_dim, population_size, n_generations, objective_weights)
    if backend == "torch":
        return TorchGAPlanner(action_dim, population_size, n_generations, objective_weights)
    raise ValueError(f"planner_backend must be one of {PLANNER_BACKENDS}, got {backend!r}")


__all__ = [
    "PLANNER_BACKENDS",
    "MultiObjectivePlanner",
    "PlanResult",
    "Planner",
    "PlanningModel",
    "SingleObjectivePlanner",
    "make_mop_planner",
    "make_sop_planner",
]
