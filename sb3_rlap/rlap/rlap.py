"""RLAP's machinery as one component that an SB3 off-policy actor-critic gains (Pan et al. 2019).

Two action generators and a decision module: in the dangerous region (near the state bounds) a
planner over the learned reward model chooses the action; elsewhere the base algorithm's own
exploration does. Each gradient step also fits the reward model (regression on the reward vector,
same minibatch as the critic) and adds ``lambda * MSD`` between the actor's actions and the ``H``
newest planned actions to the actor's loss.

This module is the component itself: its arguments, their checks, the wiring and saving of its parts and the
``rlap/*`` log. The parts, one job each: :mod:`~sb3_rlap.rlap.decision` (one step's decision and the guards),
:mod:`~sb3_rlap.rlap.reward_learning` (the reward model's targets, statistics and fit checks),
:mod:`~sb3_rlap.rlap.imitation` (the MSD term and ``lambda``); the base's update in
:mod:`~sb3_rlap.rlap.td3_updates` (DDPG, TD3) and :mod:`~sb3_rlap.rlap.sac_updates` (SAC); the planner in
:mod:`~sb3_rlap.rlap.planning` (SOP, MOP).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import update_learning_rate

from sb3_rlap.common.actor_learning_rate import SeparateActorLearningRate
from sb3_rlap.common.buffers import PlannedPairsBuffer, VectorRewardReplayBuffer
from sb3_rlap.common.composition import check_mixins_first
from sb3_rlap.common.danger_region import DangerRegion, FeatureFunction
from sb3_rlap.common.env_util import scalarize_mo_env
from sb3_rlap.common.policies import RewardModelPolicy
from sb3_rlap.common.reward_model import validate_reward_transform
from sb3_rlap.planners import PLANNER_NAMES, Planner, PlanningModel
from sb3_rlap.rlap.critic_trust import CriticTrust
from sb3_rlap.rlap.decision import DecisionModule, check_planning
from sb3_rlap.rlap.imitation import Imitation
from sb3_rlap.rlap.reward_learning import RewardLearning
from sb3_rlap.rlap.search_memory import resumable


def _check_arguments(
    made: Any,
    replay_buffer_class: type[ReplayBuffer] | None,
    n_steps: int,
    planner: str | Callable[..., Planner],
    planner_kwargs: Mapping[str, Any],
    msd_coef: float,
    msd_coef_growth: float,
) -> None:
    """RLAP's checks of its arguments that need no network, at construction (each owner checks its own too: the
    planner its settings, ``DangerRegion`` the bounds).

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
    if not (planner in PLANNER_NAMES if isinstance(planner, str) else callable(planner)):
        raise ValueError(
            f"planner must be one of {PLANNER_NAMES}, a Planner subclass or a function returning a planner, got "
            f"{planner!r}"
        )
    if not isinstance(planner_kwargs, Mapping):
        raise TypeError(f"planner_kwargs must be a dict of the planner's settings, got {planner_kwargs!r}")
    warm_generations = planner_kwargs.get("warm_generations")
    integer = isinstance(warm_generations, (int, np.integer)) and not isinstance(warm_generations, bool)
    if warm_generations is not None and not (integer and warm_generations >= 0):
        raise ValueError(
            f"planner_kwargs['warm_generations'] must be None or an integer >= 0, got {warm_generations!r}"
        )
    if msd_coef < 0 or msd_coef_growth <= -1:
        raise ValueError(f"msd_coef must be >= 0 and msd_coef_growth > -1, got {msd_coef}, {msd_coef_growth}")


