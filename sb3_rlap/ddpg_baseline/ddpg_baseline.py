"""The paper's DDPG baseline: SB3's DDPG with separate actor and critic learning rates, nothing else."""

from __future__ import annotations

from typing import Any, TypeVar

import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.td3.policies import TD3Policy

from sb3_rlap.common.actor_learning_rate import SeparateActorLearningRate
from sb3_rlap.common.composition import constructor_arguments, documented_arguments

SelfDDPGBaseline = TypeVar("SelfDDPGBaseline", bound="DDPGBaseline")


@documented_arguments
class DDPGBaseline(SeparateActorLearningRate, DDPG):
    """SB3's ``DDPG`` (its policy, buffer and update, n-step returns included) plus ``actor_learning_rate``.

    It shares none of RLAP's planning, reward learning or updates (only ``SeparateActorLearningRate``), so a
    change to them cannot change the baseline RLAP is compared with. With ``actor_learning_rate ==
    learning_rate`` it is SB3's ``DDPG`` bit for bit.
    """

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        *,
        actor_learning_rate: float | Schedule | None = None,
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(**constructor_arguments(locals()))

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
