"""Which planner RLAP hands the dangerous states to: RLAP-SOP's GA or RLAP-MOP's NSGA-II (mixins)."""

from __future__ import annotations

from typing import Any

from sb3_rlap.planners import MultiObjectivePlanner, SingleObjectivePlanner, make_mop_planner, make_sop_planner
from sb3_rlap.rlap.rlap import RLAP


class SingleObjectivePlanning(RLAP):
    """RLAP-SOP (paper Algorithm 1): a GA maximising ``sum_i w_i R_i(s, a)`` over the reward model."""

    def _make_planner(self) -> SingleObjectivePlanner:
        return make_sop_planner(
            self.planner_backend,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            objective_weights=self.objective_weights,  # type: ignore[arg-type]
        )


class MultiObjectivePlanning(RLAP):
    """RLAP-MOP (paper Algorithm 2): NSGA-II maximising every planning objective, then a selection rule.

    :param planning_objectives: indices of the objectives NSGA-II maximises (``None``: all)
    :param primary_objective: index of the primary objective (of the selection rules)
    :param n_candidates: the paper's ``n``: size of the Q-filtered candidate set
    :param selection: how the executed action is chosen from the final population, one of
        ``"q_then_primary"`` (paper default), ``"q"``, ``"aggregate"``, ``"primary"``, ``"knee"``
        (see :func:`sb3_rlap.planners.selection.select_candidates`)
    """

    def __init__(
        self,
        *args: Any,
        planning_objectives: list[int] | None = None,
        primary_objective: int = 0,
        n_candidates: int = 5,
        selection: str = "q_then_primary",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, _init_setup_model=False, **kwargs)
        self.planning_objectives = None if planning_objectives is None else [int(i) for i in planning_objectives]
        self.primary_objective = primary_objective
        self.n_candidates = n_candidates
        self.selection = selection
        if _init_setup_model:
            self._setup_model()

    def _make_planner(self) -> MultiObjectivePlanner:
        assert self.reward_dim is not None
        return make_mop_planner(
            self.planner_backend,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            planning_objectives=list(range(self.reward_dim))
            if self.planning_objectives is None
            else self.planning_objectives,
            primary_objective=self.primary_objective,
            n_candidates=self.n_candidates,
            selection=self.selection,
            objective_weights=self.objective_weights,
        )
