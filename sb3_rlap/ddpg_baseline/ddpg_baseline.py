"""The paper's DDPG baseline: RLAP's networks, optimiser and two learning rates, without planning."""

from __future__ import annotations

from typing import Any, TypeVar

from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_rlap.common.policies import RLAPPolicy
from sb3_rlap.common.rlap import RLAP

SelfDDPGBaseline = TypeVar("SelfDDPGBaseline", bound="DDPGBaseline")


class DDPGBaseline(RLAP):
    """DDPG with separate actor and critic learning rates (SB3's ``DDPG`` has one).

    It is :class:`~sb3_rlap.common.rlap.RLAP` with ``planning=False`` and ``msd_coef=0``: no
    planner, no MSD term, no reward-model updates, SB3's plain replay buffer; so a comparison with
    RLAP-SOP/MOP differs only by what RLAP adds. Arguments: those of SB3's ``DDPG`` plus
    ``actor_learning_rate``.
    """

    def __init__(self, policy: str | type[RLAPPolicy], env: GymEnv | str, **kwargs: Any) -> None:
        kwargs.update(planning=False, msd_coef=0.0)
        super().__init__(policy, env, **kwargs)

    def learn(
        self: SelfDDPGBaseline,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DDPGBaseline",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDDPGBaseline:
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)
