"""RLAP's policy: SB3's TD3/DDPG actor-critic plus the multi-objective reward model."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_rlap.common.reward_model import RewardModel


class RLAPPolicy(TD3Policy):
    """Actor, critic, their targets and the reward model ``R_nu(s, a)`` with ``reward_dim`` outputs.

    The reward model lives here so that saving the model or the policy alone carries it.
    Arguments are those of SB3's ``TD3Policy`` plus:

    :param reward_dim: number of objectives ``m``
    :param reward_net_arch: hidden layers of the reward model (default: the critic's, as in the paper)
    :param reward_learning_rate: learning rate of the reward model's optimizer
    :param reward_optimizer_class: its optimizer (default Adam, the paper's)
    :param reward_optimizer_kwargs: extra arguments of that optimizer
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 1,
        share_features_extractor: bool = False,
        reward_dim: int = 1,
        reward_net_arch: list[int] | None = None,
        reward_learning_rate: float = 1e-3,
        reward_optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        reward_optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        # Read by _build(), which TD3Policy.__init__ calls.
        self.reward_dim = reward_dim
        self.reward_net_arch = reward_net_arch
        self.reward_learning_rate = reward_learning_rate
        self.reward_optimizer_class = reward_optimizer_class
        self.reward_optimizer_kwargs = reward_optimizer_kwargs or {}
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch,
            activation_fn,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images,
            optimizer_class,
            optimizer_kwargs,
            n_critics,
            share_features_extractor,
        )

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.reward_model = self.make_reward_model()
        self.reward_model.optimizer = self.reward_optimizer_class(
            self.reward_model.parameters(),
            lr=self.reward_learning_rate,  # type: ignore[call-arg]
            **self.reward_optimizer_kwargs,
        )

    def make_reward_model(self) -> RewardModel:
        arch = self.critic_kwargs["net_arch"] if self.reward_net_arch is None else self.reward_net_arch
        features_extractor = self.make_features_extractor()
        return RewardModel(
            self.observation_space,
            self.action_space,  # type: ignore[arg-type]
            net_arch=arch,  # type: ignore[arg-type]
            features_extractor=features_extractor,
            features_dim=features_extractor.features_dim,
            reward_dim=self.reward_dim,
            activation_fn=self.activation_fn,
            normalize_images=self.normalize_images,
        ).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            reward_dim=self.reward_dim,
            reward_net_arch=self.reward_net_arch,
            reward_learning_rate=self.reward_learning_rate,
            reward_optimizer_class=self.reward_optimizer_class,
            reward_optimizer_kwargs=self.reward_optimizer_kwargs,
        )
        return data

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)
        self.reward_model.set_training_mode(mode)


MlpPolicy = RLAPPolicy
