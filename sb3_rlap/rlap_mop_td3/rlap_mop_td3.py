"""RLAP-MOP on TD3: the paper's multi-objective planning and imitation term on SB3's TD3."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.rlap import MultiObjectivePlanning, TD3Updates

SelfRLAP_MOP_TD3 = TypeVar("SelfRLAP_MOP_TD3", bound="RLAP_MOP_TD3")


class RLAP_MOP_TD3(MultiObjectivePlanning, TD3Updates):
    """TD3 (twin critics, delayed actor updates, target-policy smoothing) whose actions near the state
    bounds come from RLAP-MOP's planner, and whose actor also learns from them. The MSD term joins the
    actor's loss on TD3's delayed updates; the Q-filter uses the first critic, the one TD3's actor
    maximises.

    Arguments: those of SB3's ``TD3``, of :class:`sb3_rlap.rlap.RLAP` and of
    :class:`sb3_rlap.rlap.MultiObjectivePlanning`.
    """

    def learn(
        self: SelfRLAP_MOP_TD3,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RLAP_MOP_TD3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRLAP_MOP_TD3:
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
