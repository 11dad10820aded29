"""RLAP-SOP: RLAP with single-objective planning (Pan et al. 2019, Algorithm 1)."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.common.planners import SingleObjectivePlanner, make_sop_planner
from sb3_rlap.common.rlap import RLAP

SelfRLAP_SOP = TypeVar("SelfRLAP_SOP", bound="RLAP_SOP")


class RLAP_SOP(RLAP):
    """DDPG whose actions near the state bounds come from a GA maximising ``sum_i w_i R_i(s, a)``
    over the learned reward model (``w = objective_weights``), and whose actor also learns from them.

    Arguments: those of :class:`sb3_rlap.common.rlap.RLAP`.
    """

    def _make_planner(self) -> SingleObjectivePlanner:
        return make_sop_planner(
            self.planner_backend,
            action_dim=self.action_space.shape[0],  # type: ignore[index]
            population_size=self.population_size,
            n_generations=self.n_generations,
            objective_weights=self.objective_weights,  # type: ignore[arg-type]
        )

    def learn(
        self: SelfRLAP_SOP,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RLAP_SOP",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRLAP_SOP:
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
