"""TrainingFailuresCallback against the env's own terminated/truncated flags, on the package's cart-pole."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from stable_baselines3 import DDPG
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_rlap
from sb3_rlap import TrainingFailuresCallback

STEPS = 600  # per env; random actions, since learning never starts


class FlagCounter(gym.Wrapper):
    """Counts episode ends from the env's own flags, before SB3 translates them into infos."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.failures = self.truncations = 0

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if info.get("failure", terminated and not truncated and not info.get("is_success", False)):
            self.failures += 1
        elif truncated and not terminated:
            self.truncations += 1
        return obs, float(reward), terminated, truncated, info


class EndsAsSuccess(gym.Wrapper):
    """Terminates every 7th step of an episode with ``info["is_success"]``: a goal reached, not a failure."""

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        self.t = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        if self.t == 7 and not terminated:
            terminated, truncated, info = True, False, {**info, "is_success": True}
        return obs, reward, terminated, truncated, info


class FailsAtTheTimeLimit(gym.Wrapper):
    """Marks ``info["failure"]`` on the step its time limit cuts: the env's own verdict overrides the rule."""

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and not terminated:
            info = {**info, "failure": True}
        return obs, reward, terminated, truncated, info


class Recorder(KVWriter):
    def __init__(self) -> None:
        self.dumps: list[dict[str, Any]] = []

    def write(self, key_values: dict[str, Any], key_excluded: dict, step: int = 0) -> None:
        self.dumps.append({**key_values, "step": step})


def test_counts_match_the_env_flags() -> None:
    # A 60-step time limit cuts some random-action episodes; the pole ends the others.
    counters = [FlagCounter(gym.make("sb3_rlap/MOCartPole-v1", max_episode_steps=60)) for _ in range(2)]
    success_env = FlagCounter(EndsAsSuccess(gym.make("sb3_rlap/MOCartPole-v1")))
    # Every episode ends at its 5-step limit, each a failure by the env's own info["failure"].
    failing_env = FlagCounter(FailsAtTheTimeLimit(gym.make("sb3_rlap/MOCartPole-v1", max_episode_steps=5)))
    envs = [*counters, success_env, failing_env]
    model = DDPG("MlpPolicy", DummyVecEnv([lambda env=env: env for env in envs]), learning_starts=10**6, seed=0)
    recorder = Recorder()
    model.set_logger(Logger(folder=None, output_formats=[recorder]))
    callback = TrainingFailuresCallback()
    model.learn(STEPS * len(envs), callback=callback, log_interval=1)

    failures, truncations = sum(e.failures for e in envs), sum(e.truncations for e in envs)
    assert failures > 0 and truncations > 0  # both kinds of ending happened
    assert failing_env.failures == STEPS // 5 and failing_env.truncations == 0
    assert (callback.failures, callback.truncations) == (failures, truncations)
    assert callback.episodes > failures + truncations  # the successful terminations, counted as neither
    assert callback.steps == STEPS * len(envs)
    logged = [dump for dump in recorder.dumps if "rollout/failures" in dump]
    assert logged and logged[-1]["rollout/failures"] <= failures
    assert [d["rollout/failures"] for d in logged] == sorted(d["rollout/failures"] for d in logged)
    last = logged[-1]
    assert last["rollout/failures_per_1000_steps"] == 1000.0 * last["rollout/failures"] / last["step"] > 0
    assert last["rollout/truncations"] <= truncations


def test_exported() -> None:
    assert sb3_rlap.TrainingFailuresCallback is TrainingFailuresCallback
