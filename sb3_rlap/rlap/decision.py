"""RLAP's decision module: in the dangerous region the planner chooses the action, elsewhere the base algorithm's
own exploration does; the guards decide what is done with a plan (executed, clipped, accepted)."""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_rlap.common.buffers import PlannedPairsBuffer
from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.planners import MultiObjectivePlanner, Planner, PlanningModel
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen
from sb3_rlap.rlap.critic_trust import CriticTrust
from sb3_rlap.rlap.search_memory import SearchMemory

#: ``planning=``: what RLAP does with a plan. ``"paper"`` is Pan et al.'s algorithm: every plan executed and
#: imitated; ``"guarded"`` executes, stores and imitates a plan only where the critic prefers it to the policy's
#: own action, the Q-filter of Nair et al. 2018 applied to both; ``"auto"`` has the
#: guarded mode's guards, in force only while the critic is trusted (:class:`~sb3_rlap.rlap.critic_trust.CriticTrust`:
#: it ranks the replay buffer's transitions as their realised returns do), the paper's behaviour otherwise. The
#: other arguments of the guard (``execute_plans``, ``trust_region``, ``plan_acceptance``, ``imitation_filter``)
#: default to the preset's values and override them one by one.
PLANNING_PRESETS: dict[str, dict[str, Any]] = {
    "paper": dict(execute_plans=True, trust_region=math.inf, plan_acceptance="always", imitation_filter="none"),
    "guarded": dict(execute_plans=True, trust_region=math.inf, plan_acceptance="q", imitation_filter="q"),
    "auto": dict(execute_plans=True, trust_region=math.inf, plan_acceptance="q", imitation_filter="q"),
}


@dataclass(frozen=True)
class Guards:
    """The guards in force at one step: a trust region (``inf``: none), the acceptance test, the imitation filter
    (``"all"``: every pair left out, no imitation)."""

    trust_region: float
    plan_acceptance: str
    imitation_filter: str

    @property
    def judges(self) -> bool:
        """Whether a plan must be compared with the policy's own action before it is executed."""
        return math.isfinite(self.trust_region) or self.plan_acceptance != "always"


#: The guards while they are not in force (``planning="auto"`` with a critic not trusted): the paper's, none.
NO_GUARDS = Guards(math.inf, "always", "none")


def resolve_guards(planning: str, **guards: Any) -> dict[str, Any]:
    """The guard arguments of the ``planning`` preset, each one given (not ``None``) overriding its preset value.

    :param planning: a name of :data:`PLANNING_PRESETS`
    :param guards: ``execute_plans``, ``trust_region``, ``plan_acceptance``, ``imitation_filter``
    :raises ValueError: an unknown preset or a value out of range
    """
    if planning not in PLANNING_PRESETS:
        raise ValueError(f"planning must be one of {sorted(PLANNING_PRESETS)}, got {planning!r}")
    preset = PLANNING_PRESETS[planning]
    resolved = {name: preset[name] if value is None else value for name, value in guards.items()}
    if not float(resolved["trust_region"]) > 0:
        raise ValueError(
            f"trust_region must be > 0 (in the scaled action box [-1, 1]; inf: none), got {resolved['trust_region']}"
        )
    if resolved["plan_acceptance"] not in ("always", "q"):
        raise ValueError(f"plan_acceptance must be 'always' or 'q', got {resolved['plan_acceptance']!r}")
    if resolved["imitation_filter"] not in ("none", "q", "all"):
        raise ValueError(f"imitation_filter must be 'none', 'q' or 'all', got {resolved['imitation_filter']!r}")
    return resolved


