"""The benchmark's metrics (``docs/results.md``, "Reproducing the paper's comparisons") and the callback that
measures them during training.

Every algorithm and seed is evaluated on the same start states: a separate eval env per episode,
reset with seed ``EVAL_SEED_OFFSET + i``. The policy is deterministic, and evaluation leaves the
training untouched (its own envs; planning at evaluation draws from its own random stream),
so a run's training is the same whether or how often it is evaluated.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from sb3_rlap.common.training_failures import is_failure

ER_GAMMA = 0.99  # the paper's ER is discounted with 0.99, whatever the training gamma
EVAL_SEED_OFFSET = 10_000
BASE_METRICS = ("ER", "SR", "return", "length")
PLAN_SUFFIX = "_plan"


def can_plan(model: BaseAlgorithm) -> bool:
    """Whether ``model.predict(..., plan=True)`` works (an RLAP model)."""
    from sb3_rlap.rlap import RLAP

    return isinstance(model, RLAP)


def max_discounted_return(env: gym.Env, gamma: float = ER_GAMMA) -> float | None:
    """The largest possible ER, ``sum(reward_space.high) * (1 - gamma^T) / (1 - gamma)``.

    ``T`` is the registered ``max_episode_steps`` or the env's ``max_steps`` attribute; ``None``
    where the env has no finite ``reward_space.high`` or no episode limit.
    """
    reward_space = getattr(env.unwrapped, "reward_space", None)
    high = getattr(reward_space, "high", None)
    horizon = env.spec.max_episode_steps if env.spec is not None else None
    horizon = horizon or getattr(env.unwrapped, "max_steps", None)
    if high is None or horizon is None or not np.all(np.isfinite(high)):
        return None
    return float(np.sum(high)) * (1.0 - gamma ** int(horizon)) / (1.0 - gamma)


def evaluate(
    model: BaseAlgorithm,
    envs: list[gym.Env],
    seeds: list[int],
    gamma: float = ER_GAMMA,
    plan: bool = False,
) -> dict[str, float]:
    """Run one deterministic episode per env (all in lockstep, batched predictions) and average.

    :param model: the policy to evaluate
    :param envs: one env per episode, SB3 form (scalar reward; the vector in ``info["vector_reward"]``)
    :param seeds: the reset seed of each env
    :param gamma: the ER discount
    :param plan: act with ``predict(plan=True)`` (RLAP's planning at inference)
    :return: ``ER``, ``SR``, ``return``, ``length`` and ``return_obj{j}`` per objective, each the mean
        over episodes; SR is NaN when the env reports no ``is_success``
    """
    n = len(envs)
    observations = [env.reset(seed=seed)[0] for env, seed in zip(envs, seeds, strict=True)]
    discounted, undiscounted = np.zeros(n), np.zeros(n)
    lengths, success, held = np.zeros(n, dtype=int), np.full(n, np.nan), np.full(n, np.nan)
    objectives: np.ndarray | None = None
    active = np.ones(n, dtype=bool)
    extra = {"plan": True} if plan else {}
    predict: Callable[..., tuple[np.ndarray, Any]] = model.predict  # RLAP's also takes plan=
    while active.any():
        rows = np.flatnonzero(active)
        actions, _ = predict(np.stack([observations[i] for i in rows]), deterministic=True, **extra)
        for action, i in zip(actions, rows, strict=True):
            obs, reward, terminated, truncated, info = envs[i].step(action)
            vector = np.atleast_1d(np.asarray(info.get("vector_reward", reward), dtype=float))
            if objectives is None:
                objectives = np.zeros((n, vector.size))
            # An unscalarised MO env: unit weights, as the critic's reward.
            scalar = float(np.sum(np.asarray(reward, dtype=float)))
            discounted[i] += gamma ** lengths[i] * scalar
            undiscounted[i] += scalar
            objectives[i] += vector
            lengths[i] += 1
            if terminated or truncated:
                active[i] = False
                if "is_success" in info:
                    success[i] = float(bool(info["is_success"]))
                if "is_success_held" in info:  # Palpation-v2: the v1 rate (in the band on the last step)
                    held[i] = float(bool(info["is_success_held"]))
            else:
                observations[i] = obs
    metrics = {
        "ER": float(discounted.mean()),
        "SR": float(success.mean()),
        "return": float(undiscounted.mean()),
        "length": float(lengths.mean()),
    }
    if not np.isnan(held).all():
        metrics["SR_held"] = float(np.nanmean(held))
    assert objectives is not None  # every episode has at least one step
    for j, value in enumerate(objectives.mean(axis=0)):
        metrics[f"return_obj{j}"] = float(value)
    return metrics


class BenchmarkEvalCallback(BaseCallback):
    """Evaluate at step 0, every ``eval_freq`` steps and after the last training step.

    :param make_env: builds one eval env (the SB3 form, wrapped as for training)
    :param eval_freq: environment steps between evaluations
    :param n_episodes: episodes per evaluation (start states ``EVAL_SEED_OFFSET + i``)
    :param total_timesteps: the run's length, so the last evaluation sees the fully trained model
    :param eval_plan: evaluate with ``plan=True`` as well (columns suffixed ``_plan``), RLAP only
    :param gamma: the ER discount
    """

    def __init__(
        self,
        make_env: Callable[[], gym.Env],
        eval_freq: int,
        n_episodes: int,
        total_timesteps: int,
        eval_plan: bool = False,
        gamma: float = ER_GAMMA,
    ) -> None:
        super().__init__(verbose=0)
        if eval_freq < 1 or n_episodes < 1:
            raise ValueError(f"eval_freq and eval_episodes must be >= 1, got {eval_freq}, {n_episodes}")
        self.make_env = make_env
        self.eval_freq = eval_freq
        self.n_episodes = n_episodes
        self.total_timesteps = total_timesteps
        self.eval_plan = eval_plan
        self.gamma = gamma
        self.seeds = [EVAL_SEED_OFFSET + i for i in range(n_episodes)]
        self.envs: list[gym.Env] = []
        self.curve: list[dict[str, Any]] = []
        self.eval_seconds = 0.0
        self._next_eval = 0
        self.training_episodes = 0
        self.training_failures = 0

    def evaluate_now(self) -> dict[str, Any]:
        """Evaluate the current policy and append the row to ``curve``."""
        start = time.perf_counter()
        row: dict[str, Any] = {"step": int(self.model.num_timesteps)}
        row.update(evaluate(self.model, self.envs, self.seeds, self.gamma))
        if self.eval_plan and can_plan(self.model):
            planned = evaluate(self.model, self.envs, self.seeds, self.gamma, plan=True)
            row.update({f"{key}{PLAN_SUFFIX}": value for key, value in planned.items()})
        self.eval_seconds += time.perf_counter() - start
        self.curve.append(row)
        return row

    def _on_training_start(self) -> None:
        if not self.envs:
            self.envs = [self.make_env() for _ in range(self.n_episodes)]
        self._next_eval = self.model.num_timesteps
        self._evaluate_due()

    def _evaluate_due(self) -> None:
        if self.model.num_timesteps >= self._next_eval and self.model.num_timesteps < self.total_timesteps:
            self.evaluate_now()
            while self._next_eval <= self.model.num_timesteps:
                self._next_eval += self.eval_freq

    def _on_step(self) -> bool:
        # A training episode ended by a bound: terminated (not truncated by the time limit), not a success.
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
            if done:
                self.training_episodes += 1
                if is_failure(info):
                    self.training_failures += 1
        self._evaluate_due()
        return True

    def training_safety(self) -> dict[str, float]:
        """Training episodes, those ended by a bound, and those per 1000 training steps."""
        steps = max(int(self.model.num_timesteps), 1)
        return {
            "training_episodes": self.training_episodes,
            "training_failures": self.training_failures,
            "failures_per_1000_steps": 1000.0 * self.training_failures / steps,
        }

    def _on_training_end(self) -> None:
        if not self.curve or self.curve[-1]["step"] != self.model.num_timesteps:
            self.evaluate_now()
        for env in self.envs:
            env.close()