class RLAP(DecisionModule, Imitation, RewardLearning, SeparateActorLearningRate):
    """Additional planning near the state bounds, for an SB3 off-policy actor-critic (a mixin).

    An RLAP class lists its bases as the planner side (:class:`~sb3_rlap.rlap.SingleObjectivePlanning`,
    :class:`~sb3_rlap.rlap.MultiObjectivePlanning`: which planner, built with which settings), the base side
    (:class:`~sb3_rlap.rlap.TD3Updates`, :class:`~sb3_rlap.rlap.SACUpdates`: ``train()`` and
    :meth:`_critic_value`), then the SB3 algorithm (``DDPG``, ``TD3``, ``SAC``); another order fails where
    the class is defined. Its arguments are the SB3 algorithm's (``learning_rate`` is the critic's),
    ``actor_learning_rate`` (:class:`~sb3_rlap.common.actor_learning_rate.SeparateActorLearningRate`) and
    these, documented here once for every RLAP class (``planner_kwargs`` by the planner side):

    :param policy: ``"MlpPolicy"`` (RLAP judges the dangerous region on a flat vector observation) or an RLAP
        policy class (:mod:`sb3_rlap.common.policies`)
    :param n_steps: 1 (RLAP's replay buffer keeps one-step reward vectors for the reward model)
    :param state_bounds: ``(2, obs_dim)`` low/high bounds of the state, ``+-inf`` for unbounded
        dimensions; as in the paper they need not end the episode (a velocity bound may only start
        planning); ``None`` reads the env's ``state_bounds`` attribute
    :param danger_fraction: plan where ``|s_i - c_i| > danger_fraction * half_width_i`` for some
        bounded dimension ``i`` (on the raw observation, before any ``VecNormalize``)
    :param danger_features: bounded features of the raw observation that also define the dangerous region, a
        vectorised function ``obs (n, obs_dim) -> (n, k)`` (``None`` reads the env's ``danger_features``
        attribute): a state is in danger when a feature is beyond ``danger_fraction`` of its bound
    :param feature_bounds: ``(2, k)`` low/high of the features (``None``: the env's ``feature_bounds``)
    :param reward_key: info key of the reward vector (MO-Gymnasium's ``LinearReward`` writes
        ``"vector_reward"``)
    :param reward_dim: number of objectives ``m``; ``None`` reads the env's ``reward_space``
    :param reward_transform: what each objective of the reward model is fitted to: ``"auto"`` (log r where
        an objective is declared ``>= 0`` and its rewards before the first fit are all ``> 0``, standardised
        targets elsewhere), ``"log"``, ``"standardize"``, ``"none"`` (the paper's) or ``"sigmoid"``, for all
        objectives or as a list with one per objective (see :mod:`sb3_rlap.common.reward_model`)
    :param reward_learning_rate: the reward model's learning rate (the paper's Adam default 1e-3)
    :param msd_coef: initial ``lambda`` of the MSD term (paper: 1)
    :param msd_coef_growth: ``lambda <- lambda * (1 + msd_coef_growth)`` per finished episode
        (the paper's ``lambda_c``: 1e-3 for the cart-pole, 3e-4 for palpation)
    :param planned_batch_size: ``H``, the number of newest planned pairs in the MSD term
    :param planning: ``"paper"`` (the default, Pan et al.: every plan executed and imitated), ``"guarded"`` (a
        plan is executed, stored and imitated only where the critic prefers it to the policy's own action: no
        harm where the base learns its task, and no help where its critic does not) or ``"auto"`` (the guarded
        mode's guards while the critic ranks the replay buffer's transitions as their realised returns do,
        ``rlap/critic_trust_rank``; the paper's behaviour otherwise)
    :param planner: ``"pymoo"`` (the default: pymoo's NSGA-II for RLAP-MOP, its GA for RLAP-SOP), ``"torch"``
        (the same searches batched in torch: faster, most with several envs), or a
        :class:`~sb3_rlap.planners.Planner` subclass or a function returning a planner, built with the
        planner's settings (``planner_kwargs`` over their defaults)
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
        reward_transform: str | list[str] = "auto",
        reward_learning_rate: float = 1e-3,
        msd_coef: float = 1.0,
        msd_coef_growth: float = 1e-3,
        planned_batch_size: int = 64,
        planning: str = "paper",
        planner: str | Callable[..., Planner] = "pymoo",
        planner_kwargs: dict[str, Any] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        n_steps: int = 1,
        verbose: int = 0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        made = scalarize_mo_env(env, verbose)
        planner_kwargs = dict(planner_kwargs or {})  # a copy: the caller's dict stays as it was
        _check_arguments(made, replay_buffer_class, n_steps, planner, planner_kwargs, msd_coef, msd_coef_growth)
        policy_kwargs = dict(policy_kwargs or {})
        if "reward_learning_rate" in policy_kwargs:
            raise ValueError(
                f"policy_kwargs['reward_learning_rate']={policy_kwargs['reward_learning_rate']}: the reward model's "
                "learning rate is the algorithm's argument, reward_learning_rate=, not the policy's"
            )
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
        self.reward_transform = validate_reward_transform(reward_transform)
        self.reward_learning_rate = reward_learning_rate
        self.msd_coef = msd_coef
        self.msd_coef_growth = msd_coef_growth
        self.planned_batch_size = planned_batch_size
        self.planning = check_planning(planning)
        # As SB3's policy: the choice is planner_class, self.planner the planner _setup_model builds from it.
        self.planner_class: str | Callable[..., Planner] = planner
        self.planner: Any = None
        self.planner_kwargs = planner_kwargs
        # Training state that save()/load() carry, each part's own: the decision module's (the critic's trust, the
        # planner's RNG, the searches to resume), lambda and the planned pairs, the reward learner's.
        self._init_decision(CriticTrust(**self.critic_trust_rule))
        self._init_imitation()
        self._init_reward_learning()
        self._reset_planner_stats()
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
            self.state_bounds,
            self.danger_fraction,
            obs_space.shape[0],
            features=self.danger_features,
            feature_bounds=self.feature_bounds,
        )
        self.state_bounds = self.danger_region.bounds
        self.feature_bounds = self.danger_region.feature_bounds
        if self.planner is not None and not isinstance(self.planner, Planner):  # load(path, planner=...)
            self.planner_class = self.planner
        _check_arguments(None, None, 1, self.planner_class, self.planner_kwargs, self.msd_coef, self.msd_coef_growth)
        self.planner = self._build_planner()
        if self._warm_generations() is not None and not resumable(self.planner):
            raise ValueError(
                f"warm_generations={self._warm_generations()} resumes searches, but {type(self.planner).__name__} "
                "cannot resume one (it does not implement Planner.resume): leave warm_generations out of "
                "planner_kwargs"
            )
        if self.planned_pairs is None:
            action_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
            self.planned_pairs = PlannedPairsBuffer(self.planned_batch_size, obs_space.shape[0], action_dim)
        self._apply_loaded_arguments()

        self.replay_buffer_kwargs.update(reward_dim=m, reward_key=self.reward_key)
        given = self.policy_kwargs.get("reward_dim", m)
        if given != m:
            raise ValueError(
                f"policy_kwargs['reward_dim']={given}: the reward model would have {given} outputs, but reward_dim "
                f"(or the env's reward_space) says {m} objectives; a saved model keeps its number of objectives, and "
                "RLAP sets policy_kwargs['reward_dim'] itself"
            )
        self.policy_kwargs["reward_dim"] = m
        saved_rng = self.planner_rng  # load(): the saved stream goes on; SB3's setup reseeds (set_random_seed)
        super()._setup_model()
        self._setup_reward_learning()
        update_learning_rate(self.reward_model.optimizer, self.reward_learning_rate)
        if saved_rng is not None:
            self.planner_rng = saved_rng
        elif self.planner_rng is None:
            self.planner_rng = np.random.default_rng(self.seed)
        if self.seed is None:
            self.inference_planner_rng = np.random.default_rng()
        self.planning_model = PlanningModel(
            predict_rewards=self.reward_model,
            to_rewards=lambda values: self.targets().untransform(values),
            q_value=self._critic_value,
            predict_rewards_at=self.reward_model.at_states,
        )
        self._imitated_fraction = []

    def _apply_loaded_arguments(self) -> None:
        """Where ``load(path, **kwargs)`` changed an argument that shaped saved training state, apply it to that
        state (``planned_batch_size``: the newest pairs kept; ``msd_coef``: ``lambda`` restarts from it), or refuse
        it (``reward_transform``, once the reward model is fitted to targets it resolved)."""
        assert self.planned_pairs is not None
        if self.planned_pairs.capacity != self.planned_batch_size:
            self.planned_pairs = self.planned_pairs.resized(self.planned_batch_size)
        applied = getattr(self, "_applied_msd_coef", self.msd_coef)
        if applied != self.msd_coef:
            self.current_msd_coef = self.msd_coef
        self._applied_msd_coef = self.msd_coef
        applied_transform = getattr(self, "_applied_reward_transform", self.reward_transform)
        if applied_transform != self.reward_transform and self.reward_targets is not None:
            raise ValueError(
                f"reward_transform={self.reward_transform!r}: this model's reward model is fitted to the targets "
                f"{self.reward_targets} ({applied_transform!r}), which cannot change after training: load it "
                "without reward_transform, or train a new model"
            )
        self._applied_reward_transform = self.reward_transform

    def set_random_seed(self, seed: int | None = None) -> None:
        """As SB3's, and the planner's random streams too (training's, and ``predict(plan=True)``'s own), so that
        the plans after it repeat."""
        super().set_random_seed(seed)
        if seed is not None:
            self.planner_rng = np.random.default_rng(seed)
            # predict(plan=True) draws from its own stream, so evaluating never changes training.
            self.inference_planner_rng = np.random.default_rng([seed, 1])

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        super()._update_learning_rate(optimizers)
        # Set at every train(), as SB3 sets its own rates: load(path, reward_learning_rate=...) takes effect.
        update_learning_rate(self.reward_model.optimizer, self.reward_learning_rate)

    # ------------------------------------------------------------------------------------------ hooks
    @abstractmethod
    def _planner_arguments(self) -> dict[str, Any]:
        """The planner's settings: the planner side's defaults, ``planner_kwargs`` over them (without
        ``warm_generations``), resolved against the number of objectives."""

    #: The built-in planner classes of the planner side, by name (:data:`sb3_rlap.planners.MOP_PLANNERS`, ...).
    planner_classes: ClassVar[Mapping[str, type[Planner]]]
    #: The planner's settings and their defaults, which ``planner_kwargs`` overrides (the planner side's).
    planner_defaults: ClassVar[Mapping[str, Any]]
    #: The critic's trust under ``planning="auto"`` (:class:`~sb3_rlap.rlap.critic_trust.CriticTrust`'s
    #: settings), the base side's.
    critic_trust_rule: ClassVar[dict[str, Any]]

    @abstractmethod
    def _critic_value(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The critic's value of actions, shape ``(N,)``: the value the base's actor maximises (DDPG's and TD3's
        first critic, SAC's minimum over its two). One rule for every judgement of an action: the planner's
        Q-filter, the guards, the imitation filter and the critic's trust; a plan is compared with ``pi(s)`` on
        the objective ``pi`` itself follows."""

    def _optimised_objectives(self) -> tuple[list[int], str]:
        """The objectives the planner optimises, and how to leave one out (for the unfitted-objective warning)."""
        assert self.reward_dim is not None
        return list(range(self.reward_dim)), "leave it out of the planner's objectives"

    def _primary_objectives(self) -> tuple[list[int], str]:
        """The objectives the planner's choice rests on, which the unfitted-objective warning never advises to
        leave out, and what makes them primary (the variant's setting); default none."""
        return [], ""

    def _warm_generations(self) -> int | None:
        """``planner_kwargs['warm_generations']``: generations of a resumed search (``None``: every search fresh)."""
        value = self.planner_kwargs.get("warm_generations")
        return None if value is None else int(value)

    def _build_planner(self) -> Planner:
        """The planner of ``planner_class`` (a name of :attr:`planner_classes`, a class or a factory), built with
        :meth:`_planner_arguments`."""
        arguments = self._planner_arguments()
        if isinstance(self.planner_class, str):
            factory: Callable[..., Planner] = self.planner_classes[self.planner_class]
            known = {*self.planner_defaults, "warm_generations"}
            unknown = sorted(set(self.planner_kwargs) - known)
            if unknown:
                raise ValueError(
                    f"planner_kwargs has settings the {self.planner_class} planner does not take: {unknown}; it "
                    f"takes {sorted(known)}"
                )
        else:
            factory = self.planner_class
        planner = factory(action_dim=self.action_space.shape[0], **arguments)  # type: ignore[index]
        if not isinstance(planner, Planner):
            raise TypeError(f"planner must build a sb3_rlap.planners.Planner, got {type(planner).__name__}")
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
        stats["rlap/msd_coef"] = self._msd_coef()
        stats.update(self._reward_fit_stats())
        stats.update(self.fit_quality())
        return stats

    def dump_logs(self) -> None:
        stats = self.planner_stats()
        for key, value in stats.items():
            self.logger.record(key, value)
        self._warn_unfitted(stats, *self._optimised_objectives(), *self._primary_objectives())
        self._warn_blind(stats)
        self._warn_planned_share()
        self._reset_planner_stats()
        super().dump_logs()
