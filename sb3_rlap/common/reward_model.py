"""The multi-objective reward model ``R_nu(s, a)`` and what each objective is fitted to.

Each objective ``j`` has a *target*: the fitted space its output lives in.

- ``log``: MSE on ``log r``. Near the bounds, where planning happens, the paper's rewards are about
  ``exp(-8)`` and the effect of one action on them is below a regression's error on ``r``: a fit of
  ``r`` is flat there, a fit of ``log r`` is not (measured in ``tests/test_reward_model.py``). Only for
  rewards ``> 0``.
- ``standardize``: MSE on ``(r - mean_j) / std_j`` with running statistics of the objective's
  rewards, kept in the model's buffers (so ``save``/``load`` carry them). Sign-safe, and objectives
  of very different scales weigh alike in the summed loss.
- ``none``: MSE on raw ``r`` (the paper's).
- ``sigmoid``: a sigmoid head fitted by logistic regression (cross-entropy with ``r`` as the soft
  label), for rewards in ``[0, 1]``; the planner compares its logits.

Every target is monotone in ``r``, so Pareto sets and argmaxes are those of the rewards themselves.
``auto`` (the default) picks ``log`` for an objective whose declared ``reward_space`` low is ``>= 0``
and whose rewards seen before the first fit are all ``> 0`` (the paper's two tasks), and
``standardize`` for every other (costs, time penalties, mixed signs).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

#: Rewards at or below this are fitted as this under ``log`` (after a warning that names the objective).
LOG_FLOOR = 1e-8
#: The targets an objective can be fitted to (see the module docstring).
REWARD_TARGETS = ("none", "log", "sigmoid", "standardize")
#: What ``reward_transform`` takes: one of these for all objectives, or a list with one per objective.
REWARD_TRANSFORMS = ("auto", *REWARD_TARGETS)


def validate_reward_transform(reward_transform: str | Sequence[str]) -> str | list[str]:
    """Check ``reward_transform``: one name of :data:`REWARD_TRANSFORMS`, or a list of them."""
    names = [reward_transform] if isinstance(reward_transform, str) else list(reward_transform)
    bad = [name for name in names if name not in REWARD_TRANSFORMS]
    if bad or not names:
        raise ValueError(
            f"reward_transform must be one of {REWARD_TRANSFORMS} or a list of them (one per objective), got "
            f"{reward_transform!r}"
        )
    return reward_transform if isinstance(reward_transform, str) else names


def check_reward_range(reward_transform: str, rewards: th.Tensor | np.ndarray, where: str) -> None:
    """Raise if ``reward_transform`` cannot fit ``rewards`` (``sigmoid`` needs them in [0, 1])."""
    if reward_transform != "sigmoid":
        return
    low, high = float(rewards.min()), float(rewards.max())
    if low < 0 or high > 1:
        raise ValueError(
            f"reward_transform='sigmoid' fits each reward as a probability, so rewards must lie in [0, 1], but {where} "
            f"spans [{low:g}, {high:g}]: use reward_transform='log' (rewards > 0) or 'standardize', or rescale the "
            "rewards into [0, 1]"
        )


def transform_rewards(rewards: th.Tensor, reward_transform: str) -> th.Tensor:
    """Targets of one kind for all columns: ``log(max(r, LOG_FLOOR))`` for ``log``, else the raw rewards
    (``standardize`` needs the statistics: see :class:`RewardTargets`)."""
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
    """The loss of the model's raw ``outputs`` against targets of one kind.

    MSE, except for ``sigmoid``: outputs are logits and the loss is the cross-entropy with the rewards as soft
    labels, whose minimum is at ``sigmoid(output) = r``; the planner then compares the logits, which are
    monotone in the predicted reward.
    """
    if reward_transform == "sigmoid":
        return F.binary_cross_entropy_with_logits(outputs, targets)
    return F.mse_loss(outputs, targets)


class RewardModel(BaseModel):
    """MLP ``(s, a) -> (r_1, ..., r_m)`` with one output per objective, fitted by regression.

    Its buffers hold running statistics of each objective's rewards (count, mean and sum of squared
    deviations of ``r`` and of ``log max(r, LOG_FLOOR)``): the ``standardize`` targets and the blind-model
    check read them, and they are saved with the policy.

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden layer sizes
    :param features_extractor: features extractor of the observations
    :param features_dim: its output size
    :param reward_dim: ``m``, the number of objectives
    :param activation_fn: activation of the hidden layers
    :param normalize_images: whether to normalise images (as SB3's critic)
    """

    reward_count: th.Tensor
    reward_mean: th.Tensor
    reward_m2: th.Tensor
    log_reward_mean: th.Tensor
    log_reward_m2: th.Tensor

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
        self.register_buffer("reward_count", th.zeros((), dtype=th.float64))
        for name in ("reward_mean", "reward_m2", "log_reward_mean", "log_reward_m2"):
            self.register_buffer(name, th.zeros(reward_dim, dtype=th.float64))

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.set_grad_enabled(self.training):
            features = self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
        return self.net(th.cat([features, actions], dim=1))

    def at_states(self, obs: th.Tensor) -> Callable[[th.Tensor], th.Tensor]:
        """``forward(obs, actions)`` as a function of ``actions``, for many evaluations at the same states ``obs``:
        their features are extracted once into the network's input, whose action columns each call overwrites.
        The input is the one ``forward`` builds, so the outputs are the same bit for bit. For evaluation: no
        gradient reaches ``actions``."""
        with th.set_grad_enabled(self.training):
            features = self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
        n_features = features.shape[1]
        inputs = features.new_empty(len(features), n_features + get_action_dim(self.action_space))
        inputs[:, :n_features] = features
        action_columns = inputs[:, n_features:]

        def predict(actions: th.Tensor) -> th.Tensor:
            if actions.dtype != inputs.dtype or actions.shape != action_columns.shape:
                return self(obs, actions)  # forward's own promotion and checks
            action_columns.copy_(actions)
            return self.net(inputs)

        return predict

    @th.no_grad()
    def update_statistics(self, rewards: np.ndarray) -> None:
        """Merge a batch of reward vectors ``(k, m)`` into the running statistics (Chan et al.'s update)."""
        rewards = np.asarray(rewards, dtype=np.float64).reshape(-1, self.reward_dim)
        rewards = rewards[np.isfinite(rewards).all(axis=1)]
        if len(rewards) == 0:
            return
        n_old, n_new = float(self.reward_count), float(len(rewards))
        total = n_old + n_new
        for values, mean, m2 in (
            (rewards, self.reward_mean, self.reward_m2),
            (np.log(np.maximum(rewards, LOG_FLOOR)), self.log_reward_mean, self.log_reward_m2),
        ):
            batch = th.as_tensor(values, device=mean.device)
            batch_mean = batch.mean(dim=0)
            delta = batch_mean - mean
            m2 += ((batch - batch_mean) ** 2).sum(dim=0) + delta**2 * n_old * n_new / total
            mean += delta * n_new / total
        self.reward_count.fill_(total)

    def reward_std(self, log: bool = False) -> th.Tensor:
        """Standard deviation of each objective's rewards seen so far (of their logs with ``log``)."""
        m2 = self.log_reward_m2 if log else self.reward_m2
        return (m2 / self.reward_count.clamp_min(1.0)).sqrt()


class RewardTargets:
    """Per-objective targets of a :class:`RewardModel`: the transform to fit, its inverse, and the loss.

    :param targets: one of :data:`REWARD_TARGETS` per objective
    :param model: the reward model whose running statistics ``standardize`` uses
    """

    def __init__(self, targets: Sequence[str], model: RewardModel) -> None:
        self.targets = list(targets)
        self.model = model
        self.uniform = self.targets[0] if len(set(self.targets)) == 1 else None
        self._columns = {kind: [j for j, t in enumerate(self.targets) if t == kind] for kind in set(self.targets)}

    def _scale(self, like: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        mean = self.model.reward_mean.to(like.dtype)
        std = self.model.reward_std().to(like.dtype)
        return mean, th.where(std > 0, std, th.ones_like(std))

    def transform(self, rewards: th.Tensor) -> th.Tensor:
        """Fitted-space targets of reward vectors ``(N, m)``."""
        if self.uniform in ("none", "log", "sigmoid"):
            return transform_rewards(rewards, self.uniform)  # exactly the one-kind computation
        out = rewards.clone()
        for kind, cols in self._columns.items():
            if kind == "log":
                out[:, cols] = th.log(rewards[:, cols].clamp_min(LOG_FLOOR))
            elif kind == "standardize":
                mean, std = self._scale(rewards)
                out[:, cols] = (rewards[:, cols] - mean[cols]) / std[cols]
        return out

    def untransform(self, values: th.Tensor) -> th.Tensor:
        """The model's outputs ``(N, m)`` in reward space."""
        if self.uniform in ("none", "log", "sigmoid"):
            return untransform_rewards(values, self.uniform)
        out = values.clone()
        for kind, cols in self._columns.items():
            if kind == "standardize":
                mean, std = self._scale(values)
                out[:, cols] = values[:, cols] * std[cols] + mean[cols]
            else:
                out[:, cols] = untransform_rewards(values[:, cols], kind)
        return out

    def loss(self, outputs: th.Tensor, targets: th.Tensor) -> th.Tensor:
        """Mean over objectives of each objective's loss (MSE, or cross-entropy for ``sigmoid``)."""
        if self.uniform is not None:
            return reward_model_loss(outputs, targets, "none" if self.uniform == "standardize" else self.uniform)
        per_column = th.stack(
            [
                reward_model_loss(outputs[:, j], targets[:, j], "sigmoid" if kind == "sigmoid" else "none")
                for j, kind in enumerate(self.targets)
            ]
        )
        return per_column.mean()

    def target_spread(self) -> th.Tensor:
        """Each objective's spread in the space :meth:`spread_space` maps outputs to: the std of its fitted
        targets (``log``: of ``log r``; ``standardize``: 1 once there is spread), else of its rewards."""
        std = self.model.reward_std()
        log_std = self.model.reward_std(log=True)
        spread = [
            log_std[j] if kind == "log" else (th.sign(std[j]) if kind == "standardize" else std[j])
            for j, kind in enumerate(self.targets)
        ]
        return th.stack(spread)

    def spread_space(self, values: th.Tensor) -> th.Tensor:
        """Outputs in the space :meth:`target_spread` is measured in (the fitted space; reward space for the
        sigmoid head, whose logits are unbounded)."""
        if "sigmoid" not in self.targets:
            return values
        out = values.clone()
        cols = self._columns["sigmoid"]
        out[:, cols] = th.sigmoid(values[:, cols])
        return out


def resolve_targets(
    reward_transform: str | Sequence[str], reward_dim: int, declared_low: np.ndarray | None, seen: np.ndarray | None
) -> list[str]:
    """One target per objective for ``reward_transform`` (``auto`` resolved from the declared lows and the
    rewards ``seen`` so far, ``(k, m)``).

    :raises ValueError: a list of the wrong length, or ``log`` for an objective declared ``<= 0`` throughout
    """
    names = [reward_transform] * reward_dim if isinstance(reward_transform, str) else list(reward_transform)
    if len(names) != reward_dim:
        raise ValueError(
            f"reward_transform has {len(names)} entries but the env has reward_dim={reward_dim} objectives: give one "
            "per objective, or one name for all"
        )
    targets = []
    for j, name in enumerate(names):
        if name == "auto":
            nonnegative = declared_low is None or declared_low[j] >= 0
            positive = seen is None or len(seen) == 0 or bool((seen[:, j] > 0).all())
            name = "log" if nonnegative and positive else "standardize"
        targets.append(name)
    return targets


def warn_unrepresentable(targets: Sequence[str], rewards: np.ndarray, warned: set[int], where: str) -> None:
    """Warn once per objective fitted as ``log`` that shows a reward ``<= 0`` (fitted as ``log(1e-8)``)."""
    for j, kind in enumerate(targets):
        if kind == "log" and j not in warned and (rewards[:, j] <= 0).any():
            warned.add(j)
            warnings.warn(
                f"objective {j} is fitted as log r, but {where} holds rewards <= 0 for it (min "
                f"{float(rewards[:, j].min()):g}), which log r cannot represent: they are fitted as log({LOG_FLOOR:g}) "
                f"and the planner loses sight of them. Fix: reward_transform='auto' or 'standardize' for objective "
                f"{j} (a list gives one transform per objective). Warned once.",
                RuntimeWarning,
                stacklevel=3,
            )
