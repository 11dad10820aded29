"""RLAP-SOP: DDPG with single-objective planning (Pan et al. 2019, Algorithm 1)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule

from sb3_rlap.common.composition import constructor_arguments, documented_arguments
from sb3_rlap.common.danger_region import FeatureFunction
from sb3_rlap.common.policies import RLAPPolicy
from sb3_rlap.planners import Planner
from sb3_rlap.rlap import SingleObjectivePlanning, TD3Updates

SelfRLAP_SOP = TypeVar("SelfRLAP_SOP", bound="RLAP_SOP")


@documented_arguments
class RLAP_SOP(SingleObjectivePlanning, TD3Updates, DDPG):
    """DDPG whose actions near the state bounds come from a GA maximising ``sum_i w_i R_i(s, a)``
    over the learned reward model (``w = objective_weights``), and whose actor also learns from them.
    """

    def __init__(
        self,
        policy: str | type[RLAPPolicy],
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
        state_bounds: np.ndarray | list | None = None,
        danger_fraction: float = 0.8,
        danger_features: FeatureFunction | None = None,
        feature_bounds: np.ndarray | list | None = None,
        reward_key: str = "vector_reward",
        reward_dim: int | None = None,
        reward_transform: str | list[str] = "auto",
        reward_learning_rate: float = 1e-3,
        msd_coef: float = 1.0,
        msd_coef_growth: float = 1e-3,
        planned_batch_size: int = 64,
        planning: str = "paper",
        planner: str | Callable[..., Planner] = "pymoo",
        planner_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(**constructor_arguments(locals()))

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
