"""RLAP-MOP: RLAP with multi-objective planning (Pan et al. 2019, Algorithm 2)."""

from __future__ import annotations

from typing import Any, TypeVar

from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_rlap.common.planners import MultiObjectivePlanner, make_mop_planner
from sb3_rlap.common.policies import RLAPPolicy
from sb3_rlap.common.rlap import RLAP
from sb3_rlap.common.selection import validate_selection

SelfRLAP_MOP = TypeVar("SelfRLAP_MOP", bound="RLAP_MOP")


class RLAP_MOP(RLAP):
    """DDPG whose actions near the state bounds come from NSGA-II over the learned reward model
    (maximising every planning objective at once), filtered by the critic and chosen by a rule,
    and whose actor also learns from them.

    Arguments: those of :class:`sb3_rlap.common.rlap.RLAP`, plus:

    :param planning_objectives: indices of the objectives NSGA-II maximises (``None``: all)
    :param n_candidates: the paper's ``n``: size of the Q-filtered candidate set
    :param selection: how the executed action is chosen from the final population, one of
        ``"q_then_primary"`` (paper default), ``"q"``, ``"aggregate"``, ``"primary"``, ``"knee"``
        (see :func:`sb3_rlap.common.selection.select_candidates`)
    """

    def __init__(
        self,
        policy: str | type[RLAPPolicy],
        env: GymEnv | str,
        planning_objectives: list[int] | None = None,
        n_candidates: int = 5,
        selection: str = "q_then_primary",
        **kwargs: Any,
    ) -> None:
        self.planning_objectives = None if planning_objectives is None else [int(i) for i in planning_objectives]
        self.n_candidates = n_candidates
        self.selection = validate_selection(selection)
        super().__init__(policy, env, **kwargs)

    def _validate_planner_args(self) -> None:
        super()._validate_planner_args()
        m = self.reward_dim
        assert m is not None
        if self.planning_objectives is None:
            self.planning_objectives = list(range(m))
        bad = [i for i in self.planning_objectives if not 0 <= i < m]
        if bad or not self.planning_objectives or len(set(self.planning_objectives)) != len(self.planning_objectives):
            raise ValueError(
                f"planning_objectives must be distinct indices in [0, reward_dim={m}), got {self.planning_objectives}"
            )
        if not 1 <= self.n_candidates <= self.population_size:
            raise ValueError(
                f"n_candidates must be in [1, population_size={self.population_size}], got {self.n_candidates}"
            )

    def _make_planner(self) -> MultiObjectivePlanner:
        return make_mop_planner(
            self.planner_backend,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            planning_objectives=self.planning_objectives,
            primary_objective=self.primary_objective,
            n_candidates=self.n_candidates,
            selection=self.selection,
            objective_weights=self.objective_weights,
        )

    def learn(
        self: SelfRLAP_MOP,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RLAP_MOP",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRLAP_MOP:
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
