"""The paper's DDPG baseline: SB3's DDPG with separate actor and critic learning rates, nothing else."""

from __future__ import annotations

from typing import TypeVar

from stable_baselines3 import DDPG
from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_rlap.common.actor_learning_rate import SeparateActorLearningRate

SelfDDPGBaseline = TypeVar("SelfDDPGBaseline", bound="DDPGBaseline")


class DDPGBaseline(SeparateActorLearningRate, DDPG):
    """SB3's ``DDPG`` (its policy, buffer and update, n-step returns included) plus ``actor_learning_rate``.

    It shares no code with RLAP, so a change to RLAP cannot change the baseline it is compared with.
    With ``actor_learning_rate == learning_rate`` it is SB3's ``DDPG`` bit for bit. Arguments: those of
    SB3's ``DDPG`` plus

    :param actor_learning_rate: the actor's learning rate or schedule (``None``: ``learning_rate``, which
        stays the critic's)
    """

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
