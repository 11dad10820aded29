"""How far the critic can be trusted, from the agent's own experience: does it rank the replay buffer's newest
transitions of completed episodes as their realised discounted returns do?

No copy of the env is needed: the realised return of a stored transition is the discounted sum of the rewards
that followed it in its episode (bootstrapped with the critic at a time-limit truncation, where the episode did
not end). Two statistics of the critic's ``Q(s, a)`` against it:

- ``rank``: Spearman's rank correlation (ordinal: blind to the scale of Q);
- ``r2``: the coefficient of determination of the return by Q (cardinal: also asks that Q be on the returns'
  scale; meaningful only where the critic learns the env's own rewards, not ``VecNormalize``-scaled ones).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer

from sb3_rlap.common.statistics import spearman

#: Fewer transitions of completed episodes than this give no estimate (NaN).
MIN_TRANSITIONS = 100


@dataclass
class RealisedReturns:
    """Transitions of completed episodes, newest first per env, with their realised returns."""

    rows: np.ndarray  # buffer row of each transition
    envs: np.ndarray  # buffer env column of each
    returns: np.ndarray  # discounted reward sum to the end of the episode
    tail_rows: np.ndarray  # row of the episode's last transition
    tail_discount: np.ndarray  # gamma ** (steps to the end of the episode, the last one included)
    truncated: np.ndarray  # the episode ended by a time limit: its tail is bootstrapped


def realised_returns(buffer: ReplayBuffer, window: int, gamma: float) -> RealisedReturns:
    """The newest ``window`` transitions of completed episodes of ``buffer`` (split evenly over its envs)."""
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
        rewards = buffer.rewards[rows, env]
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


def _r2(predicted: np.ndarray, target: np.ndarray) -> float:
    spread = float(((target - target.mean()) ** 2).sum())
    return float("nan") if spread == 0 else 1.0 - float(((target - predicted) ** 2).sum()) / spread


@dataclass
class CriticTrust:
    """The critic's trust, re-estimated every ``freq`` environment steps from the replay buffer (training state:
    saved with the model).

    :param window: transitions of completed episodes read per estimate (the newest)
    :param freq: environment steps between two estimates
    :param threshold: the critic is trusted while the estimate (:attr:`value`) is at least this
    :param estimate: which statistic :attr:`value` is, ``"r2"`` or ``"rank"``
    :param unestimated: whether the critic counts as trusted while it has no estimate (NaN: before the first one,
        or with fewer than :data:`MIN_TRANSITIONS` transitions of completed episodes)
    :param exit_threshold: once trusted, the critic stays trusted until an estimate falls below this (at most
        ``threshold``); ``None``: untrusted again below ``threshold``
    """

    window: int = 2000
    freq: int = 1000
    threshold: float = 0.5
    estimate: str = "r2"
    unestimated: bool = False
    exit_threshold: float | None = None
    #: whether the newest estimates left the critic trusted (with ``exit_threshold``: the trust they carry over)
    held: bool = False
    #: the newest estimates, ``{"rank": ..., "r2": ...}`` (NaN until enough episodes have completed)
    estimates: dict[str, float] = field(default_factory=lambda: {"rank": float("nan"), "r2": float("nan")})
    #: ``num_timesteps`` of the newest estimate (-1: none yet)
    estimated_at: int = -1

    def __post_init__(self) -> None:
        if self.window < MIN_TRANSITIONS or self.freq < 1:
            raise ValueError(
                f"trust_window must be >= {MIN_TRANSITIONS} transitions and trust_freq >= 1 step, got "
                f"{self.window}, {self.freq}"
            )
        if not np.isfinite(self.threshold):
            raise ValueError(f"trust_threshold must be finite (an R^2 or a rank correlation), got {self.threshold}")
        if self.estimate not in ("r2", "rank"):
            raise ValueError(f"trust_estimate must be 'r2' or 'rank', got {self.estimate!r}")
        if self.exit_threshold is not None and not (
            np.isfinite(self.exit_threshold) and self.exit_threshold <= self.threshold
        ):
            raise ValueError(
                f"trust_exit_threshold must be finite and at most trust_threshold ({self.threshold}), or None, got "
                f"{self.exit_threshold}"
            )

    @property
    def value(self) -> float:
        """The estimate the guard is judged by (:attr:`estimate`; ``r2`` by default, which tracked the planner
        audit's critic agreement a little closer than ``rank`` over the audited windows of the planning study:
        Spearman 0.472 against 0.463, 447 windows, ``docs/results.md``)."""
        return self.estimates[self.estimate]

    @property
    def trusted(self) -> bool:
        value = self.value
        if np.isnan(value):
            return self.unestimated
        return self.held if self.exit_threshold is not None else bool(value >= self.threshold)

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
        device: th.device,
    ) -> None:
        """Re-estimate from ``buffer``.

        :param q_value: the critic's value ``(obs, scaled actions) -> (N,)``
        :param policy_action: the deterministic policy's scaled action, to bootstrap a truncated episode's tail
        :param to_network: raw buffer observations to what the networks see (``VecNormalize``)
        """
        self.estimated_at = num_timesteps
        found = realised_returns(buffer, self.window, gamma)
        if len(found.rows) < MIN_TRANSITIONS:
            self.record({"rank": float("nan"), "r2": float("nan")})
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
        self.record({"rank": spearman(q, returns), "r2": _r2(q, returns)})

    def record(self, estimates: dict[str, float]) -> None:
        """Take ``estimates`` as the newest and carry the trust over (:attr:`held`); a NaN estimate leaves it."""
        self.estimates = estimates
        value = self.value
        if not np.isnan(value):
            exit_threshold = self.threshold if self.exit_threshold is None else self.exit_threshold
            self.held = bool(value >= self.threshold or (self.held and value >= exit_threshold))
