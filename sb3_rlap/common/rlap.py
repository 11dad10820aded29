"""RLAP: DDPG with additional planning (Pan et al. 2019, Algorithm 3), shared by RLAP-SOP and RLAP-MOP.

Two action generators and a decision module: in the dangerous region (near the state bounds) a
planner over the learned reward model chooses the action; elsewhere the actor plus exploration
noise does, as in DDPG. Each gradient step updates the critic (TD, scalar reward), the reward
model (regression on the reward vector, same minibatch) and the actor, whose loss adds
``lambda * MSD`` between its actions and the ``H`` newest planned actions.
"""

from __future__ import annotations

import time
import warnings
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3 import DDPG
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, polyak_update, update_learning_rate
from torch.nn import functional as F

from sb3_rlap.common.buffers import PlannedPairsBuffer, VectorRewardReplayBuffer, VectorRewardReplayBufferSamples
from sb3_rlap.common.danger_region import DangerRegion, validate_state_bounds
from sb3_rlap.common.planners import PLANNER_BACKENDS, MultiObjectivePlanner, Planner, PlanningModel
from sb3_rlap.common.policies import MlpPolicy, RLAPPolicy
from sb3_rlap.common.reward_model import (
    check_reward_range,
    reward_model_loss,
    transform_rewards,
    untransform_rewards,
    validate_reward_transform,
)
from sb3_rlap.common.wrappers import UnitLinearReward

SelfRLAP = TypeVar("SelfRLAP", bound="RLAP")


class NonFiniteLossError(RuntimeError, ValueError):
    """A loss became NaN or inf; raised before the optimizer step. (A ``ValueError`` too, so that
    rl-zoo3's tuning prunes such a trial instead of stopping the worker.)"""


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


