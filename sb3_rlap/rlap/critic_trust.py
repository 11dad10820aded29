"""How far the critic can be trusted, from the agent's own experience: does it rank the replay buffer's newest
transitions of completed episodes as their realised discounted returns do?

No copy of the env is needed: the realised return of a stored transition is the discounted sum of the rewards
that followed it in its episode (bootstrapped with the critic at a time-limit truncation, where the episode did
not end), on the critic's own reward scale (``VecNormalize``'s reward normalisation applied as the critic's
minibatches apply it). The estimate is Spearman's rank correlation of the critic's ``Q(s, a)`` with it: ordinal,
so blind to the scale of Q. Where the realised returns hardly differ (every episode reaching its time limit with
about the same reward at every step), ranking Q by them ranks noise, and there is no estimate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer

from sb3_rlap.common.statistics import spearman

#: Fewer transitions of completed episodes than this give no estimate (NaN).
MIN_TRANSITIONS = 100
#: Realised returns whose standard deviation is at most this share of their mean magnitude give no estimate: every
#: episode reaching its time limit with about the same reward a step, they differ by the bootstrap's error alone.
#: Where the returns rank a critic (episodes that fail, rewards that vary), the share is several times larger.
FLAT_RETURNS = 0.15


@dataclass
class RealisedReturns:
    """Transitions of completed episodes, newest first per env, with their realised returns."""

    rows: np.ndarray  # buffer row of each transition
    envs: np.ndarray  # buffer env column of each
    returns: np.ndarray  # discounted reward sum to the end of the episode
    tail_rows: np.ndarray  # row of the episode's last transition
    tail_discount: np.ndarray  # gamma ** (steps to the end of the episode, the last one included)
    truncated: np.ndarray  # the episode ended by a time limit: its tail is bootstrapped


def realised_returns(
    buffer: ReplayBuffer, window: int, gamma: float, to_reward: Callable[[np.ndarray], np.ndarray] | None = None
) -> RealisedReturns:
    """The newest ``window`` transitions of completed episodes of ``buffer`` (split evenly over its envs).

    :param to_reward: the buffer's raw rewards to the scale the critic learns (``None``: as stored)
    """
    size = buffer.buffer_size if buffer.full else buffer.pos
    order = np.arange(buffer.pos - size, buffer.pos) % buffer.buffer_size  # chronological rows
    per_env = max(1, window // buffer.n_envs)
    parts: list[tuple[np.ndarray, ...]] = []
    for env in range(buffer.n_envs):
        ends = np.flatnonzero(buffer.dones[order, env])
        if not len(ends):
            continue
        rows = order[max(0, ends[-1] + 1 - per_env) : ends[-1] + 1]  # up to the newest episode end
        done = buffer.dones[rows, env].astype(bool)
        timeout = buffer.timeouts[rows, env].astype(bool) if buffer.handle_timeout_termination else done & False
        rewards = buffer.rewards[rows, env] if to_reward is None else to_reward(buffer.rewards[rows, env])
        returns, discounts, tails, truncated = (np.empty(len(rows)) for _ in range(4))
        ret, discount, tail, cut = 0.0, 1.0, -1, False
        for i in range(len(rows) - 1, -1, -1):  # newest first: an end starts the (older) episode it closes
            if done[i]:
                ret, discount, tail, cut = 0.0, 1.0, int(rows[i]), bool(timeout[i])
            ret = float(rewards[i]) + gamma * ret
            discount *= gamma
            returns[i], discounts[i], tails[i], truncated[i] = ret, discount, tail, cut
        parts.append((rows, np.full(len(rows), env), returns, tails.astype(int), discounts, truncated.astype(bool)))
    if not parts:
        empty = np.zeros(0, dtype=int)
        return RealisedReturns(empty, empty, np.zeros(0), empty, np.zeros(0), np.zeros(0, dtype=bool))
    return RealisedReturns(*(np.concatenate(column) for column in zip(*parts)))


@dataclass
class CriticTrust:
    """The critic's trust, re-estimated every ``freq`` environment steps from the replay buffer (training state:
    saved with the model). ``planning="auto"`` puts its guards in force while :attr:`trusted`.

    :param threshold: the critic becomes trusted once an estimate is at least this
    :param exit_threshold: once trusted, it stays trusted until an estimate falls below this (at most
        ``threshold``), so that one low estimate does not switch the guards off
    :param unestimated: whether the critic counts as trusted before its first estimate
    :param window: transitions of completed episodes read per estimate (the newest)
    :param freq: environment steps between two estimates
    """

    threshold: float = 0.8
    exit_threshold: float = 0.5
    unestimated: bool = False
    window: int = 2000
    freq: int = 1000
    #: whether the estimates so far leave the critic trusted (``unestimated`` until the first one)
    held: bool = False
    #: the newest estimate (NaN: none, or the realised returns could not rank the critic)
    value: float = float("nan")
    #: ``num_timesteps`` of the newest estimate (-1: none yet)
    estimated_at: int = -1
    #: whether some estimate has been made (before it, :attr:`trusted` is ``unestimated``)
    estimated: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.exit_threshold) and self.exit_threshold <= self.threshold):
            raise ValueError(
                f"exit_threshold must be finite and at most threshold ({self.threshold}), got {self.exit_threshold}"
            )

    @property
    def trusted(self) -> bool:
        return self.held if self.estimated else self.unestimated

    def due(self, num_timesteps: int) -> bool:
        return (
            self.estimated_at < 0 or num_timesteps - self.estimated_at >= self.freq or num_timesteps < self.estimated_at
        )

    def update(
        self,
        num_timesteps: int,
        buffer: ReplayBuffer,
        gamma: float,
        q_value: Callable[[th.Tensor, th.Tensor], th.Tensor],
        policy_action: Callable[[th.Tensor], th.Tensor],
        to_network: Callable[[np.ndarray], np.ndarray],
        to_reward: Callable[[np.ndarray], np.ndarray],
        device: th.device,
    ) -> None:
        """Re-estimate from ``buffer``.

        :param q_value: the critic's value ``(obs, scaled actions) -> (N,)``
        :param policy_action: the deterministic policy's scaled action, to bootstrap a truncated episode's tail
        :param to_network: raw buffer observations to what the networks see (``VecNormalize``)
        :param to_reward: raw buffer rewards to what the critic learns (``VecNormalize``)
        """
        self.estimated_at = num_timesteps
        found = realised_returns(buffer, self.window, gamma, to_reward)
        if len(found.rows) < MIN_TRANSITIONS:
            self.record(float("nan"))
            return
        tensor = lambda array: th.as_tensor(to_network(array), dtype=th.float32, device=device)  # noqa: E731
        with th.no_grad():
            obs = tensor(buffer.observations[found.rows, found.envs])
            actions = th.as_tensor(buffer.actions[found.rows, found.envs], dtype=th.float32, device=device)
            q = q_value(obs, actions).cpu().numpy()
            returns = found.returns.copy()
            if found.truncated.any():
                tails, envs = found.tail_rows[found.truncated], found.envs[found.truncated]
                if buffer.optimize_memory_usage:
                    last = buffer.observations[(tails + 1) % buffer.buffer_size, envs]
                else:
                    last = buffer.next_observations[tails, envs]
                last_obs = tensor(last)
                value = q_value(last_obs, policy_action(last_obs)).cpu().numpy()
                returns[found.truncated] += found.tail_discount[found.truncated] * value
        self.record(float("nan") if hardly_differ(returns) else spearman(q, returns))

    def record(self, value: float) -> None:
        """Take ``value`` as the newest estimate and carry the trust over (:attr:`held`); a NaN estimate (none could
        be made) leaves the trust as it was."""
        self.value = value
        if not np.isnan(value):
            self.held = bool(value >= self.threshold or (self.held and value >= self.exit_threshold))
            self.estimated = True


def hardly_differ(returns: np.ndarray) -> bool:
    """Whether realised returns spread less than :data:`FLAT_RETURNS` of their mean magnitude: then they cannot
    rank the critic's values (what differs between them is the bootstrap's noise, not the rewards)."""
    return bool(returns.std() <= FLAT_RETURNS * np.abs(returns).mean())
