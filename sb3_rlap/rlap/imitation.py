"""The imitation term: ``lambda * MSD`` between the actor's actions and the ``H`` newest planned actions (paper
eq. 12), its Q-filter under the guards, and the ``lambda`` schedule."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_rlap.common.buffers import PlannedPairsBuffer
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen
from sb3_rlap.rlap.losses import checked


class Imitation(OffPolicyAlgorithm):
    """The actor's imitation of the planned actions in :class:`sb3_rlap.rlap.RLAP` (a mixin).

    ``lambda`` (``current_msd_coef``) grows by ``(1 + msd_coef_growth)`` per finished episode and, with the
    planned pairs, is training state that ``save()`` carries.
    """

    # Set by RLAP (its arguments, lambda and the planned pairs: saved with the model) and the SB3 algorithm.
    actor: Any
    critic: Any
    msd_coef: float
    msd_coef_growth: float
    guarded: Callable[[], bool]  # the decision module's: whether the guards (and so the Q-filter) are in force
    _critic_value: Callable[[th.Tensor, th.Tensor], th.Tensor]
    _msd_episodes_seen: int
    _imitated_fraction: list[float]  # per gradient step with the Q-filter in force, since the last train() log

    def _init_imitation(self) -> None:
        """The imitation term's training state that ``save()`` carries (set in the constructor, after the arguments):
        ``lambda`` at ``msd_coef``, and the planned pairs (built in ``_setup_model``, once their shape is known)."""
        self.current_msd_coef = self.msd_coef
        self._msd_episodes_seen = 0
        self.planned_pairs: PlannedPairsBuffer | None = None

    def _msd_coef(self) -> float:
        """``lambda`` now: the one place it grows, by the episodes finished since it was last read (read at each
        ``train()`` and log dump, one power per read, so a seeded run repeats bit for bit)."""
        finished = self._episode_num - self._msd_episodes_seen
        if finished > 0:
            self.current_msd_coef *= (1.0 + self.msd_coef_growth) ** finished
            self._msd_episodes_seen = self._episode_num
        return self.current_msd_coef

    def _planned_batch(self) -> tuple[th.Tensor, th.Tensor] | None:
        """The ``H`` newest planned pairs as the networks see them, or ``None`` when there are none or ``lambda``
        is 0."""
        assert self.planned_pairs is not None
        if self._msd_coef() <= 0 or len(self.planned_pairs) == 0:
            return None
        obs, actions = self.planned_pairs.pairs()
        if self._vec_normalize_env is not None:
            obs = self._vec_normalize_env.normalize_obs(obs)  # type: ignore[assignment]
        return th.as_tensor(obs, device=self.device), th.as_tensor(actions, device=self.device)

    def _msd_term(
        self, actor_actions: th.Tensor, planned_obs: th.Tensor, planned_actions: th.Tensor
    ) -> tuple[th.Tensor, float]:
        """``lambda * MSD`` (paper eq. 12) and the MSD for the log; with the guards in force the pairs whose planned
        action the critic rates no higher than the actor's own count zero (Nair et al. 2018)."""
        squared = ((actor_actions - planned_actions) ** 2).sum(dim=1)
        if self.guarded():
            with th.no_grad(), batch_statistics_frozen(self.critic):  # a judgement of the planned states, not a fit
                better = self._critic_value(planned_obs, planned_actions) > self._critic_value(
                    planned_obs, actor_actions.detach()
                )
            self._imitated_fraction.append(better.float().mean().item())
            squared = squared * better
        msd = squared.mean()
        return self._msd_coef() * msd, msd.item()

    def _actor_step(
        self,
        actor_loss: th.Tensor,
        imitation: tuple[th.Tensor, th.Tensor, th.Tensor] | None,
        msd_losses: list[float],
    ) -> float:
        """One actor step on the base's ``actor_loss`` plus, with ``imitation`` (the actor's actions at the planned
        states, those states, the planned actions), the MSD term; returns the loss, checked before the step."""
        if imitation is not None:
            term, msd = self._msd_term(*imitation)
            actor_loss = actor_loss + term
            msd_losses.append(msd)
        value = checked("actor loss", actor_loss)
        self.actor.optimizer.zero_grad()
        actor_loss.backward()
        self.actor.optimizer.step()
        return value

    def _record_rlap_losses(self, reward_losses: list[float], msd_losses: list[float]) -> None:
        if reward_losses and not np.isnan(reward_losses).all():
            self.logger.record("rlap/reward_model_loss", np.nanmean(reward_losses))
        self.logger.record("rlap/msd_loss", np.mean(msd_losses) if msd_losses else 0.0)
        if self._imitated_fraction:
            self.logger.record("rlap/imitated_fraction", np.mean(self._imitated_fraction))
            self._imitated_fraction.clear()
