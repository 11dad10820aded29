"""RLAP-MOP: DDPG with multi-objective planning (Pan et al. 2019, Algorithm 2)."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3 import DDPG
from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.rlap import MultiObjectivePlanning, TD3Updates

SelfRLAP_MOP = TypeVar("SelfRLAP_MOP", bound="RLAP_MOP")


class RLAP_MOP(MultiObjectivePlanning, TD3Updates, DDPG):
    """DDPG whose actions near the state bounds come from NSGA-II over the learned reward model
    (maximising every planning objective at once), filtered by the critic and chosen by a rule,
    and whose actor also learns from them.

    Arguments: those of SB3's ``DDPG``, of :class:`sb3_rlap.rlap.RLAP` (the planning, the reward
    model, the MSD term, ``actor_learning_rate``) and of :class:`sb3_rlap.rlap.MultiObjectivePlanning`
    (``planning_objectives``, ``primary_objective``, ``n_candidates``, ``selection``).
    """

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
