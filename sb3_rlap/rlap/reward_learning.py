"""The reward learner: what each objective of the reward model is fitted to, its running reward statistics,
one regression step per gradient step, and two checks that the fit is of use to the planner (the held-back fit
score and the blind-model probes)."""

from __future__ import annotations

import warnings
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_rlap.common.buffers import VectorRewardReplayBuffer, VectorRewardReplayBufferSamples
from sb3_rlap.common.reward_model import (
    RewardModel,
    RewardTargets,
    check_reward_range,
    resolve_targets,
    warn_unrepresentable,
)
from sb3_rlap.common.statistics import spearman
from sb3_rlap.common.user_warnings import warn_at_caller
from sb3_rlap.planners import MultiObjectivePlanner
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen
from sb3_rlap.rlap.losses import checked

#: A planned state's objective is "blind" when the model's predictions for PROBE_ACTIONS uniform actions
#: spread less than BLIND_FRACTION of that objective's spread in the replay buffer (in the fitted space).
PROBE_ACTIONS = 16
BLIND_FRACTION = 1e-3
#: Blindness is warned about once it holds: at least BLIND_ALARM of the probed states blind in BLIND_WINDOWS log
#: windows in a row, after BLIND_UPDATES reward-model updates (a model still being fitted is often blind a while).
BLIND_ALARM = 0.5
BLIND_WINDOWS = 2
BLIND_UPDATES = 2000
#: The probe (and the objectives' conflict on it) runs at every PROBE_EVERY-th planning call, the first included:
#: at every call it cost a quarter of a DDPG step per planned step, the search's own cost being 1.5-4.
PROBE_EVERY = 8
#: The reward model's fit is scored on the newest transition of every FIT_EVERY-th train() call, before
#: any gradient step has seen it (a held-back sample), over a window of the last FIT_WINDOW such rows.
FIT_EVERY = 4
FIT_WINDOW = 500
#: An objective the planner optimises is "unfitted" (warned once) when both its held-back R^2 is below UNFITTED_R2
#: and its held-back Spearman correlation below UNFITTED_SPEARMAN, judged once the reward model has had
#: UNFITTED_UPDATES updates and the fit window is full: the planner then searches noise for it. Both, because one
#: outlier (a fall's -100 among rewards near 0) can send R^2 to -1e4 while the ranks hold, and a rare 0/1 reward (an
#: alive signal) is fitted at a good R^2 with a low rank correlation. The wait: on the cart-pole and the inverted
#: pendulum the objectives whose fit ends good were below both thresholds at once up to about 2000 updates, never
#: after (the window lags the model by up to FIT_EVERY * FIT_WINDOW).
UNFITTED_R2 = 0.05
UNFITTED_SPEARMAN = 0.2
UNFITTED_UPDATES = 3000
UNFITTED_ROWS = FIT_WINDOW
#: An objective whose held-back targets' interquartile range is below SETTLED_FRACTION of its spread over training
#: (:meth:`RewardTargets.target_spread`) no longer varies: a poor fit there is not a failed model.
SETTLED_FRACTION = 0.05
#: Reward statistics are merged from the replay buffer every STATS_EVERY new transitions.
STATS_EVERY = 32


