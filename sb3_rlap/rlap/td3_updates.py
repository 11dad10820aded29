"""RLAP's update on a DDPG or TD3 base: TD3's update (SB3's) plus the reward-model step and the MSD term."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from sb3_rlap.common.policies import RLAPPolicy
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen, has_batch_statistics
from sb3_rlap.rlap.rlap import RLAP


class TD3Updates(RLAP, TD3):
    """The update of paper Algorithm 3 for SB3's ``DDPG`` (TD3 with one critic, no delay and target noise
    clipped to 0) and ``TD3``. Actions are judged by the first critic, the one the actor maximises."""

    policy: RLAPPolicy
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": RLAPPolicy}
    #: planning="auto": trusted once the rank estimate reaches 0.8, untrusted again only below 0.5; the paper's
    #: behaviour before the first estimate.
    critic_trust_rule: ClassVar[dict[str, Any]] = dict(threshold=0.8, exit_threshold=0.5, unestimated=False)

    def _critic_value(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return self.critic.q1_forward(obs, actions).squeeze(-1)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        self._prepare_reward_fit()
        planned = self._planned_batch()

        critic_losses, actor_losses, reward_losses = [], [], []
        msd_losses: list[float] = []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = data.discounts if data.discounts is not None else self.gamma

            with th.no_grad():
                # Drawn as SB3 draws it, also where it is zero: SB3's DDPG sets target_policy_noise=0.1 and
                # target_noise_clip=0, so the noise is clipped to 0 but still takes its numbers from the torch stream.
                noise = data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(data.next_observations) + noise).clamp(-1, 1)
                next_q = th.cat(self.critic_target(data.next_observations, next_actions), dim=1)
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            current_q = self.critic(data.observations, data.actions)
            critic_loss: th.Tensor = sum(F.mse_loss(q, target_q) for q in current_q)  # type: ignore[assignment]
            critic_loss_value, reward_loss_value = self._critic_and_reward_step(critic_loss, data)  # type: ignore[arg-type]
            critic_losses.append(critic_loss_value)
            reward_losses.append(reward_loss_value)

            if self._n_updates % self.policy_delay == 0:
                # Actor: -Q plus lambda * MSD to the newest planned actions (paper eq. 12), with one
                # actor forward pass over the minibatch and the planned states together (split, not
                # sliced: one gradient concatenation in the backward pass instead of two zero-padded copies),
                # unless a BatchNorm layer would mix their statistics: then a pass of its own for the planned states.
                if planned is None:
                    batch_actions, imitation = self.actor(data.observations), None
                elif has_batch_statistics(self.actor):
                    batch_actions = self.actor(data.observations)
                    with batch_statistics_frozen(self.actor):
                        imitation = (self.actor(planned[0]), planned[0], planned[1])
                else:
                    both = self.actor(th.cat([data.observations, planned[0]]))
                    batch_actions, at_planned = both.split([len(data.observations), len(planned[0])])
                    imitation = (at_planned, planned[0], planned[1])
                actor_loss = -self.critic.q1_forward(data.observations, batch_actions).mean()
                actor_losses.append(self._actor_step(actor_loss, imitation, msd_losses))

                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self._record_rlap_losses(reward_losses, msd_losses)
