"""RLAP's machinery as one component that an SB3 off-policy actor-critic gains (Pan et al. 2019).

Two action generators and a decision module: in the dangerous region (near the state bounds) a
planner over the learned reward model chooses the action; elsewhere the base algorithm's own
exploration does. Each gradient step also fits the reward model (regression on the reward vector,
same minibatch as the critic) and adds ``lambda * MSD`` between the actor's actions and the ``H``
newest planned actions to the actor's loss. The base's update with these two additions lives in
:mod:`sb3_rlap.rlap.td3_updates` (DDPG, TD3) and :mod:`sb3_rlap.rlap.sac_updates` (SAC); which planner
plans lives in :mod:`sb3_rlap.rlap.planning` (SOP, MOP).
"""

from __future__ import annotations

import math
import time
import warnings
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_rlap.common.actor_learning_rate import SeparateActorLearningRate
from sb3_rlap.common.buffers import PlannedPairsBuffer, VectorRewardReplayBuffer, VectorRewardReplayBufferSamples
from sb3_rlap.common.danger_region import DangerRegion, FeatureFunction
from sb3_rlap.common.policies import RewardModelPolicy
from sb3_rlap.common.reward_model import (
    RewardTargets,
    check_reward_range,
    resolve_targets,
    validate_reward_transform,
    warn_unrepresentable,
)
from sb3_rlap.common.wrappers import UnitLinearReward
from sb3_rlap.planners import MultiObjectivePlanner, Planner, PlanningModel

#: A planned state's objective is "blind" when the model's predictions for PROBE_ACTIONS uniform actions
#: spread less than BLIND_FRACTION of that objective's spread in the replay buffer (in the fitted space).
PROBE_ACTIONS = 16
BLIND_FRACTION = 1e-3
#: The reward model's fit is scored on the newest transition of every FIT_EVERY-th train() call, before
#: any gradient step has seen it (a held-back sample), over a window of the last FIT_WINDOW such rows.
FIT_EVERY = 4
FIT_WINDOW = 500
#: Reward statistics are merged from the replay buffer every STATS_EVERY new transitions.
STATS_EVERY = 32


#: ``planning=``: what RLAP does with a plan. ``"paper"`` is Pan et al.'s algorithm: every plan executed and
#: imitated. The other arguments of the guard (``execute_plans``, ``trust_region``, ``plan_acceptance``,
#: ``imitation_filter``) default to the preset's values and override them one by one.
PLANNING_PRESETS: dict[str, dict[str, Any]] = {
    "paper": dict(execute_plans=True, trust_region=math.inf, plan_acceptance="always", imitation_filter="none"),
}


