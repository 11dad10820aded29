"""The multi-objective reward model ``R_nu(s, a)`` and what it is fitted to."""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

#: Rewards at or below this are fitted as this under the ``log`` transform.
LOG_FLOOR = 1e-8
REWARD_TRANSFORMS = ("none", "log")


def validate_reward_transform(reward_transform: str) -> str:
    if reward_transform not in REWARD_TRANSFORMS:
        raise ValueError(f"reward_transform must be one of {REWARD_TRANSFORMS}, got {reward_transform!r}")
    return reward_transform


def transform_rewards(rewards: th.Tensor, reward_transform: str) -> th.Tensor:
    """Targets of the regression: the raw rewards or ``log(max(r, LOG_FLOOR))``.

    A monotone transform leaves every Pareto set and argmax unchanged, but fitting ``log r``
    keeps the model informative near the bounds, where rewards like ``exp(-8)`` would be fitted
    as a flat zero by MSE on ``r`` (SPEC section 1).
    """
    if reward_transform == "log":
        return th.log(rewards.clamp_min(LOG_FLOOR))
    return rewards


def untransform_rewards(values: th.Tensor, reward_transform: str) -> th.Tensor:
    """Inverse of :func:`transform_rewards`: back to reward space."""
    return th.exp(values) if reward_transform == "log" else values


class RewardModel(BaseModel):
    """MLP ``(s, a) -> (r_1, ..., r_m)`` with one output per objective, fitted by regression.

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden layer sizes
    :param features_extractor: features extractor of the observations
    :param features_dim: its output size
    :param reward_dim: ``m``, the number of objectives
    :param activation_fn: activation of the hidden layers
    :param normalize_images: whether to normalise images (as SB3's critic)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        reward_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        self.reward_dim = reward_dim
        action_dim = get_action_dim(self.action_space)
        self.net = nn.Sequential(*create_mlp(features_dim + action_dim, reward_dim, net_arch, activation_fn))

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.set_grad_enabled(self.training):
            features = self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
        return self.net(th.cat([features, actions], dim=1))
