"""RLAP's update on a SAC base: SAC's update (SB3's) plus the reward-model step and the MSD term.

Two choices the paper (DDPG only) could not make:

- the MSD term pulls SAC's *deterministic* action ``tanh(mean)``, the one ``predict(deterministic=True)``
  executes, toward the planned action; the entropy term keeps exploring around it;
- actions are judged (the planner's Q-filter, the guards, the critic's trust) by the minimum over SAC's
  critics, the value SAC's actor maximises.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from sb3_rlap.common.policies import RLAPSACPolicy
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen
from sb3_rlap.rlap.rlap import RLAP


class SACUpdates(RLAP, SAC):
    """The update of paper Algorithm 3 on SB3's ``SAC``: its critic, entropy and actor steps, the reward
    model fitted on the same minibatch, and ``lambda * MSD`` added to the actor's loss."""

    policy: RLAPSACPolicy
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": RLAPSACPolicy}
    #: planning="auto": trusted while the rank estimate is at least 0.5, and guarded before the first estimate
    #: (SAC explores by itself from the first step, where the paper's behaviour costs it failures).
    critic_trust_rule: ClassVar[dict[str, Any]] = dict(threshold=0.5, exit_threshold=0.5, unestimated=True)

    def _critic_value(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return th.min(th.cat(self.critic(obs, actions), dim=1), dim=1).values

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        self._prepare_reward_fit()
        planned = self._planned_batch()

        ent_coef_losses, ent_coefs = [], []
        actor_losses, critic_losses, reward_losses = [], [], []
        msd_losses: list[float] = []
        for gradient_step in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = data.discounts if data.discounts is not None else self.gamma
            if self.use_sde:
                self.actor.reset_noise()
            actions_pi, log_prob = self.actor.action_log_prob(data.observations)
            log_prob = log_prob.reshape(-1, 1)

            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                assert isinstance(self.target_entropy, float)
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.item())
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.item())

            with th.no_grad():
                next_actions, next_log_prob = self.actor.action_log_prob(data.next_observations)
                next_q = th.cat(self.critic_target(data.next_observations, next_actions), dim=1)
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            current_q = self.critic(data.observations, data.actions)
            critic_loss: th.Tensor = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)  # type: ignore[assignment]
            critic_loss_value, reward_loss_value = self._critic_and_reward_step(critic_loss, data)  # type: ignore[arg-type]
            critic_losses.append(critic_loss_value)
            reward_losses.append(reward_loss_value)

            min_q_pi, _ = th.min(th.cat(self.critic(data.observations, actions_pi), dim=1), dim=1, keepdim=True)
            actor_loss = (ent_coef * log_prob - min_q_pi).mean()
            imitation = None
            if planned is not None:
                with batch_statistics_frozen(self.actor):  # the planned states leave BatchNorm's statistics alone
                    imitation = (self.actor(planned[0], deterministic=True), *planned)
            actor_losses.append(self._actor_step(actor_loss, imitation, msd_losses))

            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(ent_coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if ent_coef_losses:
            self.logger.record("train/ent_coef_loss", np.mean(ent_coef_losses))
        self._record_rlap_losses(reward_losses, msd_losses)
