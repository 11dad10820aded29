"""Planner backends over the scaled action box, independent of Stable-Baselines3."""

from __future__ import annotations

from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    Planner,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
)
from sb3_rlap.planners.pymoo_backend import PymooGAPlanner, PymooNSGA2Planner
from sb3_rlap.planners.torch_backend import TorchGAPlanner, TorchNSGA2Planner

#: The built-in planners by ``planner=`` name: RLAP-MOP's NSGA-II and RLAP-SOP's GA.
MOP_PLANNERS: dict[str, type[MultiObjectivePlanner]] = {"pymoo": PymooNSGA2Planner, "torch": TorchNSGA2Planner}
SOP_PLANNERS: dict[str, type[SingleObjectivePlanner]] = {"pymoo": PymooGAPlanner, "torch": TorchGAPlanner}
PLANNER_NAMES = tuple(MOP_PLANNERS)


__all__ = [
    "MOP_PLANNERS",
    "PLANNER_NAMES",
    "SOP_PLANNERS",
    "MultiObjectivePlanner",
    "PlanResult",
    "Planner",
    "PlanningModel",
    "SingleObjectivePlanner",
]
