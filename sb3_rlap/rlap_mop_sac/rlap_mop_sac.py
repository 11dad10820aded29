"""RLAP-MOP on SAC: the paper's multi-objective planning and imitation term on SB3's SAC."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.rlap import MultiObjectivePlanning, SACUpdates

SelfRLAP_MOP_SAC = TypeVar("SelfRLAP_MOP_SAC", bound="RLAP_MOP_SAC")


class RLAP_MOP_SAC(MultiObjectivePlanning, SACUpdates):
    """SAC whose actions near the state bounds come from RLAP-MOP's planner instead of its stochastic
    policy, and whose deterministic action also learns from them (see :mod:`sb3_rlap.rlap.sac_updates`
    for the two choices this takes beyond the paper).

    Arguments: those of SB3's ``SAC``, of :class:`sb3_rlap.rlap.RLAP` and of
    :class:`sb3_rlap.rlap.MultiObjectivePlanning`.
    """

    def learn(
        self: SelfRLAP_MOP_SAC,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RLAP_MOP_SAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRLAP_MOP_SAC:
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
