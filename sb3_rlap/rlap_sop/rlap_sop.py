"""RLAP-SOP: DDPG with single-objective planning (Pan et al. 2019, Algorithm 1)."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3 import DDPG
from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.rlap import SingleObjectivePlanning, TD3Updates

SelfRLAP_SOP = TypeVar("SelfRLAP_SOP", bound="RLAP_SOP")


class RLAP_SOP(SingleObjectivePlanning, TD3Updates, DDPG):
    """DDPG whose actions near the state bounds come from a GA maximising ``sum_i w_i R_i(s, a)``
    over the learned reward model (``w = objective_weights``), and whose actor also learns from them.

    Arguments: those of SB3's ``DDPG`` and of :class:`sb3_rlap.rlap.RLAP`.
    """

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