class DecisionModule(OffPolicyAlgorithm):
    """The decision module of :class:`sb3_rlap.rlap.RLAP` (a mixin): ``_sample_action`` hands the states in
    danger to the planner during training, ``predict(plan=True)`` at inference.

    Per log window it counts the steps decided and planned, the planner's calls and time, the Pareto-set
    sizes and the plans the acceptance test rejected (:meth:`_decision_stats`).
    """

    # Set by RLAP, which owns the arguments and checks them together before any part is built
    # (RLAP.__init__: the arguments and training state; RLAP._setup_model: the parts built from them), or by the
    # SB3 algorithm (policy, critic) and the base side (_critic_value). The decision module reads them.
    policy: Any
    critic: Any
    planner: Planner
    planning_model: PlanningModel
    reward_model: Any
    danger_region: DangerRegion
    planned_pairs: PlannedPairsBuffer | None
    planner_rng: np.random.Generator | None
    inference_planner_rng: np.random.Generator
    observations_normalized: bool
    warm_start: bool
    execute_plans: bool
    trust_region: float
    plan_acceptance: str
    imitation_filter: str
    acceptance_margin: float
    planning: str
    critic_trust: CriticTrust
    plan_listener: Any
    planner_fallbacks: int
    total_planned_steps: int
    warm_generations: int | None
    search_memory: SearchMemory
    _count_blind: Callable[[th.Tensor], None]  # the reward learner's
    _critic_value: Callable[[th.Tensor, th.Tensor], th.Tensor]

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
        if self.plan_acceptance != "always" and offered:
            stats["rlap/plan_rejected_fraction"] = self._rejected_steps / offered
        if isinstance(self.planner, MultiObjectivePlanner) and self._pareto_states:
            stats["rlap/pareto_size"] = self._pareto_total / self._pareto_states
            # A full front (pareto_size = population) is a real trade-off when spread, collapsed when 0.
            stats["rlap/front_spread"] = self._front_spread_total / self._pareto_states
        stats["rlap/critic_trust"] = self.critic_trust.value
        stats["rlap/critic_trust_rank"] = self.critic_trust.estimates["rank"]
        if self.planning == "auto":
            stats["rlap/guards_in_force"] = float(self.critic_trust.trusted)
        return stats

    def guards(self) -> Guards:
        """The guards in force now: the model's own, except under ``planning="auto"`` while the critic is not
        trusted (none: the paper's behaviour)."""
        if self.planning == "auto" and not self.critic_trust.trusted:
            return NO_GUARDS
        return Guards(self.trust_region, self.plan_acceptance, self.imitation_filter)

    def _estimate_critic_trust(self) -> None:
        """Re-estimate :attr:`critic_trust` from the replay buffer."""
        normalize = self._vec_normalize_env.normalize_obs if self._vec_normalize_env is not None else None
        with batch_statistics_frozen(self.policy):  # an estimate: the buffer's newest states leave BatchNorm's alone
            self.critic_trust.update(
                self.num_timesteps,
                self.replay_buffer,  # type: ignore[arg-type]
                self.gamma,
                q_value=self._critic_value,
                policy_action=lambda obs: self.policy._predict(obs, deterministic=True),
                to_network=(lambda obs: obs) if normalize is None else normalize,  # type: ignore[arg-type]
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
        :param check_blind: count (and warn once about) objectives the model cannot tell actions apart by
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
                warm = th.as_tensor(policy_actions[finite], device=self.device) if self.warm_start else None
                result = self.search_memory.plan(
                    self.planner,
                    obs_tensor,
                    self.planning_model,
                    rng,
                    warm,
                    None if envs is None else envs[finite],
                    self.warm_generations,
                )
                # A planner (planner_class= is public) may return actions outside the box: clipped, as SB3 clips
                # its own; a NaN or inf plan is a failed search, not a plan at the box's edge.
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
        if len(danger):
            start = time.perf_counter()
            planned, rows, pareto_total, spread_total = self._plan(
                obs[danger], buffer_action[danger], self.planner_rng, check_blind=True, envs=danger
            )
            self._pareto_total += pareto_total
            self._front_spread_total += spread_total
            self._pareto_states += len(rows)
            guards = self.guards()
            if self.plan_listener is not None or guards.judges:
                planned, rows = self._guard_plans(obs[danger], planned, rows, danger, guards)
            if self.execute_plans:
                buffer_action[danger[rows]] = planned[rows]
                action = self.policy.unscale_action(buffer_action)
            self._planner_time += time.perf_counter() - start
            self._planner_calls += 1 if self.planner.batched else len(danger)
            self._planned_steps += len(rows)
            self.total_planned_steps += len(rows)
            self.planned_pairs.add(raw_obs[danger][rows], planned[rows])
        return action, buffer_action

    def _judge_plans(
        self, obs: np.ndarray, planned: np.ndarray, rows: np.ndarray, guards: Guards
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``guards``' trust region and acceptance test applied to the plans of ``rows``.

        :param obs: the states in danger as the networks see them, ``(k, obs_dim)``
        :param planned: their scaled actions (planned in ``rows``), ``(k, d)``
        :param rows: the rows that were planned
        :param guards: the guards to apply
        :return: the (clipped) actions, the policy's own, the critic's value of either and, per row of ``rows``,
            whether its plan is accepted
        """
        obs_tensor = th.as_tensor(obs, dtype=th.float32, device=self.device)
        with th.no_grad():
            own = self.policy._predict(obs_tensor, deterministic=True).cpu().numpy()
            if math.isfinite(guards.trust_region):
                planned = planned.copy()
                planned[rows] = np.clip(planned[rows], own[rows] - guards.trust_region, own[rows] + guards.trust_region)
            q_plan = self._critic_value(obs_tensor, th.as_tensor(planned, device=self.device)).cpu().numpy()
            q_own = self._critic_value(obs_tensor, th.as_tensor(own, device=self.device)).cpu().numpy()
        accepted = np.ones(len(rows), dtype=bool)
        if guards.plan_acceptance == "q":
            accepted = q_plan[rows] > q_own[rows] + self.acceptance_margin
        return planned, own, q_plan, q_own, accepted

    def _guard_plans(
        self, obs: np.ndarray, planned: np.ndarray, rows: np.ndarray, env_indices: np.ndarray, guards: Guards
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_judge_plans` during training: the rejections counted, the audit told of the plans.

        :param env_indices: the envs the rows belong to
        :return: the (clipped) actions and the rows whose plan stands
        """
        planned, own, q_plan, q_own, accepted = self._judge_plans(obs, planned, rows, guards)
        self._rejected_steps += int((~accepted).sum())
        if self.plan_listener is not None:
            self.plan_listener(env_indices[rows], planned[rows], own[rows], q_plan[rows], q_own[rows], accepted)
        return planned, rows[accepted]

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
        instead of the policy's (the paper's Fig. 5), under the rule training follows: the model's guards in force
        (:meth:`guards`; under ``planning="auto"`` as far as its critic is trusted now), so a rejected plan leaves
        the policy's action. ``guard=False`` executes every plan, as the paper does. Observations are taken as the
        networks see them (normalised, if the model has a ``VecNormalize``). Planning here draws from its own
        random stream and counts nothing, so it leaves training exactly as it was.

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
            guards = self.guards() if guard else NO_GUARDS
            if guards.judges:
                planned, _, _, _, accepted = self._judge_plans(obs[danger], planned, rows, guards)
                rows = rows[accepted]
            scaled[danger[rows]] = planned[rows]
            action = self.policy.unscale_action(scaled)
            action = action[0] if single else action
        return action, state
