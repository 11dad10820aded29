"""RLAP's machinery as one component that an SB3 off-policy actor-critic gains (Pan et al. 2019).

Two action generators and a decision module: in the dangerous region (near the state bounds) a
planner over the learned reward model chooses the action; elsewhere the base algorithm's own
exploration does. Each gradient step also fits the reward model (regression on the reward vector,
same minibatch as the critic) and adds ``lambda * MSD`` between the actor's actions and the ``H``
newest planned actions to the actor's loss.

This module is the component itself: its arguments, their checks, the wiring and saving of its parts and
the ``rlap/*`` log. The parts, one job each: :mod:`sb3_rlap.rlap.decision` (the decision module and its
guards), :mod:`sb3_rlap.rlap.reward_learning` (the reward model's targets, statistics and fit checks),
:mod:`sb3_rlap.rlap.imitation` (the MSD term and the ``lambda`` schedule). The base's update with the two
additions lives in :mod:`sb3_rlap.rlap.td3_updates` (DDPG, TD3) and :mod:`sb3_rlap.rlap.sac_updates` (SAC);
which planner plans, in :mod:`sb3_rlap.rlap.planning` (SOP, MOP).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_rlap.common.actor_learning_rate import SeparateActorLearningRate
from sb3_rlap.common.buffers import PlannedPairsBuffer, VectorRewardReplayBuffer
from sb3_rlap.common.composition import check_mixins_first
from sb3_rlap.common.danger_region import DangerRegion, FeatureFunction
from sb3_rlap.common.env_util import scalarize_mo_env
from sb3_rlap.common.policies import RewardModelPolicy
from sb3_rlap.common.reward_model import validate_reward_transform
from sb3_rlap.common.user_warnings import warn_at_caller
from sb3_rlap.planners import MultiObjectivePlanner, Planner, PlanningModel, backend_planner
from sb3_rlap.rlap.critic_trust import CriticTrust
from sb3_rlap.rlap.decision import DecisionModule, resolve_guards
from sb3_rlap.rlap.imitation import Imitation
from sb3_rlap.rlap.reward_learning import RewardLearning
from sb3_rlap.rlap.search_memory import SearchMemory, resumable

#: The planner is warned about (once per model) when it runs at more than PLANNED_SHARE_ALARM of the steps over a
#: span of at least PLANNED_SHARE_STEPS decided steps: from there on its cost outweighs the rest of RLAP's.
PLANNED_SHARE_ALARM = 0.25
PLANNED_SHARE_STEPS = 1000
#: A planned step's cost in steps of SB3's DDPG (its learn() time per step), end to end: the slope of
#: RLAP-MOP's training time over DDPG's against the planned share (benchmarks/planner_speed.py,
#: benchmarks/planner_speed_result.txt: "b" of the fresh searches; the cart-pole's networks, net_arch=[50],
#: population 50 x 20 generations, one CPU thread). RLAP-SOP's: its plan time there plus the 1.7 DDPG steps
#: the rest of a planned step costs RLAP-MOP.
PLAN_COST_DDPG_STEPS = {("mop", "torch"): 4.3, ("mop", "pymoo"): 26.6, ("sop", "torch"): 3.0, ("sop", "pymoo"): 23.9}
#: The same slope with warm_generations=5 (the same fit's warm-started runs; measured for RLAP-MOP only): a run
#: of consecutive planned steps resumes every search after its first.
WARM_PLAN_COST_DDPG_STEPS = {("mop", "torch"): 2.3, ("mop", "pymoo"): 11.0}
WARM_PLAN_COST_GENERATIONS = 5
#: What RLAP adds to every training step besides planning (the reward model's fit, the imitation term), in DDPG
#: steps: the same fit's intercept less 1 (1.50 torch, 1.65 pymoo).
GRADIENT_COST_DDPG_STEPS = 0.5


def _check_arguments(
    made: Any,
    replay_buffer_class: type[ReplayBuffer] | None,
    n_steps: int,
    planner_class: Any,
    warm_generations: int | None,
    msd_coef: float,
    msd_coef_growth: float,
) -> None:
    """RLAP's checks of its arguments that need no network, at construction (each owner checks its own too:
    the guards in :func:`~sb3_rlap.rlap.decision.resolve_guards`, the trust in ``CriticTrust``).

    :param made: the env as RLAP will train on it (an MO-Gymnasium env already scalarised), or ``None``
    """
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
    if planner_class is not None and not callable(planner_class):
        raise TypeError(
            f"planner_class must be a Planner subclass or a function returning a planner, got {planner_class!r}"
        )
    integer = isinstance(warm_generations, (int, np.integer)) and not isinstance(warm_generations, bool)
    if warm_generations is not None and not (integer and warm_generations >= 0):
        raise ValueError(f"warm_generations must be None or an integer >= 0, got {warm_generations!r}")
    if msd_coef < 0 or msd_coef_growth <= -1:
        raise ValueError(f"msd_coef must be >= 0 and msd_coef_growth > -1, got {msd_coef}, {msd_coef_growth}")


class RLAP(DecisionModule, Imitation, RewardLearning, SeparateActorLearningRate):
    """Additional planning near the state bounds, for an SB3 off-policy actor-critic (a mixin).

    An RLAP class lists its bases as the planner side (:class:`~sb3_rlap.rlap.SingleObjectivePlanning`,
    :class:`~sb3_rlap.rlap.MultiObjectivePlanning`: :meth:`_make_planner`), the base side
    (:class:`~sb3_rlap.rlap.TD3Updates`, :class:`~sb3_rlap.rlap.SACUpdates`: ``train()`` and
    :meth:`_critic_value`), then the SB3 algorithm (``DDPG``, ``TD3``, ``SAC``); another order fails where
    the class is defined. Its arguments are the SB3 algorithm's (``learning_rate`` is the critic's),
    ``actor_learning_rate`` (:class:`~sb3_rlap.common.actor_learning_rate.SeparateActorLearningRate`), the
    planner side's, and these, documented here once for every RLAP class:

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
    :param planner_backend: ``"pymoo"`` (the default) or ``"torch"`` (:data:`sb3_rlap.planners.MOP_PLANNERS`,
        :data:`~sb3_rlap.planners.SOP_PLANNERS`)
    :param planner_class: a :class:`~sb3_rlap.planners.Planner` subclass, or a function returning a planner
        (``functools.partial(MyPlanner, ...)``), built with the planner side's arguments in place of
        ``planner_backend``'s class (see "Adding a planner" in ``docs/design.md``)
    :param reward_transform: what each objective of the reward model is fitted to: ``"auto"`` (log r where
        an objective is declared ``>= 0`` and its rewards before the first fit are all ``> 0``, standardised
        targets elsewhere), ``"log"``, ``"standardize"``, ``"none"`` (the paper's) or ``"sigmoid"``, for all
        objectives or as a list with one per objective (see :mod:`sb3_rlap.common.reward_model`)
    :param reward_learning_rate: the reward model's learning rate (the paper's Adam default 1e-3)
    :param warm_start: seed part of the planner's initial population with the policy's action
        (off by default, as in the paper)
    :param danger_features: bounded features of the raw observation that also define the dangerous region, a
        vectorised function ``obs (n, obs_dim) -> (n, k)`` (``None`` reads the env's ``danger_features``
        attribute): a state is in danger when a feature is beyond ``danger_fraction`` of its bound
    :param feature_bounds: ``(2, k)`` low/high of the features (``None``: the env's ``feature_bounds``)
    :param planning: the preset of the four guard arguments below: ``"paper"`` (the default, Pan et al.:
        every plan executed and imitated), ``"guarded"`` (a plan is executed, stored and imitated only where
        the critic prefers it to the policy's own action: no harm where the base learns its task, and no help
        where its critic does not learn; ``docs/results.md``) or ``"auto"`` (the guarded mode's guards, in force
        only while the critic is trusted, ``trust_threshold``; the paper's behaviour otherwise); each argument
        given explicitly overrides its preset value (``docs/design.md``)
    :param execute_plans: execute the planned action in the dangerous region (the paper); ``False``
        plans and stores the pairs for the MSD term but executes the base's own exploratory action
    :param trust_region: ``delta``: clip each planned action to ``pi(s) +- delta`` in the scaled action box
        ``[-1, 1]^d`` (``pi(s)`` the deterministic policy's action); ``inf`` (the paper): no clip
    :param plan_acceptance: ``"always"`` (the paper) executes and imitates every plan; ``"q"`` only those the
        critic prefers to the policy's own action, ``Q(s, plan) > Q(s, pi(s)) + acceptance_margin`` (Q the
        value the base's actor maximises: TD3's first critic, SAC's minimum); elsewhere the base's own action is
        executed
    :param acceptance_margin: the margin of ``plan_acceptance="q"``
    :param imitation_filter: ``"none"`` (the paper) imitates every stored plan; ``"q"`` (the Q-filter of
        Nair et al. 2018) leaves out of the MSD term, at every gradient step, the planned pairs whose action
        the current critic rates no higher than the actor's own action at that state; ``"all"`` leaves every
        pair out (the executed plans teach the actor through the critic alone; under ``planning="auto"``: while
        the critic is trusted)
    :param trust_threshold: under ``planning="auto"`` the guards are in force while the critic's trust (its
        ``Q(s, a)`` against the realised discounted return over the replay buffer's newest transitions of completed
        episodes, ``trust_estimate``; ``rlap/critic_trust``, :class:`~sb3_rlap.rlap.critic_trust.CriticTrust`) is
        at least this
    :param trust_estimate: the statistic of the critic's trust that ``trust_threshold`` applies to: ``"r2"`` (the
        R² of the realised return by Q) or ``"rank"`` (Spearman's rank correlation of the two)
    :param trust_unestimated: under ``planning="auto"``, whether the guards are in force while the critic's trust
        has no estimate (until the estimate ``trust_freq`` steps in, or while too few episodes have completed):
        ``False``, the paper's behaviour until the critic is measured; ``True``, the guarded mode's
    :param trust_exit_threshold: under ``planning="auto"``, once trusted the critic stays trusted until an
        estimate falls below this (at most ``trust_threshold``), so that one low estimate does not switch the
        guards off; ``None`` (the default): untrusted again below ``trust_threshold``
    :param trust_window: transitions of completed episodes the critic's trust is estimated on (the newest)
    :param trust_freq: environment steps between two estimates of the critic's trust
    :param warm_generations: warm-started searches: where an env's previous step was planned too (and did not end
        its episode), its search resumes from that search's final population (NSGA-II's survivors, the GA's best
        ``P``), re-evaluated at the new state, and runs this many generations of offspring instead of
        ``n_generations`` (0: the plan is chosen from that population), during training (``predict(plan=True)``
        searches afresh); ``None`` (the default, the paper's): every search starts afresh
        (:mod:`sb3_rlap.rlap.search_memory`)
    :param kwargs: the SB3 algorithm's other arguments and ``actor_learning_rate``
    """

    policy: Any  # the base's policy with RewardModelPolicy mixed in
    replay_buffer: VectorRewardReplayBuffer

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_mixins_first(
            cls,
            RLAP,
            "the planner side, the base side, the SB3 algorithm: RLAP_MOP(MultiObjectivePlanning, TD3Updates, DDPG)",
        )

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
        planner_class: Callable[..., Planner] | None = None,
        reward_transform: str | list[str] = "auto",
        reward_learning_rate: float = 1e-3,
        warm_start: bool = False,
        planning: str = "paper",
        execute_plans: bool | None = None,
        trust_region: float | None = None,
        plan_acceptance: str | None = None,
        acceptance_margin: float = 0.0,
        imitation_filter: str | None = None,
        trust_threshold: float = 0.5,
        trust_estimate: str = "r2",
        trust_unestimated: bool = False,
        trust_exit_threshold: float | None = None,
        trust_window: int = 2000,
        trust_freq: int = 1000,
        warm_generations: int | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        n_steps: int = 1,
        verbose: int = 0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        made = scalarize_mo_env(env, verbose)
        _check_arguments(made, replay_buffer_class, n_steps, planner_class, warm_generations, msd_coef, msd_coef_growth)
        guards = resolve_guards(
            planning,
            execute_plans=execute_plans,
            trust_region=trust_region,
            plan_acceptance=plan_acceptance,
            imitation_filter=imitation_filter,
        )
        # Copies: the caller's dicts stay as they were (and can be reused for another model).
        policy_kwargs = dict(policy_kwargs or {})
        if "reward_learning_rate" in policy_kwargs:
            raise ValueError(
                f"policy_kwargs['reward_learning_rate']={policy_kwargs['reward_learning_rate']}: the reward model's "
                "learning rate is the algorithm's argument, reward_learning_rate=, not the policy's"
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
        self.planner_class = planner_class
        self.reward_transform = validate_reward_transform(reward_transform)
        self.warm_start = warm_start
        self.planning = planning
        self.execute_plans = bool(guards["execute_plans"])
        self.trust_region = float(guards["trust_region"])
        self.plan_acceptance = guards["plan_acceptance"]
        self.acceptance_margin = acceptance_margin
        self.imitation_filter = guards["imitation_filter"]
        self.critic_trust = CriticTrust(
            trust_window, trust_freq, trust_threshold, trust_estimate, trust_unestimated, trust_exit_threshold
        )
        self.warm_generations = None if warm_generations is None else int(warm_generations)
        # Training state (saved): each env's final population of the previous step, for warm_generations.
        self.search_memory = SearchMemory()
        # Called with every batch of planned states before they are executed (the planner audit's hook).
        self.plan_listener: Any = None
        # Set by the audit with gate_imitation=True while it finds the plans no better than pi(s).
        self.imitation_gated_off = False
        # Training state that save()/load() carry: lambda, the planned pairs, the planner's RNG, the targets
        # resolved from the first rewards and how far the reward statistics have read the buffer.
        self._init_reward_learning()
        self.current_msd_coef = msd_coef
        self._msd_episodes_seen = 0
        self.planned_pairs: PlannedPairsBuffer | None = None
        self.planner_rng: np.random.Generator | None = None
        # Set once training has seen VecNormalize-normalised observations (saved with the model).
        self.observations_normalized = False
        self._reset_planner_stats()
        self.planner_fallbacks = 0
        self.total_planned_steps = 0  # over the model's life, unlike the rlap/* window
        # The planned-share alarm: given once per model; the steps decided and planned since its last verdict.
        self.planned_share_warned = False
        self._share_decided = 0
        self._share_planned = 0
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
        self._check_declared_rewards(reward_space)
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
        if self.warm_generations is not None and not resumable(self.planner):
            raise ValueError(
                f"warm_generations={self.warm_generations} resumes searches, but {type(self.planner).__name__} "
                "cannot resume one (it does not implement Planner.resume): pass warm_generations=None"
            )
        if self.planned_pairs is None:
            action_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
            self.planned_pairs = PlannedPairsBuffer(self.planned_batch_size, obs_space.shape[0], action_dim)

        self.replay_buffer_kwargs.update(reward_dim=m, reward_key=self.reward_key)
        self.policy_kwargs["reward_dim"] = m
        super()._setup_model()
        self._setup_reward_learning()
        if self.planner_rng is None:
            self.planner_rng = np.random.default_rng(self.seed)
        # predict(plan=True) draws from its own stream, so evaluating never changes training.
        self.inference_planner_rng = np.random.default_rng(None if self.seed is None else [self.seed, 1])
        self.planning_model = PlanningModel(
            predict_rewards=self.reward_model,
            to_rewards=lambda values: self.targets().untransform(values),
            q_value=self._critic_value,
            predict_rewards_at=self.reward_model.at_states,
        )
        self._imitated_fraction = []

    # ------------------------------------------------------------------------------------------ hooks
    @abstractmethod
    def _make_planner(self) -> Planner:
        """The planner side's planner (SOP: GA on the weighted sum; MOP: NSGA-II and a selection rule), built
        with :meth:`_build_planner`."""

    @abstractmethod
    def _critic_value(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The critic's value of actions, shape ``(N,)``: the value the base's actor maximises (DDPG's and TD3's
        first critic, SAC's minimum over its two). One rule for every judgement of an action: the planner's
        Q-filter, the acceptance test, the imitation filter and the critic's trust; a plan is compared with
        ``pi(s)`` on the objective ``pi`` itself follows."""

    def _optimised_objectives(self) -> tuple[list[int], str]:
        """The objectives the planner optimises, and how to leave one out (for the unfitted-objective warning)."""
        assert self.reward_dim is not None
        return list(range(self.reward_dim)), "leave it out of the planner's objectives"

    def _primary_objectives(self) -> tuple[list[int], str]:
        """The objectives the planner's choice rests on, which the unfitted-objective warning never advises to
        leave out, and what makes them primary (the variant's argument); default none."""
        return [], ""

    def _build_planner(self, backends: Mapping[str, type[Planner]], **arguments: Any) -> Planner:
        """``planner_class`` (else ``planner_backend``'s class among ``backends``) built with ``arguments``."""
        factory = self.planner_class or backend_planner(self.planner_backend, backends)
        planner = factory(**arguments)
        if not isinstance(planner, Planner):
            raise TypeError(f"planner_class must build a sb3_rlap.planners.Planner, got {type(planner).__name__}")
        return planner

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
            "plan_listener",
            "imitation_gated_off",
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
        env_reset = reset_num_timesteps or self._last_obs is None
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        if env_reset:  # SB3 reset the envs: no search to resume
            self.search_memory.clear()
        # lambda keeps growing across learn() calls; only episodes finished from now on count.
        self._msd_episodes_seen = self._episode_num
        if self._vec_normalize_env is not None and self._vec_normalize_env.norm_obs:
            self.observations_normalized = True
        return result

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        # Once per environment step: this step's searches are the ones the next step resumes.
        self.search_memory.end_step(dones)

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """As SB3's; an MO-Gymnasium env is wrapped in ``LinearReward`` first, as at construction."""
        super().set_env(scalarize_mo_env(env, self.verbose), force_reset)  # type: ignore[arg-type]

    # -------------------------------------------------------------------------------------- logging
    def _reset_planner_stats(self) -> None:
        self._reset_decision_stats()
        self._reset_blind_counts()

    def planner_stats(self) -> dict[str, float]:
        """The ``rlap/*`` scalars of the window since the last log dump; no side effect (the alarms on them are
        raised where they are logged, :meth:`dump_logs`)."""
        stats = self._decision_stats()
        stats["rlap/msd_coef"] = self.current_msd_coef
        stats.update(self._reward_fit_stats())
        stats.update(self.fit_quality())
        return stats

    def dump_logs(self) -> None:
        self._grow_msd_coef()
        stats = self.planner_stats()
        for key, value in stats.items():
            self.logger.record(key, value)
        self._warn_unfitted(stats, *self._optimised_objectives(), *self._primary_objectives())
        self._warn_planned_share()
        self._reset_planner_stats()
        super().dump_logs()

    def _plan_cost(self, warm: bool) -> float | None:
        """A plan's measured cost in DDPG steps, of fresh searches (:data:`PLAN_COST_DDPG_STEPS`) or, with ``warm``,
        warm-started ones (:data:`WARM_PLAN_COST_DDPG_STEPS`); ``None`` where it was not measured (a
        ``planner_class``, RLAP-SOP's warm-started searches)."""
        if self.planner_class is not None:
            return None
        kind = "mop" if isinstance(self.planner, MultiObjectivePlanner) else "sop"
        return (WARM_PLAN_COST_DDPG_STEPS if warm else PLAN_COST_DDPG_STEPS).get((kind, self.planner_backend))

    def _warn_planned_share(self) -> None:
        """Warn once per model where the planner ran at more than ``PLANNED_SHARE_ALARM`` of the steps decided over
        a span of at least ``PLANNED_SHARE_STEPS`` of them (log windows summed until there are as many): what it
        costs and which arguments plan less. Called at every log dump, before the window's counts are reset; the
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
        warm = self.warm_generations is not None
        cost = self._plan_cost(warm)
        searches = f"{self.population_size} x {self.n_generations}"
        if warm:
            searches += f", resumed searches {self.warm_generations} generations"
        if cost is None:
            price = (
                f"the plans of this planner are not measured here (this model's searches: {searches}): compare "
                "rlap/planner_ms with a DDPG step"
            )
        else:
            measured = f"warm_generations={WARM_PLAN_COST_GENERATIONS}" if warm else "20 generations"
            price = (
                f"a planned step costs about {cost:g} DDPG steps with the {self.planner_backend} planner "
                f"(population 50, {measured}, net_arch=[50], one CPU thread: benchmarks/planner_speed_result.txt; "
                f"this model's searches: {searches}), so training runs at about "
                f"{1.0 + GRADIENT_COST_DDPG_STEPS + share * cost:.1f}x DDPG's time"
            )
            if self.planner_backend != "torch":
                price += " (planner_backend='torch' plans several times faster)"
            warm_cost = self._plan_cost(True)
            if not warm and warm_cost is not None:
                price += (
                    f" (warm_generations={WARM_PLAN_COST_GENERATIONS} resumes the searches of consecutive planned "
                    f"steps: about {warm_cost:g} DDPG steps a planned step)"
                )
        warn_at_caller(
            f"RLAP planned at {share:.0%} of the last {decided} steps (above {PLANNED_SHARE_ALARM:.0%}; "
            f"rlap/planned_fraction counts the executed plans): {price}, and on those steps the planner, not the "
            f"policy, acts. To plan less, raise danger_fraction (now {self.danger_fraction:g}: planning starts at "
            "that share of a bound's half-width) or widen state_bounds / feature_bounds, and bound only what the task "
            "must avoid (docs/own_env.md, 'Choosing the bounds'). Warned once."
        )
