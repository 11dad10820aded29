"""RLAP's policies: SB3's TD3/DDPG and SAC actor-critics plus the multi-objective reward model."""

from __future__ import annotations

import inspect
from typing import Any

import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_rlap.common.reward_model import RewardModel


class RewardModelPolicy(BasePolicy):
    """Mixin, placed before an SB3 actor-critic policy: adds the reward model ``R_nu(s, a)``.

    The reward model lives in the policy so that saving the model or the policy alone carries it.
    Arguments are those of the SB3 policy plus:

    :param reward_dim: number of objectives ``m``
    :param reward_net_arch: hidden layers of the reward model (default: the critic's, as in the paper)
    :param reward_optimizer_class: its optimizer (default Adam, the paper's)
    :param reward_optimizer_kwargs: extra arguments of that optimizer
    """

    critic_kwargs: dict[str, Any]
    activation_fn: type[th.nn.Module]
    actor: Any
    critic: Any
    _mode_modules: list[nn.Module] | None

    def __init__(
        self,
        *args: Any,
        reward_dim: int = 1,
        reward_net_arch: list[int] | None = None,
        reward_optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        reward_optimizer_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        # Read by _build(), which the SB3 policy's __init__ calls.
        self.reward_dim = reward_dim
        self.reward_net_arch = reward_net_arch
        self.reward_optimizer_class = reward_optimizer_class
        self.reward_optimizer_kwargs = reward_optimizer_kwargs or {}
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        self.reward_model = self.make_reward_model()
        kwargs = dict(self.reward_optimizer_kwargs)
        if "foreach" in inspect.signature(self.reward_optimizer_class).parameters and not kwargs.get("fused"):
            # One multi-tensor step, not a Python loop over the parameters: on the CPU the same kernels in
            # the same order (bitwise the same parameters, tested), a little less Python per step. Not with
            # fused=True, which excludes it (and is faster still, though not bitwise the same).
            kwargs.setdefault("foreach", True)
        # At the optimizer's default rate: the algorithm sets its reward_learning_rate on it.
        self.reward_model.optimizer = self.reward_optimizer_class(self.reward_model.parameters(), **kwargs)

    def make_reward_model(self) -> RewardModel:
        arch = self.critic_kwargs["net_arch"] if self.reward_net_arch is None else self.reward_net_arch
        features_extractor = self.make_features_extractor()
        return RewardModel(
            self.observation_space,
            self.action_space,  # type: ignore[arg-type]
            net_arch=arch,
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
            reward_optimizer_class=self.reward_optimizer_class,
            reward_optimizer_kwargs=self.reward_optimizer_kwargs,
        )
        return data

    def set_training_mode(self, mode: bool) -> None:
        """As SB3's (the actor and the critic), plus the reward model.

        SB3 switches modes at every ``predict()`` and ``train()`` call, and ``Module.train`` walks every
        submodule through ``Module.__setattr__``, twenty times the cost of setting the flags, for the pair of
        switches each environment step makes. Where no submodule overrides ``train``, the same flags are set
        directly on a module list cached by the owners' identity.
        """
        owners = (self.actor, self.critic, self.reward_model)
        if getattr(self, "_mode_owners", None) != tuple(map(id, owners)):
            modules = [module for owner in owners for module in owner.modules()]
            plain = all(type(module).train is nn.Module.train for module in modules)
            self._mode_modules = modules if plain else None
            self._mode_owners = tuple(map(id, owners))
        if self._mode_modules is None:
            super().set_training_mode(mode)
            self.reward_model.set_training_mode(mode)
            return
        for module in self._mode_modules:
            module.__dict__["training"] = mode
        self.__dict__["training"] = mode


class RLAPPolicy(RewardModelPolicy, TD3Policy):
    """DDPG/TD3 actor, critic(s), their targets and the reward model (arguments: ``TD3Policy``'s and
    :class:`RewardModelPolicy`'s)."""


class RLAPSACPolicy(RewardModelPolicy, SACPolicy):
    """SAC's squashed-Gaussian actor, twin critics, critic targets and the reward model (arguments:
    ``SACPolicy``'s and :class:`RewardModelPolicy`'s)."""


MlpPolicy = RLAPPolicy
