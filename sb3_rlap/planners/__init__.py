"""Planner backends over the scaled action box, independent of Stable-Baselines3."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    Planner,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
)
from sb3_rlap.planners.pymoo_backend import PymooGAPlanner, PymooNSGA2Planner
from sb3_rlap.planners.torch_backend import TorchGAPlanner, TorchNSGA2Planner

P = TypeVar("P", bound=Planner)

#: The built-in planners of each ``planner_backend``: RLAP-MOP's NSGA-II and RLAP-SOP's GA.
MOP_PLANNERS: dict[str, type[MultiObjectivePlanner]] = {"pymoo": PymooNSGA2Planner, "torch": TorchNSGA2Planner}
SOP_PLANNERS: dict[str, type[SingleObjectivePlanner]] = {"pymoo": PymooGAPlanner, "torch": TorchGAPlanner}
PLANNER_BACKENDS = tuple(MOP_PLANNERS)


def backend_planner(backend: str, planners: Mapping[str, type[P]]) -> type[P]:
    """The planner class of ``backend`` among ``planners`` (:data:`MOP_PLANNERS` or :data:`SOP_PLANNERS`).

    :raises ValueError: an unknown backend
    """
    if backend not in planners:
        raise ValueError(f"planner_backend must be one of {tuple(planners)}, got {backend!r}")
    return planners[backend]


__all__ = [
    "MOP_PLANNERS",
    "PLANNER_BACKENDS",
    "SOP_PLANNERS",
    "MultiObjectivePlanner",
    "PlanResult",
    "Planner",
    "PlanningModel",
    "SingleObjectivePlanner",
    "backend_planner",
]