class RLAP(DDPG):
    """DDPG with additional planning near the state bounds (base of RLAP-SOP and RLAP-MOP).

    Arguments are those of SB3's ``DDPG`` (``learning_rate`` is the critic's) plus:

    :param actor_learning_rate: the actor's learning rate or schedule (``None``: ``learning_rate``)
    :param state_bounds: ``(2, obs_dim)`` low/high physical bounds whose crossing ends an episode,
        ``+-inf`` for unbounded dimensions; ``None`` reads the env's ``state_bounds`` attribute
    :param danger_fraction: plan where ``|s_i - c_i| > danger_fraction * half_width_i`` for some
        bounded dimension ``i`` (on the raw observation, before any ``VecNormalize``)
    :param reward_key: info key of the reward vector (MO-Gymnasium's ``LinearReward`` writes
        ``"vector_reward"``)
    :param reward_dim: number of objectives ``m``; ``None`` reads the env's ``reward_space``
    :param primary_objective: index of the primary objective
    :param objective_weights: weights of the objectives where they are summed (the SOP planner's
        fitness, MOP's ``aggregate`` rule); default ones
    :param population_size: the planner's population ``N``
    :param n_generations: the planner's generations per plan
    :param msd_coef: initial ``lambda`` of the MSD term (paper: 1)
    :param msd_coef_growth: ``lambda <- lambda * (1 + msd_coef_growth)`` per finished episode
        (the paper's ``lambda_c``: 1e-3 for the cart-pole, 3e-4 for palpation)
    :param planned_batch_size: ``H``, the number of newest planned pairs in the MSD term
    :param planner_backend: one of ``PLANNER_BACKENDS`` (``"pymoo"``, the default)
    :param reward_transform: what the reward model is fitted to: ``"log"`` (log r, our default,
        see ``sb3_rlap.common.reward_model``), ``"none"`` (raw r, the paper's) or ``"sigmoid"`` (a
        sigmoid head fitted by logistic regression, rewards in [0, 1])
    :param reward_learning_rate: the reward model's learning rate (paper: Adam's default 1e-3)
    :param warm_start: seed part of the planner's initial population with the actor's action
        (off by default, as in the paper)
    :param planning: ``False`` turns the planner off entirely: with ``msd_coef=0`` this is the
        paper's DDPG baseline with RLAP's networks and two learning rates
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: RLAPPolicy
    replay_buffer: VectorRewardReplayBuffer

    def __init__(
        self,
        policy: str | type[RLAPPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        actor_learning_rate: float | Schedule | None = None,
        state_bounds: np.ndarray | list | None = None,
        danger_fraction: float = 0.8,
        reward_key: str = "vector_reward",
        reward_dim: int | None = None,
        primary_objective: int = 0,
        objective_weights: np.ndarray | list | None = None,
        population_size: int = 50,
        n_generations: int = 20,
        msd_coef: float = 1.0,
        msd_coef_growth: float = 1e-3,
        planned_batch_size: int = 64,
        planner_backend: str = "pymoo",
        reward_transform: str = "log",
        reward_learning_rate: float = 1e-3,
        warm_start: bool = False,
        planning: bool = True,
        _init_setup_model: bool = True,
    ) -> None:
        made = scalarize_mo_env(env, verbose)
        if made is not None and not isinstance(made.action_space, spaces.Box):
            raise TypeError(
                f"RLAP plans over a continuous action box: the action space must be gymnasium.spaces.Box, got "
                f"{made.action_space}. Use an env with continuous actions (or a discrete-action algorithm)."
            )
        if (
            planning
            and replay_buffer_class is not None
            and not issubclass(replay_buffer_class, VectorRewardReplayBuffer)
        ):
            raise TypeError(
                "replay_buffer_class must subclass sb3_rlap.common.buffers.VectorRewardReplayBuffer: the reward "
                f"model needs the stored reward vectors, got {replay_buffer_class.__name__}"
            )
        super().__init__(
            policy=policy,
            env=made,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class or (VectorRewardReplayBuffer if planning else None),
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        if not 0.0 < danger_fraction <= 1.0:
            raise ValueError(f"danger_fraction must be in (0, 1], got {danger_fraction}")
        if planner_backend not in PLANNER_BACKENDS:
            raise ValueError(f"planner_backend must be one of {PLANNER_BACKENDS}, got {planner_backend!r}")
        if msd_coef < 0 or msd_coef_growth <= -1:
            raise ValueError(f"msd_coef must be >= 0 and msd_coef_growth > -1, got {msd_coef}, {msd_coef_growth}")
        self.actor_learning_rate = learning_rate if actor_learning_rate is None else actor_learning_rate
        self.state_bounds = state_bounds
        self.danger_fraction = danger_fraction
        self.reward_key = reward_key
        self.reward_dim = reward_dim
        self.primary_objective = primary_objective
        self.objective_weights = objective_weights
        self.population_size = population_size
        self.n_generations = n_generations
        self.msd_coef = msd_coef
        self.msd_coef_growth = msd_coef_growth
        self.planned_batch_size = planned_batch_size
        self.planner_backend = planner_backend
        self.reward_transform = validate_reward_transform(reward_transform)
        self.reward_learning_rate = reward_learning_rate
        self.warm_start = warm_start
        self.planning = planning
        # Training state that save()/load() carry: lambda, the planned pairs, the planner's RNG.
        self.current_msd_coef = msd_coef
        self._msd_episodes_seen = 0
        self.planned_pairs: PlannedPairsBuffer | None = None
        self.planner_rng: np.random.Generator | None = None
        self._reset_planner_stats()
        self.planner_fallbacks = 0
        self.nonfinite_reward_rows = 0
        self.total_planned_steps = 0  # over the model's life, unlike the rlap/* window
        if _init_setup_model:
            self._setup_model()

    # ----------------------------------------------------------------------------------------- setup
    def _resolve_from_env(self, name: str) -> Any:
        if self.env is None:
            return None
        try:
            return self.env.get_attr(name)[0]
        except AttributeError:
            return None

    def _setup_model(self) -> None:
        obs_space = self.observation_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(
                f"RLAP judges the dangerous region on a flat vector observation: the observation space must be a "
                f"1-D gymnasium.spaces.Box, got {obs_space}. Flatten the observation into the state vector whose "
                f"bounds end an episode (e.g. gymnasium's FlattenObservation) and use 'MlpPolicy'."
            )
        obs_dim = obs_space.shape[0]
        reward_space = self._resolve_from_env("reward_space")
        if self.planning and isinstance(reward_space, spaces.Box):
            bounds = np.concatenate([reward_space.low, reward_space.high])
            check_reward_range(self.reward_transform, bounds, "the env's reward_space")
        if self.reward_dim is None:
            if reward_space is None and not self.planning:
                reward_space = spaces.Box(0, 1, shape=(1,))  # no reward model is trained without planning
            if reward_space is None:
                raise ValueError(
                    "cannot tell how many objectives the env has: pass reward_dim=m, or use an env with a "
                    "reward_space (MO-Gymnasium) whose rewards are in info[reward_key] (wrap it in LinearReward)"
                )
            self.reward_dim = int(np.prod(reward_space.shape))
        m = self.reward_dim
        if not 0 <= self.primary_objective < m:
            raise ValueError(f"primary_objective must be in [0, reward_dim={m}), got {self.primary_objective}")
        weights = np.ones(m) if self.objective_weights is None else np.asarray(self.objective_weights, dtype=float)
        if weights.shape != (m,):
            raise ValueError(f"objective_weights must have one weight per objective, shape ({m},), got {weights.shape}")
        self.objective_weights = weights
        if self.planning:
            if self.state_bounds is None:
                self.state_bounds = self._resolve_from_env("state_bounds")
            if self.state_bounds is None:
                raise ValueError(
                    "no bounds for the dangerous region: pass state_bounds=[[low...], [high...]] (shape (2, obs_dim), "
                    "+-inf for unbounded dimensions) or give the env a state_bounds attribute"
                )
            self.state_bounds = validate_state_bounds(self.state_bounds, obs_dim)
            self.danger_region = DangerRegion(self.state_bounds, self.danger_fraction)
        self._validate_planner_args()

        if self.planning:
            self.replay_buffer_kwargs.update(reward_dim=m, reward_key=self.reward_key)
        self.policy_kwargs.update(reward_dim=m, reward_learning_rate=self.reward_learning_rate)
        super()._setup_model()
        self.actor_lr_schedule = FloatSchedule(self.actor_learning_rate)
        update_learning_rate(self.actor.optimizer, self.actor_lr_schedule(1.0))
        self.reward_model = self.policy.reward_model
        if self.planned_pairs is None:
            action_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
            self.planned_pairs = PlannedPairsBuffer(self.planned_batch_size, obs_dim, action_dim)
        if self.planner_rng is None:
            self.planner_rng = np.random.default_rng(self.seed)
        self.planner = self._make_planner() if self.planning else None
        self.planning_model = PlanningModel(
            predict_rewards=self.reward_model,
            to_rewards=lambda values: untransform_rewards(values, self.reward_transform),
            q_value=lambda obs, actions: self.critic.q1_forward(obs, actions).squeeze(-1),
        )

    def _validate_planner_args(self) -> None:
        """Check the arguments of the variant's planner (called before any network is built)."""
        if self.population_size < 4:
            raise ValueError(f"population_size must be >= 4 for crossover and tournaments, got {self.population_size}")
        if self.n_generations < 1:
            raise ValueError(f"n_generations must be >= 1, got {self.n_generations}")

    def _make_planner(self) -> Planner:
        """The variant's planner (SOP: GA on the weighted sum; MOP: NSGA-II and a selection rule)."""
        raise NotImplementedError(f"{type(self).__name__} has no planner: construct it with planning=False")

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "reward_model", "planner", "danger_region", "planning_model"]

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
        return result

    # ------------------------------------------------------------------------------- decision module
    def _raw_obs(self, obs: np.ndarray) -> np.ndarray:
        """Observations in physical units (before VecNormalize), where the bounds are defined."""
        if self._vec_normalize_env is not None:
            return self._vec_normalize_env.unnormalize_obs(obs)  # type: ignore[return-value]
        return obs

    def _plan(self, obs: np.ndarray, raw_obs: np.ndarray, policy_actions: np.ndarray, training: bool) -> np.ndarray:
        """Scaled actions for ``obs`` in danger: the planner's, or the policy's where planning fails.

        :param obs: observations as the networks see them, ``(k, obs_dim)``
        :param raw_obs: the same, raw; stored with the planned actions for the MSD term
        :param policy_actions: the scaled actions to fall back to, ``(k, d)``
        :param training: count the plan in the ``rlap/*`` statistics and keep the planned pairs
            (not at inference, so ``predict(plan=True)`` leaves the training state alone)
        """
        assert self.planner is not None and self.planner_rng is not None and self.planned_pairs is not None
        actions = policy_actions.copy()
        finite = np.isfinite(obs).all(axis=1)
        if finite.any():
            start = time.perf_counter()
            obs_tensor = th.as_tensor(obs[finite], dtype=th.float32, device=self.device)
            with th.no_grad():
                warm = th.as_tensor(policy_actions[finite], device=self.device) if self.warm_start else None
                result = self.planner.plan(obs_tensor, self.planning_model, self.planner_rng, warm)
                predicted = self.reward_model(obs_tensor, th.as_tensor(result.actions, device=self.device))
            valid = np.isfinite(result.actions).all(axis=1) & th.isfinite(predicted).all(dim=1).cpu().numpy()
            rows = np.flatnonzero(finite)[valid]
            actions[rows] = result.actions[valid]
            finite[np.flatnonzero(finite)[~valid]] = False
            if training:
                self._planner_time += time.perf_counter() - start
                self._planner_calls += 1 if self.planner.batched else len(obs_tensor)
                self._pareto_total += int(result.pareto_sizes[valid].sum())
                self._planned_steps += len(rows)
                self.total_planned_steps += len(rows)
                self.planned_pairs.add(raw_obs[rows], actions[rows])
        n_fallbacks = int((~finite).sum())
        if n_fallbacks:
            if self.planner_fallbacks == 0:
                warnings.warn(
                    "RLAP planner fell back to the policy's action: NaN or inf in the observation or in the reward "
                    "model's output (counted in rlap/planner_fallbacks; warned once)",
                    RuntimeWarning,
                    stacklevel=2,
                )
            self.planner_fallbacks += n_fallbacks
        return actions

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        self._decision_steps += n_envs
        if not self.planning or self.num_timesteps < learning_starts:
            return action, buffer_action
        assert self._last_obs is not None
        obs = np.asarray(self._last_obs)
        raw_obs = self._raw_obs(obs)
        danger = self.danger_region(raw_obs)
        if danger.any():
            buffer_action[danger] = self._plan(obs[danger], raw_obs[danger], buffer_action[danger], training=True)
            action = self.policy.unscale_action(buffer_action)
        return action, buffer_action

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
        the networks see them (normalised, if the model has a ``VecNormalize``)."""
        action, state = super().predict(observation, state, episode_start, deterministic)
        if not plan:
            return action, state
        if not self.planning:
            raise ValueError("predict(plan=True) needs a model built with planning=True")
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        raw_obs = self._raw_obs(obs)
        danger = self.danger_region(raw_obs)
        if danger.any():
            scaled = self.policy.scale_action(np.asarray(action).reshape(len(obs), -1))
            scaled[danger] = self._plan(obs[danger], raw_obs[danger], scaled[danger], training=False)
            action = self.policy.unscale_action(scaled)
            action = action[0] if single else action
        return action, state

    # ------------------------------------------------------------------------------------- training
    def _grow_msd_coef(self) -> None:
        finished = self._episode_num - self._msd_episodes_seen
        if finished > 0:
            self.current_msd_coef *= (1.0 + self.msd_coef_growth) ** finished
            self._msd_episodes_seen = self._episode_num

    def _planned_batch(self) -> tuple[th.Tensor, th.Tensor] | None:
        assert self.planned_pairs is not None
        if len(self.planned_pairs) == 0:
            return None
        obs, actions = self.planned_pairs.pairs()
        if self._vec_normalize_env is not None:
            obs = self._vec_normalize_env.normalize_obs(obs)  # type: ignore[assignment]
        return th.as_tensor(obs, device=self.device), th.as_tensor(actions, device=self.device)

    @staticmethod
    def _check_finite(name: str, loss: th.Tensor) -> None:
        if not th.isfinite(loss):
            raise NonFiniteLossError(
                f"RLAP {name} is {loss.item()}: training stopped before the optimizer step so the networks are not "
                f"corrupted. Check the env for NaN/inf observations or rewards, or lower the learning rates."
            )

    def _train_reward_model(self, data: VectorRewardReplayBufferSamples) -> float:
        """One regression step of the reward model on the (transformed) reward vectors of ``data``.

        Rows whose reward vector is NaN or inf are left out (counted, warned once) rather than fitted.
        """
        targets = transform_rewards(data.vector_rewards, self.reward_transform)
        finite = th.isfinite(targets).all(dim=1)
        n_bad = int((~finite).sum())
        if n_bad:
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
        targets = targets[finite]
        check_reward_range(self.reward_transform, targets, f"info[{self.reward_key!r}]")
        loss = reward_model_loss(
            self.reward_model(data.observations[finite], data.actions[finite]), targets, self.reward_transform
        )
        self._check_finite("reward-model loss", loss)
        self.reward_model.optimizer.zero_grad()
        loss.backward()
        self.reward_model.optimizer.step()
        return loss.item()

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.critic.optimizer)
        actor_lr = self.actor_lr_schedule(self._current_progress_remaining)
        update_learning_rate(self.actor.optimizer, actor_lr)
        self.logger.record("train/actor_learning_rate", actor_lr)
        self._grow_msd_coef()
        planned = self._planned_batch()

        critic_losses, actor_losses, reward_losses, msd_losses = [], [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)

            # Critic: DDPG's TD update on the scalar reward.
            with th.no_grad():
                next_q = th.cat(
                    self.critic_target(data.next_observations, self.actor_target(data.next_observations)), 1
                )
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                target_q = data.rewards + (1 - data.dones) * self.gamma * next_q
            current_q = self.critic(data.observations, data.actions)
            critic_loss: th.Tensor = sum(F.mse_loss(q, target_q) for q in current_q)  # type: ignore[assignment]
            self._check_finite("critic loss", critic_loss)
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            critic_losses.append(critic_loss.item())

            if self.planning:
                reward_losses.append(self._train_reward_model(data))  # type: ignore[arg-type]

            # Actor: -Q plus lambda * MSD to the newest planned actions (paper eq. 12), with one
            # actor forward pass over the minibatch and the planned states together.
            imitate = planned is not None and self.current_msd_coef > 0
            n_batch = len(data.observations)
            actor_obs = th.cat([data.observations, planned[0]]) if imitate else data.observations  # type: ignore[index]
            actor_actions = self.actor(actor_obs)
            actor_loss = -self.critic.q1_forward(data.observations, actor_actions[:n_batch]).mean()
            if imitate:
                msd = ((actor_actions[n_batch:] - planned[1]) ** 2).sum(dim=1).mean()  # type: ignore[index]
                actor_loss = actor_loss + self.current_msd_coef * msd
                msd_losses.append(msd.item())
            self._check_finite("actor loss", actor_loss)
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()
            actor_losses.append(actor_loss.item())

            polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
            polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
            polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
            polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if reward_losses and not np.isnan(reward_losses).all():
            self.logger.record("rlap/reward_model_loss", np.nanmean(reward_losses))
        self.logger.record("rlap/msd_loss", np.mean(msd_losses) if msd_losses else 0.0)

    # -------------------------------------------------------------------------------------- logging
    def _reset_planner_stats(self) -> None:
        self._decision_steps = 0
        self._planned_steps = 0
        self._planner_calls = 0
        self._planner_time = 0.0
        self._pareto_total = 0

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
        if isinstance(self.planner, MultiObjectivePlanner):
            stats["rlap/pareto_size"] = self._pareto_total / max(self._planned_steps, 1)
        return stats

    def dump_logs(self) -> None:
        self._grow_msd_coef()
        for key, value in self.planner_stats().items():
            self.logger.record(key, value)
        self._reset_planner_stats()
        super().dump_logs()