class NonFiniteLossError(RuntimeError, ValueError):
    """A loss became NaN or inf; raised before the optimizer step. (A ``ValueError`` too, so that
    rl-zoo3's tuning prunes such a trial instead of stopping the worker.)"""


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties; NaN when either side is constant)."""

    def ranks(x: np.ndarray) -> np.ndarray:
        order = np.argsort(x, kind="stable")
        ranked = np.empty(len(x))
        ranked[order] = np.arange(len(x), dtype=float)
        _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
        sums = np.bincount(inverse, weights=ranked)
        return (sums / counts)[inverse]

    ra, rb = ranks(np.asarray(a, dtype=float)), ranks(np.asarray(b, dtype=float))
    if ra.std() == 0 or rb.std() == 0:
        return float("nan")
    return float(np.corrcoef(ra, rb)[0, 1])


class SoftUpdate:
    """Polyak averaging of target networks, as SB3's ``polyak_update`` (bitwise the same result), on
    parameter lists gathered once and with one fused multiply and one fused add for all of them.

    :param pairs: ``(network, target network)`` pairs
    """

    def __init__(self, *pairs: tuple[th.nn.Module, th.nn.Module]) -> None:
        self.sources: list[th.Tensor] = [p for source, _ in pairs for p in source.parameters()]
        self.targets: list[th.Tensor] = [p for _, target in pairs for p in target.parameters()]
        if len(self.sources) != len(self.targets):
            raise ValueError("a network and its target must have the same parameters")

    @th.no_grad()
    def __call__(self, tau: float) -> None:
        th._foreach_mul_(self.targets, 1.0 - tau)
        th._foreach_add_(self.targets, self.sources, alpha=tau)


def _has_linear_reward(env: gym.Env) -> bool:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, LinearReward):
            return True
        env = env.env
    return False


def scalarize_mo_env(env: GymEnv | str | None, verbose: int = 0) -> GymEnv | None:
    """Make ``env`` if it is an id; wrap an MO-Gymnasium env (vector reward) in ``LinearReward``."""
    if env is None:
        return None
    env = maybe_make_env(env, verbose)
    if isinstance(env, gym.Env) and hasattr(env.unwrapped, "reward_space") and not _has_linear_reward(env):
        env = UnitLinearReward(env)
        if verbose >= 1:
            print("Wrapping the MO-Gymnasium env in LinearReward (unit weights): scalar reward = sum of objectives")
    return env


class RLAP(SeparateActorLearningRate):
    """Additional planning near the state bounds, for an SB3 off-policy actor-critic (a mixin).

    Arguments are those of the SB3 base algorithm (``learning_rate`` is the critic's) plus:

    :param actor_learning_rate: the actor's learning rate or schedule (``None``: ``learning_rate``)
    :param state_bounds: ``(2, obs_dim)`` low/high bounds of the state, ``+-inf`` for unbounded
        dimensions; as in the paper they need not end the episode (a velocity bound may only start
        planning); ``None`` reads the env's ``state_bounds`` attribute
    :param danger_fraction: plan where ``|s_i - c_i| > danger_fraction * half_width_i`` for some
        bounded dimension ``i`` (on the raw observation, before any ``VecNormalize``)
    :param reward_key: info key of the reward vector (MO-Gymnasium's ``LinearReward`` writes
        ``"vector_reward"``)
    :param reward_dim: number of objectives ``m``; ``None`` reads the env's ``reward_space``
    :param objective_weights: weights of the objectives where they are summed (the SOP planner's
        fitness, MOP's ``aggregate`` rule); default ones
    :param population_size: the planner's population ``N``
    :param n_generations: the planner's generations per plan
    :param msd_coef: initial ``lambda`` of the MSD term (paper: 1)
    :param msd_coef_growth: ``lambda <- lambda * (1 + msd_coef_growth)`` per finished episode
        (the paper's ``lambda_c``: 1e-3 for the cart-pole, 3e-4 for palpation)
    :param planned_batch_size: ``H``, the number of newest planned pairs in the MSD term
    :param planner_backend: ``"pymoo"`` (the default) or ``"torch"``
    :param reward_transform: what each objective of the reward model is fitted to: ``"auto"`` (log r where
        an objective is declared ``>= 0`` and its rewards before the first fit are all ``> 0``, standardised
        targets elsewhere), ``"log"``, ``"standardize"``, ``"none"`` (the paper's) or ``"sigmoid"``, for all
        objectives or as a list with one per objective (see :mod:`sb3_rlap.common.reward_model`)
    :param reward_learning_rate: the reward model's learning rate (``None``: ``policy_kwargs``'s
        ``reward_learning_rate``, else the paper's Adam default 1e-3)
    :param warm_start: seed part of the planner's initial population with the policy's action
        (off by default, as in the paper)
    :param danger_features: bounded features of the raw observation that also define the dangerous region, a
        vectorised function ``obs (n, obs_dim) -> (n, k)`` (``None`` reads the env's ``danger_features``
        attribute): a state is in danger when a feature is beyond ``danger_fraction`` of its bound
    :param feature_bounds: ``(2, k)`` low/high of the features (``None``: the env's ``feature_bounds``)
    :param planning: the preset of the four guard arguments below: ``"paper"`` (Pan et al.: every plan
        executed and imitated); each argument given explicitly overrides its preset value
    :param execute_plans: execute the planned action in the dangerous region (the paper); ``False``
        plans and stores the pairs for the MSD term but executes the base's own exploratory action
    :param trust_region: ``delta``: clip each planned action to ``pi(s) +- delta`` in the scaled action box
        ``[-1, 1]^d`` (``pi(s)`` the deterministic policy's action); ``inf`` (the paper): no clip
    :param plan_acceptance: ``"always"`` (the paper) executes and imitates every plan; ``"q"`` only those the
        critic prefers to the policy's own action, ``Q(s, plan) > Q(s, pi(s)) + acceptance_margin`` (the
        minimum over the critics: conservative on TD3 and SAC); elsewhere the base's own action is executed
    :param acceptance_margin: the margin of ``plan_acceptance="q"``
    :param imitation_filter: ``"none"`` (the paper) imitates every stored plan; ``"q"`` (the Q-filter of
        Nair et al. 2018) leaves out of the MSD term, at every gradient step, the planned pairs whose action
        the current critic rates no higher than the actor's own action at that state
    """

    policy: Any  # the base's policy with RewardModelPolicy mixed in
    replay_buffer: VectorRewardReplayBuffer

    def __init__(
        self,
        policy: str | type[RewardModelPolicy],
        env: GymEnv | str,
        *,
        state_bounds: np.ndarray | list | None = None,
        danger_fraction: float = 0.8,
        danger_features: FeatureFunction | None = None,
        feature_bounds: np.ndarray | list | None = None,
        reward_key: str = "vector_reward",
        reward_dim: int | None = None,
        objective_weights: np.ndarray | list | None = None,
        population_size: int = 50,
        n_generations: int = 20,
        msd_coef: float = 1.0,
        msd_coef_growth: float = 1e-3,
        planned_batch_size: int = 64,
        planner_backend: str = "pymoo",
        reward_transform: str | list[str] = "auto",
        reward_learning_rate: float | None = None,
        warm_start: bool = False,
        planning: str = "paper",
        execute_plans: bool | None = None,
        trust_region: float | None = None,
        plan_acceptance: str | None = None,
        acceptance_margin: float = 0.0,
        imitation_filter: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        n_steps: int = 1,
        verbose: int = 0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        made = scalarize_mo_env(env, verbose)
        if made is not None and not isinstance(made.action_space, spaces.Box):
            raise TypeError(
                f"RLAP plans over a continuous action box: the action space must be gymnasium.spaces.Box, got "
                f"{made.action_space}. Use an env with continuous actions (or a discrete-action algorithm)."
            )
        if replay_buffer_class is not None and not issubclass(replay_buffer_class, VectorRewardReplayBuffer):
            raise TypeError(
                "replay_buffer_class must subclass sb3_rlap.common.buffers.VectorRewardReplayBuffer: the reward "
                f"model needs the stored reward vectors, got {replay_buffer_class.__name__}"
            )
        if n_steps != 1:
            raise ValueError(
                f"RLAP does not support n-step returns yet (n_steps={n_steps}): its replay buffer keeps one-step "
                "reward vectors for the reward model. Use n_steps=1."
            )
        if planning not in PLANNING_PRESETS:
            raise ValueError(f"planning must be one of {sorted(PLANNING_PRESETS)}, got {planning!r}")
        preset = PLANNING_PRESETS[planning]
        execute_plans = preset["execute_plans"] if execute_plans is None else execute_plans
        trust_region = preset["trust_region"] if trust_region is None else trust_region
        plan_acceptance = preset["plan_acceptance"] if plan_acceptance is None else plan_acceptance
        imitation_filter = preset["imitation_filter"] if imitation_filter is None else imitation_filter
        if not float(trust_region) > 0:
            raise ValueError(
                f"trust_region must be > 0 (in the scaled action box [-1, 1]; inf: none), got {trust_region}"
            )
        if plan_acceptance not in ("always", "q"):
            raise ValueError(f"plan_acceptance must be 'always' or 'q', got {plan_acceptance!r}")
        if imitation_filter not in ("none", "q"):
            raise ValueError(f"imitation_filter must be 'none' or 'q', got {imitation_filter!r}")
        if msd_coef < 0 or msd_coef_growth <= -1:
            raise ValueError(f"msd_coef must be >= 0 and msd_coef_growth > -1, got {msd_coef}, {msd_coef_growth}")
        # Copies: the caller's dicts stay as they were (and can be reused for another model).
        policy_kwargs = dict(policy_kwargs or {})
        if reward_learning_rate is not None:
            given = policy_kwargs.get("reward_learning_rate", reward_learning_rate)
            if given != reward_learning_rate:
                raise ValueError(
                    f"reward_learning_rate={reward_learning_rate} and policy_kwargs['reward_learning_rate']={given} "
                    "disagree: pass one of them"
                )
            policy_kwargs["reward_learning_rate"] = reward_learning_rate
        super().__init__(
            policy,
            made,  # type: ignore[arg-type]
            policy_kwargs=policy_kwargs,
            replay_buffer_class=replay_buffer_class or VectorRewardReplayBuffer,
            replay_buffer_kwargs=dict(replay_buffer_kwargs or {}),
            verbose=verbose,
            _init_setup_model=False,
            **kwargs,
        )
        self.state_bounds = state_bounds
        self.danger_fraction = danger_fraction
        self.danger_features = danger_features
        self.feature_bounds = feature_bounds
        self.reward_key = reward_key
        self.reward_dim = reward_dim
        self.objective_weights = objective_weights
        self.population_size = population_size
        self.n_generations = n_generations
        self.msd_coef = msd_coef
        self.msd_coef_growth = msd_coef_growth
        self.planned_batch_size = planned_batch_size
        self.planner_backend = planner_backend
        self.reward_transform = validate_reward_transform(reward_transform)
        self.warm_start = warm_start
        self.planning = planning
        self.execute_plans = bool(execute_plans)
        self.trust_region = float(trust_region)
        self.plan_acceptance = plan_acceptance
        self.acceptance_margin = acceptance_margin
        self.imitation_filter = imitation_filter
        # Called with every batch of planned states before they are executed (the planner audit's hook).
        self.plan_listener: Any = None
        # Training state that save()/load() carry: lambda, the planned pairs, the planner's RNG, the targets
        # resolved from the first rewards and how far the reward statistics have read the buffer.
        self.reward_targets: list[str] | None = None
        self._unrepresentable_warned: set[int] = set()
        self.current_msd_coef = msd_coef
        self._msd_episodes_seen = 0
        self.planned_pairs: PlannedPairsBuffer | None = None
        self.planner_rng: np.random.Generator | None = None
        # Set once training has seen VecNormalize-normalised observations (saved with the model).
        self.observations_normalized = False
        self._reset_planner_stats()
        self.planner_fallbacks = 0
        self.nonfinite_reward_rows = 0
        self.blind_warned: set[int] = set()
        self.total_planned_steps = 0  # over the model's life, unlike the rlap/* window
        if _init_setup_model:
            self._setup_model()

    # ----------------------------------------------------------------------------------------- setup
    def _resolve_from_env(self, name: str) -> Any:
        # has_attr first: a SubprocVecEnv worker asked for an attribute it lacks dies of it.
        if self.env is None or not self.env.has_attr(name):
            return None
        try:
            return self.env.get_attr(name)[0]
        except AttributeError:
            return None

    def _resolve_reward_dim(self) -> int:
        reward_space = self._resolve_from_env("reward_space")
        if self.reward_dim is None:
            if reward_space is None:
                raise ValueError(
                    "cannot tell how many objectives the env has: pass reward_dim=m, or use an env with a "
                    "reward_space (MO-Gymnasium) whose rewards are in info[reward_key] (wrap it in LinearReward)"
                )
            self.reward_dim = int(np.prod(reward_space.shape))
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
        return self.reward_dim

    def _setup_model(self) -> None:
        obs_space = self.observation_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(
                f"RLAP judges the dangerous region on a flat vector observation: the observation space must be a "
                f"1-D gymnasium.spaces.Box, got {obs_space}. Flatten the observation into the state vector whose "
                f"bounds end an episode (e.g. gymnasium's FlattenObservation) and use 'MlpPolicy'."
            )
        m = self._resolve_reward_dim()
        self._reset_planner_stats()
        weights = np.ones(m) if self.objective_weights is None else np.asarray(self.objective_weights, dtype=float)
        if weights.shape != (m,):
            raise ValueError(f"objective_weights must have one weight per objective, shape ({m},), got {weights.shape}")
        self.objective_weights = weights
        if self.state_bounds is None:
            self.state_bounds = self._resolve_from_env("state_bounds")
        if self.danger_features is None and self.feature_bounds is None:
            self.danger_features = self._resolve_from_env("danger_features")
            self.feature_bounds = self._resolve_from_env("feature_bounds")
        if self.state_bounds is None and self.danger_features is None:
            raise ValueError(
                "no bounds for the dangerous region: pass state_bounds=[[low...], [high...]] (shape (2, obs_dim), "
                "+-inf for unbounded dimensions) or give the env a state_bounds attribute (or bounded features: "
                "danger_features= with feature_bounds=)"
            )
        # The owners check their arguments, before any network is built.
        self.danger_region = DangerRegion(
            self.state_bounds, self.danger_fraction, obs_space.shape[0], self.danger_features, self.feature_bounds
        )
        self.state_bounds = self.danger_region.bounds
        self.feature_bounds = self.danger_region.feature_bounds
        self.planner = self._make_planner()
        if self.planned_pairs is None:
            action_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
            self.planned_pairs = PlannedPairsBuffer(self.planned_batch_size, obs_space.shape[0], action_dim)

        self.replay_buffer_kwargs.update(reward_dim=m, reward_key=self.reward_key)
        self.policy_kwargs["reward_dim"] = m
        super()._setup_model()
        self.reward_model = self.policy.reward_model
        # A new (empty) replay buffer: its rewards are merged into the statistics from its start.
        self._stats_pos = self.replay_buffer.pos
        if self.planner_rng is None:
            self.planner_rng = np.random.default_rng(self.seed)
        # predict(plan=True) draws from its own stream, so evaluating never changes training.
        self.inference_planner_rng = np.random.default_rng(None if self.seed is None else [self.seed, 1])
        self.planning_model = PlanningModel(
            predict_rewards=self.reward_model,
            to_rewards=lambda values: self.targets().untransform(values),
            q_value=self._planning_q_value,
        )
        probes = np.random.default_rng(0).uniform(-1.0, 1.0, size=(PROBE_ACTIONS, self.action_space.shape[0]))  # type: ignore[index]
        self._probe_actions = th.as_tensor(probes, dtype=th.float32, device=self.device)
        self._fit_window: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=FIT_WINDOW)
        self._fit_calls = 0
        self._targets: RewardTargets | None = None
        self._imitated_fraction: list[float] = []

    def _make_planner(self) -> Planner:
        """The variant's planner (SOP: GA on the weighted sum; MOP: NSGA-II and a selection rule)."""
        raise NotImplementedError

    def _planning_q_value(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The critic value the planner's Q-filter ranks candidates by, shape ``(N,)``."""
        raise NotImplementedError

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "reward_model",
            "planner",
            "danger_region",
            "planning_model",
            "inference_planner_rng",
            "_probe_actions",
            "_fit_window",
            "_declared_low",
            "_targets",
            "_imitated_fraction",
            "_soft_update",
            "plan_listener",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "policy.reward_model.optimizer"], variables

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, Any]:
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        # lambda keeps growing across learn() calls; only episodes finished from now on count.
        self._msd_episodes_seen = self._episode_num
        if self._vec_normalize_env is not None and self._vec_normalize_env.norm_obs:
            self.observations_normalized = True
        return result

    # ------------------------------------------------------------------------------- decision module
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
        raw_obs: np.ndarray,
        policy_actions: np.ndarray,
        rng: np.random.Generator,
        check_blind: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Scaled actions for ``obs`` in danger: the planner's, or the policy's where planning fails.

        :param obs: observations as the networks see them, ``(k, obs_dim)``
        :param raw_obs: the same, raw
        :param policy_actions: the scaled actions to fall back to, ``(k, d)``
        :param rng: the stream the search draws from
        :param check_blind: count (and warn once about) objectives the model cannot tell actions apart by
        :return: the actions, the rows that were planned, and the summed Pareto-set size of those
        """
        actions = policy_actions.copy()
        finite = np.isfinite(obs).all(axis=1)
        rows = np.flatnonzero(finite)
        pareto_total = 0
        if len(rows):
            obs_tensor = th.as_tensor(obs[finite], dtype=th.float32, device=self.device)
            with th.no_grad():
                warm = th.as_tensor(policy_actions[finite], device=self.device) if self.warm_start else None
                result = self.planner.plan(obs_tensor, self.planning_model, rng, warm)
                predicted = self.reward_model(obs_tensor, th.as_tensor(result.actions, device=self.device))
                if check_blind:
                    self._count_blind(obs_tensor)
            valid = np.isfinite(result.actions).all(axis=1) & th.isfinite(predicted).all(dim=1).cpu().numpy()
            rows = rows[valid]
            actions[rows] = result.actions[valid]
            pareto_total = int(result.pareto_sizes[valid].sum())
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
        return actions, rows, pareto_total

    def _count_blind(self, obs: th.Tensor) -> None:
        """Count, per objective, the states at which the model's predictions for uniform probe actions spread
        less than ``BLIND_FRACTION`` of the objective's spread in the replay buffer; warn once per objective."""
        targets = self.targets()
        k, n_probe = len(obs), len(self._probe_actions)
        values = self.reward_model(obs.repeat_interleave(n_probe, dim=0), self._probe_actions.repeat(k, 1))
        spread = targets.spread_space(values).reshape(k, n_probe, -1).std(dim=1)
        reference = targets.target_spread().to(spread.dtype)
        blind = ((spread < BLIND_FRACTION * reference) & (reference > 0)).sum(dim=0).cpu().numpy()
        self._blind_counts += blind
        for j in np.flatnonzero(blind):
            if j not in self.blind_warned:
                self.blind_warned.add(int(j))
                warnings.warn(
                    f"RLAP's reward model is blind to objective {j}: at a planned state its predictions for "
                    f"{n_probe} uniform actions spread less than {BLIND_FRACTION:g} of the objective's spread in the "
                    "replay buffer, so the planner cannot rank actions by it. Likely causes: a reward_transform "
                    "that cannot represent the objective (e.g. 'log' on rewards <= 0; try 'auto' or "
                    "'standardize'), an objective the action does not change, or a model not yet trained. "
                    f"Counted in rlap/blind_fraction_obj{j}; see rlap/fit_r2_obj{j}. Warned once.",
                    RuntimeWarning,
                    stacklevel=4,
                )

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        self._decision_steps += n_envs
        if self.num_timesteps < learning_starts:
            return action, buffer_action
        assert self._last_obs is not None and self.planner_rng is not None and self.planned_pairs is not None
        obs = np.asarray(self._last_obs)
        raw_obs = self._raw_obs(obs)
        danger = np.flatnonzero(self.danger_region(raw_obs))
        if len(danger):
            start = time.perf_counter()
            planned, rows, pareto_total = self._plan(
                obs[danger], raw_obs[danger], buffer_action[danger], self.planner_rng, check_blind=True
            )
            if self.plan_listener is not None or math.isfinite(self.trust_region) or self.plan_acceptance != "always":
                planned, rows = self._guard_plans(obs[danger], planned, rows, danger)
            if self.execute_plans:
                buffer_action[danger[rows]] = planned[rows]
                action = self.policy.unscale_action(buffer_action)
            self._planner_time += time.perf_counter() - start
            self._planner_calls += 1 if self.planner.batched else len(danger)
            self._pareto_total += pareto_total
            self._planned_steps += len(rows)
            self.total_planned_steps += len(rows)
            self.planned_pairs.add(raw_obs[danger][rows], planned[rows])
        return action, buffer_action

    def _guard_plans(
        self, obs: np.ndarray, planned: np.ndarray, rows: np.ndarray, env_indices: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The trust region and the acceptance test applied to the plans of ``rows``; the audit told of them.

        :param obs: the states in danger as the networks see them, ``(k, obs_dim)``
        :param planned: their scaled actions (planned in ``rows``), ``(k, d)``
        :param rows: the rows that were planned
        :param env_indices: the envs the rows belong to
        :return: the (clipped) actions and the rows whose plan stands
        """
        obs_tensor = th.as_tensor(obs, dtype=th.float32, device=self.device)
        with th.no_grad():
            own = self.policy._predict(obs_tensor, deterministic=True).cpu().numpy()
            if math.isfinite(self.trust_region):
                planned = planned.copy()
                planned[rows] = np.clip(planned[rows], own[rows] - self.trust_region, own[rows] + self.trust_region)
            q_plan = self._conservative_q(obs_tensor, th.as_tensor(planned, device=self.device)).cpu().numpy()
            q_own = self._conservative_q(obs_tensor, th.as_tensor(own, device=self.device)).cpu().numpy()
        accepted = np.ones(len(rows), dtype=bool)
        if self.plan_acceptance == "q":
            accepted = q_plan[rows] > q_own[rows] + self.acceptance_margin
            self._rejected_steps += int((~accepted).sum())
        if self.plan_listener is not None:
            self.plan_listener(env_indices[rows], planned[rows], own[rows], q_plan[rows], q_own[rows], accepted)
        return planned, rows[accepted]

    def _conservative_q(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The minimum over the base's critics (DDPG's one, TD3's and SAC's two), shape ``(N,)``."""
        return th.cat(self.critic(obs, actions), dim=1).min(dim=1).values  # type: ignore[attr-defined]

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        plan: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """As SB3's ``predict``; with ``plan=True`` observations in the dangerous region get the
        planner's action instead of the policy's (the paper's Fig. 5). Observations are taken as
        the networks see them (normalised, if the model has a ``VecNormalize``). Planning here draws
        from its own random stream and counts nothing, so it leaves training exactly as it was."""
        action, state = super().predict(observation, state, episode_start, deterministic)
        if not plan:
            return action, state
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        raw_obs = self._raw_obs(obs)
        danger = self.danger_region(raw_obs)
        if danger.any():
            scaled = self.policy.scale_action(np.asarray(action).reshape(len(obs), -1))
            scaled[danger], _, _ = self._plan(obs[danger], raw_obs[danger], scaled[danger], self.inference_planner_rng)
            action = self.policy.unscale_action(scaled)
            action = action[0] if single else action
        return action, state

    # ---------------------------------------------------------------------- the additions to training
    def _grow_msd_coef(self) -> None:
        finished = self._episode_num - self._msd_episodes_seen
        if finished > 0:
            self.current_msd_coef *= (1.0 + self.msd_coef_growth) ** finished
            self._msd_episodes_seen = self._episode_num

    def _planned_batch(self) -> tuple[th.Tensor, th.Tensor] | None:
        """The ``H`` newest planned pairs as the networks see them, or ``None`` when there are none or
        ``lambda`` is 0 (no imitation)."""
        assert self.planned_pairs is not None
        if len(self.planned_pairs) == 0 or self.current_msd_coef <= 0:
            return None
        obs, actions = self.planned_pairs.pairs()
        if self._vec_normalize_env is not None:
            obs = self._vec_normalize_env.normalize_obs(obs)  # type: ignore[assignment]
        return th.as_tensor(obs, device=self.device), th.as_tensor(actions, device=self.device)

    @staticmethod
    def _checked(name: str, loss: th.Tensor) -> float:
        """``loss`` as a float, raising before the optimizer step if it is NaN or inf."""
        value = loss.item()
        if not math.isfinite(value):
            raise NonFiniteLossError(
                f"RLAP {name} is {value}: training stopped before the optimizer step so the networks are not "
                f"corrupted. Check the env for NaN/inf observations or rewards, or lower the learning rates."
            )
        return value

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

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """As SB3's; an MO-Gymnasium env is wrapped in ``LinearReward`` first, as at construction."""
        super().set_env(scalarize_mo_env(env, self.verbose), force_reset)  # type: ignore[arg-type]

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
        with th.no_grad():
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

    def _train_reward_model(self, data: VectorRewardReplayBufferSamples) -> float:
        """One regression step of the reward model on the (transformed) reward vectors of ``data``.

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
                    stacklevel=2,
                )
            self.nonfinite_reward_rows += n_bad
            if n_bad == len(finite):
                return float("nan")
            targets, observations, actions = targets[finite], observations[finite], actions[finite]
        loss = targets_of.loss(self.reward_model(observations, actions), targets)
        value = self._checked("reward-model loss", loss)
        self.reward_model.optimizer.zero_grad()
        loss.backward()
        self.reward_model.optimizer.step()
        return value

    def _msd_term(
        self, actor_actions: th.Tensor, planned_obs: th.Tensor, planned_actions: th.Tensor
    ) -> tuple[th.Tensor, float]:
        """``lambda * MSD`` (paper eq. 12) and the MSD for the log; with ``imitation_filter="q"`` the pairs
        whose planned action the critic rates no higher than the actor's own count zero (Nair et al. 2018)."""
        squared = ((actor_actions - planned_actions) ** 2).sum(dim=1)
        if self.imitation_filter == "q":
            with th.no_grad():
                better = self._conservative_q(planned_obs, planned_actions) > self._conservative_q(
                    planned_obs, actor_actions.detach()
                )
            self._imitated_fraction.append(better.float().mean().item())
            squared = squared * better
        msd = squared.mean()
        return self.current_msd_coef * msd, msd.item()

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
        value = self._checked("actor loss", actor_loss)
        actor = self.actor  # type: ignore[attr-defined]
        actor.optimizer.zero_grad()
        actor_loss.backward()
        actor.optimizer.step()
        return value

    def _record_rlap_losses(self, reward_losses: list[float], msd_losses: list[float]) -> None:
        if reward_losses and not np.isnan(reward_losses).all():
            self.logger.record("rlap/reward_model_loss", np.nanmean(reward_losses))
        self.logger.record("rlap/msd_loss", np.mean(msd_losses) if msd_losses else 0.0)
        if self._imitated_fraction:
            self.logger.record("rlap/imitated_fraction", np.mean(self._imitated_fraction))
            self._imitated_fraction.clear()

    # -------------------------------------------------------------------------------------- logging
    def _reset_planner_stats(self) -> None:
        self._decision_steps = 0
        self._planned_steps = 0
        self._planner_calls = 0
        self._planner_time = 0.0
        self._pareto_total = 0
        self._rejected_steps = 0
        self._blind_counts = np.zeros(self.reward_dim or 1, dtype=np.int64)

    def planner_stats(self) -> dict[str, float]:
        """Planner statistics since the last log dump (the ``rlap/*`` scalars)."""
        stats = {
            "rlap/planned_fraction": self._planned_steps / max(self._decision_steps, 1),
            "rlap/planner_ms": 1000.0 * self._planner_time / max(self._planner_calls, 1),
            "rlap/planner_calls": self._planner_calls,
            "rlap/msd_coef": self.current_msd_coef,
            "rlap/planner_fallbacks": self.planner_fallbacks,
            "rlap/nonfinite_reward_rows": self.nonfinite_reward_rows,
        }
        if self.plan_acceptance != "always":
            offered = self._planned_steps + self._rejected_steps
            stats["rlap/plan_rejected_fraction"] = self._rejected_steps / max(offered, 1)
        if isinstance(self.planner, MultiObjectivePlanner):
            stats["rlap/pareto_size"] = self._pareto_total / max(self._planned_steps, 1)
        if self._planned_steps:
            for j, count in enumerate(self._blind_counts):
                stats[f"rlap/blind_fraction_obj{j}"] = float(count) / self._planned_steps
        stats.update(self.fit_quality())
        return stats

    def dump_logs(self) -> None:
        self._grow_msd_coef()
        for key, value in self.planner_stats().items():
            self.logger.record(key, value)
        self._reset_planner_stats()
        super().dump_logs()
