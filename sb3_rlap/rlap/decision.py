"""RLAP's decision module: in the dangerous region the planner chooses the action, elsewhere the base algorithm's
own exploration does; the guards decide whether a plan is executed, stored and imitated."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_rlap.common.buffers import PlannedPairsBuffer
from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.common.user_warnings import warn_at_caller
from sb3_rlap.planners import MultiObjectivePlanner, Planner, PlanningModel
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen
from sb3_rlap.rlap.critic_trust import CriticTrust
from sb3_rlap.rlap.search_memory import SearchMemory

#: ``planning=``: what RLAP does with a plan. ``"paper"`` is Pan et al.'s algorithm: every plan executed and
#: imitated. ``"guarded"`` executes, stores and imitates a plan only where the critic prefers it to the policy's own
#: action, ``Q(s, plan) > Q(s, pi(s))``, and leaves out of the imitation term, at every gradient step, the stored
#: pairs whose action the critic rates no higher than the actor's own (the Q-filter of Nair et al. 2018).
#: ``"auto"`` has the guarded mode's guards while the critic is trusted
#: (:class:`~sb3_rlap.rlap.critic_trust.CriticTrust`), the paper's behaviour otherwise.
PLANNING_MODES = ("paper", "guarded", "auto")
#: The planner is warned about (once per model) when it searches at more than PLANNED_SHARE_ALARM of the steps over
#: a span of at least PLANNED_SHARE_STEPS decided steps: from there on its cost outweighs the rest of RLAP's.
PLANNED_SHARE_ALARM = 0.25
PLANNED_SHARE_STEPS = 1000


def check_planning(planning: str) -> str:
    """``planning`` if it names a mode of :data:`PLANNING_MODES`.

    :raises ValueError: an unknown mode
    """
    if planning not in PLANNING_MODES:
        raise ValueError(f"planning must be one of {PLANNING_MODES}, got {planning!r}")
    return planning


class DecisionModule(OffPolicyAlgorithm):
    """The decision module of :class:`sb3_rlap.rlap.RLAP` (a mixin): ``_sample_action`` hands the states in
    danger to the planner during training, ``predict(plan=True)`` at inference, under one rule (:meth:`guarded`).

    Per log window it counts the steps decided and planned, the planner's calls and time, the Pareto-set
    sizes and the plans the guards rejected (:meth:`_decision_stats`).
    """

    # Set by RLAP (its arguments in __init__, the parts built from them in _setup_model), by the SB3 algorithm
    # (policy, critic), the imitation term (the planned pairs) and the base side (_critic_value); read here.
    policy: Any
    critic: Any
    planner: Planner
    planner_class: Any
    planning: str
    danger_fraction: float
    planning_model: PlanningModel
    reward_model: Any
    danger_region: DangerRegion
    planned_pairs: PlannedPairsBuffer | None
    inference_planner_rng: np.random.Generator
    _warm_generations: Callable[[], int | None]
    _count_blind: Callable[[th.Tensor], None]  # the reward learner's
    _critic_value: Callable[[th.Tensor, th.Tensor], th.Tensor]

    def _init_decision(self, critic_trust: CriticTrust) -> None:
        """The decision module's training state that ``save()`` carries (set in the constructor).

        :param critic_trust: how far the critic is trusted, for ``planning="auto"`` (the base side's rule)
        """
        self.critic_trust = critic_trust
        # Each env's final population of the previous step, for warm_generations.
        self.search_memory = SearchMemory()
        self.planner_rng: np.random.Generator | None = None  # seeded by set_random_seed, restored by load()
        # Set once training has seen VecNormalize-normalised observations.
        self.observations_normalized = False
        self.planner_fallbacks = 0
        self.total_planned_steps = 0  # over the model's life, unlike the rlap/* window
        # The planned-share alarm: given once per model; the steps decided and planned since its last verdict.
        self.planned_share_warned = False
        self._share_decided = 0
        self._share_planned = 0
        # Called with every batch of planned states before they are executed (the planner audit's hook; not saved).
        self.plan_listener: Any = None

    def _reset_decision_stats(self) -> None:
        self._decision_steps = 0
        self._planned_steps = 0
        self._planner_calls = 0
        self._planner_time = 0.0
        self._pareto_total = 0
        self._pareto_states = 0
        self._front_spread_total = 0.0
        self._rejected_steps = 0

    def _decision_stats(self) -> dict[str, float]:
        """The decision module's ``rlap/*`` scalars of the log window; a ratio without a denominator (no planner
        call, no planned step) is left out rather than logged as 0."""
        stats: dict[str, float] = {"rlap/planner_calls": self._planner_calls}
        if self._decision_steps:
            stats["rlap/planned_fraction"] = self._planned_steps / self._decision_steps
        if self._planner_calls:
            stats["rlap/planner_ms"] = 1000.0 * self._planner_time / self._planner_calls
        stats["rlap/planner_fallbacks"] = self.planner_fallbacks
        offered = self._planned_steps + self._rejected_steps
        if self.planning != "paper" and offered:
            stats["rlap/plan_rejected_fraction"] = self._rejected_steps / offered
        if isinstance(self.planner, MultiObjectivePlanner) and self._pareto_states:
            stats["rlap/pareto_size"] = self._pareto_total / self._pareto_states
            # A full front (pareto_size = population) is a real trade-off when spread, collapsed when 0.
            stats["rlap/front_spread"] = self._front_spread_total / self._pareto_states
        stats["rlap/critic_trust_rank"] = self.critic_trust.value
        if self.planning == "auto":
            stats["rlap/guards_in_force"] = float(self.critic_trust.trusted)
        return stats

    def guarded(self) -> bool:
        """Whether the guards are in force now: always under ``planning="guarded"``, while the critic is trusted
        under ``"auto"``, never under ``"paper"``."""
        return self.planning == "guarded" or (self.planning == "auto" and self.critic_trust.trusted)

    def _estimate_critic_trust(self) -> None:
        """Re-estimate :attr:`critic_trust` from the replay buffer, on the scales the critic sees."""
        env = self._vec_normalize_env
        with batch_statistics_frozen(self.policy):  # an estimate: the buffer's newest states leave BatchNorm's alone
            self.critic_trust.update(
                self.num_timesteps,
                self.replay_buffer,  # type: ignore[arg-type]
                self.gamma,
                q_value=self._critic_value,
                policy_action=lambda obs: self.policy._predict(obs, deterministic=True),
                to_network=(lambda obs: obs) if env is None else env.normalize_obs,  # type: ignore[arg-type]
                to_reward=(lambda reward: reward) if env is None else env.normalize_reward,
                device=self.device,
            )

    def _raw_obs(self, obs: np.ndarray) -> np.ndarray:
        """Observations in physical units (before VecNormalize), where the bounds are defined."""
        if self._vec_normalize_env is not None:
            return self._vec_normalize_env.unnormalize_obs(obs)  # type: ignore[return-value]
        if self.observations_normalized:
            raise ValueError(
                "this model was trained on VecNormalize-normalised observations, but has no VecNormalize now, so "
                "the dangerous region cannot be judged in physical units: give it the statistics, e.g. "
                "model.set_env(VecNormalize.load(path, venv)) or load(path, env=that VecNormalize)"
            )
        return obs

    def _plan(
        self,
        obs: np.ndarray,
        policy_actions: np.ndarray,
        rng: np.random.Generator,
        check_blind: bool = False,
        envs: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, int, float]:
        """Scaled actions for ``obs`` in danger: the planner's, clipped to the scaled action box ``[-1, 1]`` as SB3
        clips its own, or the policy's where planning fails (a NaN or inf plan, or reward model output).

        :param obs: observations as the networks see them, ``(k, obs_dim)``
        :param policy_actions: the scaled actions to fall back to, ``(k, d)``
        :param rng: the stream the search draws from
        :param check_blind: count (and warn about) objectives the model cannot tell actions apart by
        :param envs: the env of each row, during training (``warm_generations`` resumes their previous searches)
        :return: the actions, the rows that were planned, and the summed Pareto-set size and front spread of those
        """
        actions = policy_actions.copy()
        finite = np.isfinite(obs).all(axis=1)
        rows = np.flatnonzero(finite)
        pareto_total, spread_total = 0, 0.0
        if len(rows):
            obs_tensor = th.as_tensor(obs[finite], dtype=th.float32, device=self.device)
            with th.no_grad():
                result = self.search_memory.plan(
                    self.planner,
                    obs_tensor,
                    self.planning_model,
                    rng,
                    None if envs is None else envs[finite],
                    self._warm_generations(),
                )
                # A planner of the user's may return actions outside the box: clipped, as SB3 clips its own; a NaN
                # or inf plan is a failed search, not a plan at the box's edge.
                raw_plans = np.asarray(result.actions, dtype=np.float32)
                plans = np.clip(raw_plans, -1.0, 1.0)
                predicted = self.reward_model(obs_tensor, th.as_tensor(plans, device=self.device))
                if check_blind:
                    self._count_blind(obs_tensor)
            valid = np.isfinite(raw_plans).all(axis=1) & th.isfinite(predicted).all(dim=1).cpu().numpy()
            rows = rows[valid]
            actions[rows] = plans[valid]
            pareto_total = int(result.pareto_sizes[valid].sum())
            if result.front_spreads is not None:
                spread_total = float(np.nansum(result.front_spreads[valid]))
        n_fallbacks = len(obs) - len(rows)
        if n_fallbacks:
            if self.planner_fallbacks == 0:
                warnings.warn(
                    "RLAP planner fell back to the policy's action: NaN or inf in the observation or in the reward "
                    "model's output (counted in rlap/planner_fallbacks; warned once)",
                    RuntimeWarning,
                    stacklevel=3,
                )
            self.planner_fallbacks += n_fallbacks
        return actions, rows, pareto_total, spread_total

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """One environment step's decision, in order: the base's exploratory action; the states in danger; a plan
        for each; the guards' verdict on it; the plans that stand executed and stored for the imitation term."""
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        self._decision_steps += n_envs
        if self.critic_trust.due(self.num_timesteps):
            self._estimate_critic_trust()
        if self.num_timesteps < learning_starts:
            return action, buffer_action
        assert self._last_obs is not None and self.planner_rng is not None and self.planned_pairs is not None
        obs = np.asarray(self._last_obs)
        # SB3 keeps the observation before VecNormalize (whose clip unnormalize_obs cannot undo) for the buffer.
        raw_obs = self._raw_obs(obs) if self._vec_normalize_env is None else np.asarray(self._last_original_obs)
        danger = np.flatnonzero(self.danger_region(raw_obs))
        if not len(danger):
            return action, buffer_action
        start = time.perf_counter()
        planned, rows, pareto_total, spread_total = self._plan(
            obs[danger], buffer_action[danger], self.planner_rng, check_blind=True, envs=danger
        )
        self._pareto_total += pareto_total
        self._front_spread_total += spread_total
        self._pareto_states += len(rows)
        if self.plan_listener is not None or self.guarded():
            rows = self._guard_plans(obs[danger], planned, rows, danger)
        buffer_action[danger[rows]] = planned[rows]
        action = self.policy.unscale_action(buffer_action)
        self._planner_time += time.perf_counter() - start
        self._planner_calls += 1 if self.planner.batched else len(danger)
        self._planned_steps += len(rows)
        self.total_planned_steps += len(rows)
        self.planned_pairs.add(raw_obs[danger][rows], planned[rows])
        return action, buffer_action

    def _judge_plans(
        self, obs: np.ndarray, planned: np.ndarray, rows: np.ndarray, guarded: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The critic's verdict on the plans of ``rows`` against the policy's own actions.

        :param obs: the states in danger as the networks see them, ``(k, obs_dim)``
        :param planned: their scaled actions (planned in ``rows``), ``(k, d)``
        :param rows: the rows that were planned
        :param guarded: whether the guards are in force (else every plan is accepted)
        :return: the policy's own actions, the critic's value of the plans and of those and, per row of ``rows``,
            whether its plan is accepted
        """
        obs_tensor = th.as_tensor(obs, dtype=th.float32, device=self.device)
        with th.no_grad():
            own = self.policy._predict(obs_tensor, deterministic=True).cpu().numpy()
            q_plan = self._critic_value(obs_tensor, th.as_tensor(planned, device=self.device)).cpu().numpy()
            q_own = self._critic_value(obs_tensor, th.as_tensor(own, device=self.device)).cpu().numpy()
        accepted = q_plan[rows] > q_own[rows] if guarded else np.ones(len(rows), dtype=bool)
        return own, q_plan, q_own, accepted

    def _guard_plans(
        self, obs: np.ndarray, planned: np.ndarray, rows: np.ndarray, env_indices: np.ndarray
    ) -> np.ndarray:
        """:meth:`_judge_plans` during training: the rejections counted, the audit told of the plans.

        :param env_indices: the envs the rows belong to
        :return: the rows whose plan stands
        """
        own, q_plan, q_own, accepted = self._judge_plans(obs, planned, rows, self.guarded())
        self._rejected_steps += int((~accepted).sum())
        if self.plan_listener is not None:
            self.plan_listener(env_indices[rows], planned[rows], own[rows], q_plan[rows], q_own[rows], accepted)
        return rows[accepted]

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        plan: bool = False,
        guard: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """As SB3's ``predict``; with ``plan=True`` observations in the dangerous region get the planner's action
        instead of the policy's (the paper's Fig. 5), under the rule training follows: where the guards are in
        force (:meth:`guarded`), a plan the critic does not prefer leaves the policy's action. ``guard=False``
        executes every plan, as the paper does. Observations are taken as the networks see them (normalised, if
        the model has a ``VecNormalize``). Planning here draws from its own random stream and counts nothing, so
        it leaves training exactly as it was.

        :param plan: plan in the dangerous region
        :param guard: apply the model's guards to the plans (with ``plan=True``)
        """
        action, state = super().predict(observation, state, episode_start, deterministic)
        if not plan:
            return action, state
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        danger = np.flatnonzero(self.danger_region(self._raw_obs(obs)))
        if len(danger):
            scaled = self.policy.scale_action(np.asarray(action).reshape(len(obs), -1))
            planned, rows, _, _ = self._plan(obs[danger], scaled[danger], self.inference_planner_rng)
            if guard and self.guarded():
                rows = rows[self._judge_plans(obs[danger], planned, rows, guarded=True)[3]]
            scaled[danger[rows]] = planned[rows]
            action = self.policy.unscale_action(scaled)
            action = action[0] if single else action
        return action, state

    def _warn_planned_share(self) -> None:
        """Warn once per model where the planner searched at more than ``PLANNED_SHARE_ALARM`` of the steps decided
        over a span of at least ``PLANNED_SHARE_STEPS`` of them (log windows summed until there are as many): what
        it costs and which arguments plan less. Called at every log dump, before the window's counts are reset; the
        warning names the line of the user's call (``model.learn(...)``)."""
        self._share_decided += self._decision_steps
        self._share_planned += self._planned_steps + self._rejected_steps  # a rejected plan was searched too
        if self._share_decided < PLANNED_SHARE_STEPS:
            return
        share, decided = self._share_planned / self._share_decided, self._share_decided
        self._share_decided = self._share_planned = 0
        if share <= PLANNED_SHARE_ALARM or self.planned_share_warned:
            return
        self.planned_share_warned = True
        cheaper = [] if self._warm_generations() is not None else ["planner_kwargs=dict(warm_generations=5)"]
        if self.planner_class != "torch":
            cheaper.insert(0, "planner='torch'")
        searches = f"{self.planner.population_size} x {self.planner.n_generations}"
        warn_at_caller(
            f"RLAP searched a plan at {share:.0%} of the last {decided} steps (above {PLANNED_SHARE_ALARM:.0%}; "
            "rlap/planned_fraction counts the plans executed, rlap/plan_rejected_fraction those the guards "
            f"rejected). Each search evaluates the reward model and the critic on {searches} candidate actions, "
            "so planning now takes a large share of the training time (rlap/planner_ms is one search's time), and "
            f"on those steps the planner, not the policy, acts. To plan less, raise danger_fraction (now "
            f"{self.danger_fraction:g}: planning starts at that share of a bound's half-width), widen state_bounds "
            "/ feature_bounds, and bound only what the task must avoid"
            + (f"; to plan faster, {' or '.join(cheaper)}" if cheaper else "")
            + ". Warned once."
        )