class RewardLearning(OffPolicyAlgorithm):
    """The reward learner of :class:`sb3_rlap.rlap.RLAP` (a mixin): fits ``R_nu(s, a)`` to the reward vectors of
    the replay buffer, one regression step on each of the critic's minibatches.

    Saved with the model: the targets resolved from the first rewards (``reward_targets``), how far the running
    statistics have read the buffer and which warnings were given. The window of held-back scores and the
    per-window blind counts are not.
    """

    # Set by the SB3 algorithm and RLAP (its arguments, checked with the others before any part is built); the
    # learner's own state is set here, in _init_reward_learning and _setup_reward_learning.
    policy: Any
    replay_buffer: VectorRewardReplayBuffer
    critic: Any
    reward_model: RewardModel
    reward_key: str
    reward_dim: int | None
    reward_transform: str | list[str]
    _optimised_objectives: Callable[[], tuple[list[int], str]]

    def _init_reward_learning(self) -> None:
        """The learner's training state that ``save()`` carries (set in the constructor)."""
        self.reward_targets: list[str] | None = None
        self._unrepresentable_warned: set[int] = set()
        self.nonfinite_reward_rows = 0
        self.blind_warned: set[int] = set()
        self.unfitted_warned: set[int] = set()
        self._blind_streaks: dict[int, int] = {}

    def _check_declared_rewards(self, reward_space: spaces.Space | None) -> None:
        """Check ``reward_transform`` against the env's declared ``reward_space`` (kept for ``auto``)."""
        assert self.reward_dim is not None
        self._declared_low = None
        if isinstance(reward_space, spaces.Box) and int(np.prod(reward_space.shape)) == self.reward_dim:
            low, high = reward_space.low.reshape(-1), reward_space.high.reshape(-1)
            self._declared_low = low
            for j, kind in enumerate(resolve_targets(self.reward_transform, self.reward_dim, low, None)):
                check_reward_range(kind, np.array([low[j], high[j]]), f"the env's reward_space (objective {j})")
                if kind == "log" and high[j] <= 0:
                    raise ValueError(
                        f"reward_transform 'log' fits log r, but objective {j}'s reward_space is [{low[j]:g}, "
                        f"{high[j]:g}], never > 0: use 'auto' or 'standardize' for it"
                    )
        else:
            resolve_targets(self.reward_transform, self.reward_dim, None, None)  # checks a list's length

    def _setup_reward_learning(self) -> None:
        """After the policy and the (new, empty) replay buffer are built."""
        self.reward_model = self.policy.reward_model
        # A new (empty) replay buffer: its rewards are merged into the statistics from its start.
        self._stats_pos = self.replay_buffer.pos
        probes = np.random.default_rng(0).uniform(-1.0, 1.0, size=(PROBE_ACTIONS, self.action_space.shape[0]))  # type: ignore[index]
        self._probe_actions = th.as_tensor(probes, dtype=th.float32, device=self.device)
        self._fit_window: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=FIT_WINDOW)
        self._fit_calls = 0
        self._probe_calls = 0
        self._targets: RewardTargets | None = None

    def _reset_blind_counts(self) -> None:
        self._blind_counts = np.zeros(self.reward_dim or 1, dtype=np.int64)
        self._probed_states = 0
        self._conflict_total = 0.0
        self._conflict_states = 0

    def targets(self) -> RewardTargets:
        """The reward model's per-objective targets, ``auto`` resolved from the rewards stored so far (then
        fixed and saved with the model; before any reward is stored, from the declared ``reward_space``)."""
        if self._targets is not None:
            return self._targets
        if self.reward_targets is None:
            size = self.replay_buffer.size() if getattr(self, "replay_buffer", None) is not None else 0
            seen = self._buffer_rewards(0, size) if size else None
            targets = resolve_targets(self.reward_transform, self.reward_dim or 1, self._declared_low, seen)
            if not size:
                return RewardTargets(targets, self.reward_model)
            self.reward_targets = targets
            if self.verbose >= 1:
                print(f"RLAP reward-model targets per objective: {targets}")
        self._targets = RewardTargets(self.reward_targets, self.reward_model)
        return self._targets

    def _buffer_rewards(self, start: int, stop: int) -> np.ndarray:
        """Reward vectors of buffer rows ``start`` up to ``stop`` (modulo the buffer size), all envs, ``(k, m)``."""
        rows = np.arange(start, stop) % self.replay_buffer.buffer_size
        return self.replay_buffer.vector_rewards[rows].reshape(-1, self.replay_buffer.reward_dim)

    def _prepare_reward_fit(self) -> None:
        """Before a train() call's gradient steps: merge new rewards into the statistics, warn about rewards
        the targets cannot represent, and score the model on the newest transition (not yet trained on)."""
        targets = self.targets()
        pos = self.replay_buffer.pos
        pending = (pos - self._stats_pos) % self.replay_buffer.buffer_size
        if pending >= STATS_EVERY or (pending and float(self.reward_model.reward_count) == 0):
            new = self._buffer_rewards(self._stats_pos, self._stats_pos + pending)
            new = new[np.isfinite(new).all(axis=1)]
            if len(new):
                self.reward_model.update_statistics(new)
                warn_unrepresentable(targets.targets, new, self._unrepresentable_warned, f"info[{self.reward_key!r}]")
                for j, kind in enumerate(targets.targets):
                    check_reward_range(kind, new[:, j], f"info[{self.reward_key!r}] (objective {j})")
            self._stats_pos = pos
        self._fit_calls += 1
        if self._fit_calls % FIT_EVERY == 0:
            self._score_newest_transition(targets)

    def load_replay_buffer(self, *args: Any, **kwargs: Any) -> None:
        super().load_replay_buffer(*args, **kwargs)
        # The loaded rewards were merged into the saved statistics when they were first stored.
        self._stats_pos = self.replay_buffer.pos

    def _score_newest_transition(self, targets: RewardTargets) -> None:
        if self.replay_buffer.size() == 0:
            return
        row = (self.replay_buffer.pos - 1) % self.replay_buffer.buffer_size
        obs = self.replay_buffer.observations[row]
        if self._vec_normalize_env is not None:
            obs = self._vec_normalize_env.normalize_obs(obs)
        rewards = th.as_tensor(self.replay_buffer.vector_rewards[row], device=self.device)
        if not th.isfinite(rewards).all():
            return
        # Scoring, not fitting: a BatchNorm layer normalises the one transition by its running statistics.
        with th.no_grad(), batch_statistics_frozen(self.reward_model):
            actions = th.as_tensor(self.replay_buffer.actions[row], device=self.device)
            predicted = self.reward_model(th.as_tensor(obs, device=self.device), actions)
            truth = targets.transform(rewards)
        self._fit_window.append((predicted.cpu().numpy(), truth.cpu().numpy()))

    def fit_quality(self) -> dict[str, float]:
        """Per objective, R^2 and Spearman correlation of the reward model's predictions with the fitted
        targets of held-back transitions (each scored before any gradient step saw it), over the last
        ``FIT_WINDOW`` of them: ``rlap/fit_r2_obj{j}``, ``rlap/fit_spearman_obj{j}``."""
        if len(self._fit_window) < 20:
            return {}
        predicted = np.concatenate([p for p, _ in self._fit_window])
        truth = np.concatenate([t for _, t in self._fit_window])
        stats: dict[str, float] = {}
        for j in range(truth.shape[1]):
            residual = float(((truth[:, j] - predicted[:, j]) ** 2).sum())
            total = float(((truth[:, j] - truth[:, j].mean()) ** 2).sum())
            stats[f"rlap/fit_r2_obj{j}"] = 1.0 - residual / total if total > 0 else float("nan")
            stats[f"rlap/fit_spearman_obj{j}"] = spearman(predicted[:, j], truth[:, j])
        return stats

    def _warn_unfitted(
        self, fit: dict[str, float], objectives: list[int], fix: str, primary: list[int], primary_role: str
    ) -> None:
        """Warn once per objective the planner relies on (``objectives`` and ``primary``) whose held-back fit in
        ``fit`` (:meth:`fit_quality`) has both R^2 below ``UNFITTED_R2`` and Spearman correlation below
        ``UNFITTED_SPEARMAN``, once the model has had ``UNFITTED_UPDATES`` updates and the window holds
        ``UNFITTED_ROWS`` rows. The warning names the line of the user's call (``model.learn(...)``).

        :param objectives: the objectives the planner optimises
        :param fix: how to take one of them out of the planner's search (the variant's argument)
        :param primary: the objectives the planner's choice rests on, never to be taken out: the advice for
            these is to check their reward and target
        :param primary_role: what makes an objective of ``primary`` primary (the variant's argument)
        """
        rows = sum(len(predicted) for predicted, _ in self._fit_window)
        if self._n_updates < UNFITTED_UPDATES or rows < UNFITTED_ROWS:
            return
        for j in sorted(set(objectives) | set(primary)):
            r2 = fit.get(f"rlap/fit_r2_obj{j}", float("nan"))
            rho = fit.get(f"rlap/fit_spearman_obj{j}", float("nan"))
            # NaN (a constant objective on the window: nothing to fit) is not a verdict.
            if not (r2 < UNFITTED_R2 and rho < UNFITTED_SPEARMAN) or j in self.unfitted_warned:
                continue
            self.unfitted_warned.add(j)
            if self._settled(j):
                warn_at_caller(
                    f"RLAP's reward model fits objective {j} poorly (held-back R^2 {r2:.3g}, Spearman {rho:.3g}: "
                    f"rlap/fit_r2_obj{j}, rlap/fit_spearman_obj{j}) because that objective no longer varies: over "
                    f"the last {rows} held-back transitions its rewards hardly differ (as when a task is mastered "
                    "and every step earns the same reward). Nothing is wrong with the model, but the planner cannot "
                    "rank actions by this objective now: where it plans, the other objectives decide. Warned once."
                )
                continue
            check = (
                f"check its reward (does the action change it in one step? is it info[{self.reward_key!r}][{j}]?) "
                "and its reward_transform ('auto' or 'standardize' where rewards can be <= 0)"
            )
            if j in primary:
                advice = (
                    f"It is the primary objective ({primary_role}), which the planner's choice rests on: keep it, "
                    f"and {check}. A primary objective should be one the action changes in one step and the model "
                    "fits, e.g. the proximity of the bound that ends the episode, or the env's own reward where "
                    "no state bound does (the guide 'RLAP on your own env', on choosing the objectives)."
                )
            else:
                advice = f"Fix: {check}; if it stays unfitted, {fix}."
            warn_at_caller(
                f"RLAP's reward model has not fitted objective {j}, which the planner uses: after "
                f"{self._n_updates} reward-model updates, over the last {rows} held-back transitions, its fit R^2 "
                f"is {r2:.3g} and its Spearman correlation {rho:.3g} (rlap/fit_r2_obj{j}, rlap/fit_spearman_obj{j}; "
                f"both below {UNFITTED_R2:g} and {UNFITTED_SPEARMAN:g}), so the planner searches noise along it. "
                f"{advice} Warned once."
            )

    def _settled(self, objective: int) -> bool:
        """Whether the held-back targets of ``objective`` (the fit window) hardly vary against its spread over
        training: a settled objective, which no model can rank actions by."""
        truth = np.concatenate([t for _, t in self._fit_window])[:, objective]
        low, high = np.percentile(truth, [25, 75])
        reference = float(self.targets().target_spread()[objective])
        return reference > 0 and high - low < SETTLED_FRACTION * reference

    def _reward_model_loss(self, data: VectorRewardReplayBufferSamples) -> th.Tensor | None:
        """The reward model's regression loss on the (transformed) reward vectors of ``data``, or ``None`` where
        no row is finite.

        Rows whose reward vector is NaN or inf are left out (counted, warned once) rather than fitted.
        """
        targets_of = self.targets()
        targets = targets_of.transform(data.vector_rewards)
        observations, actions = data.observations, data.actions
        if not th.isfinite(targets).all():
            finite = th.isfinite(targets).all(dim=1)
            n_bad = int((~finite).sum())
            if self.nonfinite_reward_rows == 0:
                warnings.warn(
                    f"NaN or inf in info[{self.reward_key!r}]: those transitions are left out of the reward model's "
                    "fit (counted in rlap/nonfinite_reward_rows; warned once)",
                    RuntimeWarning,
                    stacklevel=3,
                )
            self.nonfinite_reward_rows += n_bad
            if n_bad == len(finite):
                return None
            targets, observations, actions = targets[finite], observations[finite], actions[finite]
        return targets_of.loss(self.reward_model(observations, actions), targets)

    def _critic_and_reward_step(
        self, critic_loss: th.Tensor, data: VectorRewardReplayBufferSamples
    ) -> tuple[float, float]:
        """One optimizer step of the critic on ``critic_loss`` and one regression step of the reward model on the
        same minibatch ``data``; both losses are checked before either step.

        The two graphs share no tensor, so one backward pass through both gives each network exactly the gradients
        of its own pass (bitwise: the base's critic trains as without the reward model), for one autograd run
        instead of two.

        :return: the critic's loss and the reward model's (NaN where no row of ``data`` has a finite reward)
        """
        critic_value = checked("critic loss", critic_loss)
        reward_loss = self._reward_model_loss(data)
        losses = [critic_loss]
        self.critic.optimizer.zero_grad()
        if reward_loss is not None:
            reward_value = checked("reward-model loss", reward_loss)
            losses.append(reward_loss)
            self.reward_model.optimizer.zero_grad()
        th.autograd.backward(losses)
        self.critic.optimizer.step()
        if reward_loss is None:
            return critic_value, float("nan")
        self.reward_model.optimizer.step()
        return critic_value, reward_value

    def _count_blind(self, obs: th.Tensor) -> None:
        """At every ``PROBE_EVERY``-th call: count, per objective, the states at which the model's predictions for
        uniform probe actions spread less than ``BLIND_FRACTION`` of the objective's spread in the replay buffer
        (:meth:`_warn_blind` warns where it holds). Under RLAP-MOP also sum the probes' conflict
        (:meth:`_count_conflict`)."""
        calls, self._probe_calls = self._probe_calls, self._probe_calls + 1
        if calls % PROBE_EVERY:
            return
        targets = self.targets()
        k, n_probe = len(obs), len(self._probe_actions)
        self._probed_states += k
        values = self.reward_model(obs.repeat_interleave(n_probe, dim=0), self._probe_actions.repeat(k, 1))
        if isinstance(getattr(self, "planner", None), MultiObjectivePlanner):
            self._count_conflict(values.reshape(k, n_probe, -1))
        spread = targets.spread_space(values).reshape(k, n_probe, -1).std(dim=1)
        reference = targets.target_spread().to(spread.dtype)
        blind = ((spread < BLIND_FRACTION * reference) & (reference > 0)).sum(dim=0).cpu().numpy()
        self._blind_counts += blind

    def _warn_blind(self, stats: dict[str, float]) -> None:
        """Warn once per objective that stays blind (:data:`BLIND_ALARM` of the probed states in
        :data:`BLIND_WINDOWS` log windows in a row, after :data:`BLIND_UPDATES` updates), from a log window's
        ``stats``; called at every log dump."""
        for j in range(self.reward_dim or 1):
            fraction = stats.get(f"rlap/blind_fraction_obj{j}")
            if fraction is None:  # no planned state probed in this window: the streak waits
                continue
            held = fraction >= BLIND_ALARM and self._n_updates >= BLIND_UPDATES
            self._blind_streaks[j] = self._blind_streaks.get(j, 0) + 1 if held else 0
            if self._blind_streaks[j] < BLIND_WINDOWS or j in self.blind_warned:
                continue
            self.blind_warned.add(j)
            warn_at_caller(
                f"RLAP's reward model is blind to objective {j}: at {fraction:.0%} of the planned states it probed in "
                f"the last log window (and at least {BLIND_ALARM:.0%} in each of the {BLIND_WINDOWS} windows before "
                f"it, after {self._n_updates} updates) its predictions for {PROBE_ACTIONS} uniform actions spread "
                f"less than {BLIND_FRACTION:g} of the objective's spread in the replay buffer, so the planner cannot "
                "rank actions by it. Likely causes: a reward_transform that cannot represent the objective (e.g. "
                "'log' on rewards <= 0; try 'auto' or 'standardize') or an objective the action does not change. "
                f"Counted in rlap/blind_fraction_obj{j}; see rlap/fit_r2_obj{j}. Warned once."
            )

    def _count_conflict(self, values: th.Tensor) -> None:
        """Sum, over states, the share of pairs of probe actions that the planning objectives order differently
        (each action better on one of them: neither dominates), from the model's predictions ``values``
        ``(k, n_probe, m)`` (in the fitted space, whose order is the rewards'). Near 0 the objectives agree on
        every action, so a Pareto front as large as the population is copies of one action (collapsed); toward 1
        they trade off, and such a front is spread along the trade-off (saturated)."""
        objectives = self._optimised_objectives()[0]
        planned = values[:, :, objectives]
        better = (planned[:, :, None, :] > planned[:, None, :, :]).any(dim=-1)
        worse = (planned[:, :, None, :] < planned[:, None, :, :]).any(dim=-1)
        n_probe = planned.shape[1]
        conflict = (better & worse).flatten(1).sum(dim=1) / (n_probe * (n_probe - 1))
        self._conflict_total += float(conflict.sum())
        self._conflict_states += len(values)

    def _reward_fit_stats(self) -> dict[str, float]:
        """The learner's ``rlap/*`` scalars of a log window (the blind fractions where its planned states were
        probed)."""
        stats: dict[str, float] = {"rlap/nonfinite_reward_rows": self.nonfinite_reward_rows}
        if self._probed_states:
            for j, count in enumerate(self._blind_counts):
                stats[f"rlap/blind_fraction_obj{j}"] = float(count) / self._probed_states
        if self._conflict_states:
            stats["rlap/objective_conflict"] = self._conflict_total / self._conflict_states
        return stats
