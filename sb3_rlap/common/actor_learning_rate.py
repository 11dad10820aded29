"""A separate learning rate for the actor of an SB3 off-policy actor-critic (DDPG, TD3, SAC).

The paper trains its actor and critic at different rates (2.5e-5 and 1e-3 on the cart-pole); SB3's
algorithms have one ``learning_rate`` for every optimizer they step.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import FloatSchedule, update_learning_rate


class SeparateActorLearningRate(OffPolicyAlgorithm):
    """Mixin, placed before the SB3 algorithm: ``learning_rate`` drives the critic (and SAC's entropy
    coefficient), ``actor_learning_rate`` the actor. Nothing else changes, so with equal rates the
    algorithm is SB3's own, bit for bit.

    :param learning_rate: the critic's learning rate or schedule (and SAC's entropy coefficient's); SB3 uses it
        for every network, here the actor has its own, ``actor_learning_rate``
    :param actor_learning_rate: the actor's learning rate or schedule (``None``: ``learning_rate``, which stays
        the critic's)
    :param kwargs: the SB3 algorithm's arguments
    """

    actor: Any  # the base algorithm's actor (each SB3 algorithm types its own)

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str,
        *,
        actor_learning_rate: float | Schedule | None = None,
        **kwargs: Any,
    ) -> None:
        self.actor_learning_rate = actor_learning_rate
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        rate = self.learning_rate if self.actor_learning_rate is None else self.actor_learning_rate
        self.actor_lr_schedule = FloatSchedule(rate)
        update_learning_rate(self.actor.optimizer, self.actor_lr_schedule(1.0))

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        optimizers = optimizers if isinstance(optimizers, list) else [optimizers]
        others = [optimizer for optimizer in optimizers if optimizer is not self.actor.optimizer]
        super()._update_learning_rate(others)
        if len(others) < len(optimizers):
            actor_lr = self.actor_lr_schedule(self._current_progress_remaining)
            update_learning_rate(self.actor.optimizer, actor_lr)
            self.logger.record("train/actor_learning_rate", actor_lr)
