"""The multi-objective reward model ``R_nu(s, a)`` and what it is fitted to."""

from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

#: Rewards at or below this are fitted as this under the ``log`` transform.
LOG_FLOOR = 1e-8
#: ``none``: MSE on r (the paper's); ``log``: MSE on log r; ``sigmoid``: a sigmoid head fitted by logistic
#: regression (binary cross-entropy with r as the soft label), for rewards in [0, 1].
REWARD_TRANSFORMS = ("none", "log", "sigmoid")


def validate_reward_transform(reward_transform: str) -> str:
    if reward_transform not in REWARD_TRANSFORMS:
        raise ValueError(f"reward_transform must be one of {REWARD_TRANSFORMS}, got {reward_transform!r}")
    return reward_transform


def check_reward_range(reward_transform: str, rewards: th.Tensor | np.ndarray, where: str) -> None:
    """Raise if ``reward_transform`` cannot fit ``rewards`` (``sigmoid`` needs them in [0, 1])."""
    if reward_transform != "sigmoid":
        return
    low, high = float(rewards.min()), float(rewards.max())
    if low < 0 or high > 1:
        raise ValueError(
            f"reward_transform='sigmoid' fits each reward as a probability, so rewards must lie in [0, 1], but {where} "
            f"spans [{low:g}, {high:g}]: use reward_transform='log' (rewards > 0) or 'none', or rescale the rewards "
            "into [0, 1]"
        )


def transform_rewards(rewards: th.Tensor, reward_transform: str) -> th.Tensor:
    """Targets of the regression: ``log(max(r, LOG_FLOOR))`` for ``log``, else the raw rewards.

    A monotone transform leaves every Pareto set and argmax unchanged, but fitting ``log r``
    keeps the model informative near the bounds, where rewards like ``exp(-8)`` would be fitted
    as a flat zero by MSE on ``r`` (SPEC section 1).
    """
    if reward_transform == "log":
        return th.log(rewards.clamp_min(LOG_FLOOR))
    return rewards


def untransform_rewards(values: th.Tensor, reward_transform: str) -> th.Tensor:
    """The model's outputs in reward space (inverse of :func:`transform_rewards`, or the sigmoid head)."""
    if reward_transform == "log":
        return th.exp(values)
    if reward_transform == "sigmoid":
        return th.sigmoid(values)
    return values


def reward_model_loss(outputs: th.Tensor, targets: th.Tensor, reward_transform: str) -> th.Tensor:
    """The regression loss of the model's raw ``outputs`` against :func:`transform_rewards` ``targets``.

    MSE, except for ``sigmoid``: outputs are logits and the loss is the cross-entropy with the rewards as soft
    labels, whose minimum is at ``sigmoid(output) = r``; the planner then compares the logits, which are
    monotone in the predicted reward.
    """
    if reward_transform == "sigmoid":
        return F.binary_cross_entropy_with_logits(outputs, targets)
    return F.mse_loss(outputs, targets)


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
