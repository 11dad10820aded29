"""The planner side of an RLAP class: which planner the dangerous states go to, RLAP-SOP's GA or RLAP-MOP's
NSGA-II, and its settings' defaults (mixins; each implements :meth:`sb3_rlap.rlap.RLAP._planner_arguments`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from sb3_rlap.planners import MOP_PLANNERS, SOP_PLANNERS, Planner
from sb3_rlap.rlap.rlap import RLAP


class SingleObjectivePlanning(RLAP):
    """RLAP-SOP (paper Algorithm 1): a GA maximising ``sum_i w_i R_i(s, a)`` over the reward model.

    :param planner_kwargs: the GA's settings, each with its default: ``population_size`` (50, the paper's ``N``),
        ``n_generations`` (20 per search), ``objective_weights`` (``None``: ones; ``w``, one weight per objective),
        ``warm_generations`` (``None``: every search afresh; an integer resumes, during training, an env's search
        from its previous planned step's final population for that many generations)
    """

    planner_classes: ClassVar[Mapping[str, type[Planner]]] = SOP_PLANNERS
    planner_defaults: ClassVar[Mapping[str, Any]] = dict(population_size=50, n_generations=20, objective_weights=None)

    def _planner_arguments(self) -> dict[str, Any]:
        arguments = dict(self.planner_defaults)
        arguments.update((key, value) for key, value in self.planner_kwargs.items() if key != "warm_generations")
        arguments["objective_weights"] = _weights(arguments["objective_weights"], self.reward_dim)
        return arguments

    def _optimised_objectives(self) -> tuple[list[int], str]:
        weights = self._planner_arguments()["objective_weights"]
        return [int(j) for j in np.flatnonzero(weights)], "give it the weight 0 in objective_weights"

    def _primary_objectives(self) -> tuple[list[int], str]:
        # The GA's fitness rests most on the objective of the largest weight, where one weight is the largest.
        magnitudes = np.abs(self._planner_arguments()["objective_weights"])
        largest = np.flatnonzero(magnitudes == magnitudes.max())
        if len(largest) != 1:
            return [], ""
        return [int(largest[0])], "the largest weight in objective_weights"


class MultiObjectivePlanning(RLAP):
    """RLAP-MOP (paper Algorithm 2): NSGA-II maximising every planning objective, then a selection rule.

    :param planner_kwargs: NSGA-II's settings, each with its default: ``population_size`` (50, the paper's ``N``),
        ``n_generations`` (20 per search), ``planning_objectives`` (``None``: all; the objectives NSGA-II
        maximises), ``primary_objective`` (0), ``n_candidates`` (5, the paper's ``n``: the Q-filtered set),
        ``selection`` (``"q_then_primary"``, the paper's; or ``"q"``, ``"aggregate"``, ``"primary"``, ``"knee"``:
        :func:`~sb3_rlap.planners.selection.select_candidates`), ``objective_weights`` (``None``: ones; the
        ``"aggregate"`` rule's), ``warm_generations`` (``None``: every search afresh; an integer resumes, during
        training, an env's search from its previous planned step's final population for that many generations)
    """

    planner_classes: ClassVar[Mapping[str, type[Planner]]] = MOP_PLANNERS
    planner_defaults: ClassVar[Mapping[str, Any]] = dict(
        population_size=50,
        n_generations=20,
        planning_objectives=None,
        primary_objective=0,
        n_candidates=5,
        selection="q_then_primary",
        objective_weights=None,
    )

    def _planner_arguments(self) -> dict[str, Any]:
        arguments = dict(self.planner_defaults)
        arguments.update((key, value) for key, value in self.planner_kwargs.items() if key != "warm_generations")
        assert self.reward_dim is not None
        objectives = arguments["planning_objectives"]
        arguments["planning_objectives"] = (
            list(range(self.reward_dim)) if objectives is None else [int(i) for i in objectives]
        )
        arguments["objective_weights"] = _weights(arguments["objective_weights"], self.reward_dim)
        return arguments

    def _optimised_objectives(self) -> tuple[list[int], str]:
        return self._planner_arguments()["planning_objectives"], "leave it out of planning_objectives"

    def _primary_objectives(self) -> tuple[list[int], str]:
        primary = self._planner_arguments()["primary_objective"]
        return [primary], f"primary_objective={primary}"


def _weights(weights: np.ndarray | list | None, reward_dim: int | None) -> np.ndarray:
    """``objective_weights`` as an array of one weight per objective (``None``: ones)."""
    assert reward_dim is not None
    resolved = np.ones(reward_dim) if weights is None else np.asarray(weights, dtype=float)
    if resolved.shape != (reward_dim,):
        raise ValueError(
            f"planner_kwargs['objective_weights'] must have one weight per objective, shape ({reward_dim},), got "
            f"{resolved.shape}"
        )
    return resolved
