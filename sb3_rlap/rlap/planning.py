"""The planner side of an RLAP class: which planner the dangerous states go to, RLAP-SOP's GA or RLAP-MOP's
NSGA-II (mixins; each implements :meth:`sb3_rlap.rlap.RLAP._make_planner`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import GymEnv

from sb3_rlap.common.policies import RewardModelPolicy
from sb3_rlap.planners import MOP_PLANNERS, SOP_PLANNERS, Planner
from sb3_rlap.rlap.rlap import RLAP


class SingleObjectivePlanning(RLAP):
    """RLAP-SOP (paper Algorithm 1): a GA maximising ``sum_i w_i R_i(s, a)`` over the reward model.

    The planner is built with ``action_dim``, ``population_size``, ``n_generations`` and ``objective_weights``
    (a :class:`sb3_rlap.planners.SingleObjectivePlanner`'s arguments), by ``planner_class`` if given.
    """

    def _make_planner(self) -> Planner:
        return self._build_planner(
            SOP_PLANNERS,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            objective_weights=self.objective_weights,
        )

    def _optimised_objectives(self) -> tuple[list[int], str]:
        weights = np.asarray(self.objective_weights)
        return [int(j) for j in np.flatnonzero(weights)], "give it the weight 0 in objective_weights"

    def _primary_objectives(self) -> tuple[list[int], str]:
        # The GA's fitness rests most on the objective of the largest weight, where one weight is the largest.
        magnitudes = np.abs(np.asarray(self.objective_weights, dtype=float))
        largest = np.flatnonzero(magnitudes == magnitudes.max())
        if len(largest) != 1:
            return [], ""
        return [int(largest[0])], "the largest weight in objective_weights"


class MultiObjectivePlanning(RLAP):
    """RLAP-MOP (paper Algorithm 2): NSGA-II maximising every planning objective, then a selection rule.

    The planner is built with ``action_dim``, ``population_size``, ``n_generations``, ``planning_objectives``,
    ``primary_objective``, ``n_candidates``, ``selection`` and ``objective_weights`` (a
    :class:`sb3_rlap.planners.MultiObjectivePlanner`'s arguments), by ``planner_class`` if given.

    :param planning_objectives: indices of the objectives NSGA-II maximises (``None``: all)
    :param primary_objective: index of the primary objective (of the selection rules)
    :param n_candidates: the paper's ``n``: size of the Q-filtered candidate set
    :param selection: how the executed action is chosen from the final population, one of
        ``"q_then_primary"`` (paper default), ``"q"``, ``"aggregate"``, ``"primary"``, ``"knee"``
        (see :func:`sb3_rlap.planners.selection.select_candidates`)
    :param kwargs: the arguments of :class:`sb3_rlap.rlap.RLAP` and of the SB3 algorithm
    """

    def __init__(
        self,
        policy: str | type[RewardModelPolicy],
        env: GymEnv | str,
        *,
        planning_objectives: list[int] | None = None,
        primary_objective: int = 0,
        n_candidates: int = 5,
        selection: str = "q_then_primary",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        self.planning_objectives = None if planning_objectives is None else [int(i) for i in planning_objectives]
        self.primary_objective = primary_objective
        self.n_candidates = n_candidates
        self.selection = selection
        if _init_setup_model:
            self._setup_model()

    def _all_planning_objectives(self) -> list[int]:
        assert self.reward_dim is not None
        return list(range(self.reward_dim)) if self.planning_objectives is None else self.planning_objectives

    def _make_planner(self) -> Planner:
        return self._build_planner(
            MOP_PLANNERS,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            planning_objectives=self._all_planning_objectives(),
            primary_objective=self.primary_objective,
            n_candidates=self.n_candidates,
            selection=self.selection,
            objective_weights=self.objective_weights,
        )

    def _optimised_objectives(self) -> tuple[list[int], str]:
        return self._all_planning_objectives(), "leave it out of planning_objectives"

    def _primary_objectives(self) -> tuple[list[int], str]:
        return [self.primary_objective], f"primary_objective={self.primary_objective}"
