"""Buffers of RLAP: a replay buffer that also keeps the reward vector, and the planned pairs."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class VectorRewardReplayBufferSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    vector_rewards: th.Tensor


def read_vector_rewards(infos: list[dict[str, Any]], reward_key: str, reward_dim: int) -> np.ndarray:
    """The per-objective rewards of one VecEnv step, shape ``(n_envs, reward_dim)``.

    :raises ValueError: when an env does not report them, or reports a vector of another length
    """
    rows = []
    for i, info in enumerate(infos):
        if reward_key not in info:
            raise ValueError(
                f"env {i} did not put the per-objective rewards in info[{reward_key!r}]. RLAP needs the reward "
                f"vector: wrap an MO-Gymnasium env in mo_gymnasium.wrappers.LinearReward (it writes "
                f"info['vector_reward']), or set reward_key to the info key your env uses."
            )
        row = np.asarray(info[reward_key], dtype=np.float32).reshape(-1)
        if row.shape[0] != reward_dim:
            raise ValueError(
                f"env {i} reported info[{reward_key!r}] with {row.shape[0]} objectives but the reward model has "
                f"reward_dim={reward_dim}: every step must report the same number of objectives (the env's "
                f"reward_space shape, or the reward_dim you passed)"
            )
        rows.append(row)
    return np.stack(rows)


class VectorRewardReplayBuffer(ReplayBuffer):
    """SB3's ``ReplayBuffer`` that also stores ``info[reward_key]`` for the reward model.

    :param reward_dim: ``m``, the number of objectives
    :param reward_key: the info key holding the reward vector
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        reward_dim: int = 1,
        reward_key: str = "vector_reward",
    ) -> None:
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device,
            n_envs,
            optimize_memory_usage,
            handle_timeout_termination,
        )
        self.reward_dim = reward_dim
        self.reward_key = reward_key
        self.vector_rewards = np.zeros((self.buffer_size, self.n_envs, reward_dim), dtype=np.float32)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        # Read first: a bad info must not leave a half-written transition behind.
        vector_rewards = read_vector_rewards(infos, self.reward_key, self.reward_dim)
        self.vector_rewards[self.pos] = vector_rewards
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> VectorRewardReplayBufferSamples:
        # As ReplayBuffer._get_samples, keeping the env indices to read the matching reward vectors.
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.optimize_memory_usage:
            next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :]
        else:
            next_obs = self.next_observations[batch_inds, env_indices, :]
        dones = self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])
        obs = self._normalize_obs(self.observations[batch_inds, env_indices, :], env)
        return VectorRewardReplayBufferSamples(
            observations=self.to_torch(obs),  # type: ignore[arg-type]
            actions=self.to_torch(self.actions[batch_inds, env_indices, :]),
            next_observations=self.to_torch(self._normalize_obs(next_obs, env)),  # type: ignore[arg-type]
            dones=self.to_torch(dones.reshape(-1, 1)),
            rewards=self.to_torch(self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env)),
            discounts=None,
            vector_rewards=self.to_torch(self.vector_rewards[batch_inds, env_indices, :]),
        )


class PlannedPairsBuffer:
    """Ring buffer of the ``capacity`` newest planned (raw observation, scaled action) pairs.

    Shared by all envs of a run (the paper's ``H`` newest planned transitions), pickled with the
    model so that a resumed run continues with the same pairs.

    :param capacity: ``H``
    :param obs_dim: observation size
    :param action_dim: action size
    """

    def __init__(self, capacity: int, obs_dim: int, action_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"planned_batch_size must be >= 1, got {capacity}")
        self.capacity = capacity
        self.observations = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, action_dim), dtype=np.float32)
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, observations: np.ndarray, actions: np.ndarray) -> None:
        """Append pairs ``(k, obs_dim), (k, action_dim)``, overwriting the oldest."""
        for obs, action in zip(observations, actions, strict=True):
            self.observations[self.pos] = obs
            self.actions[self.pos] = action
            self.pos = (self.pos + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """All stored pairs (order does not matter for the mean in the MSD loss)."""
        return self.observations[: self.size], self.actions[: self.size]

    def resized(self, capacity: int) -> PlannedPairsBuffer:
        """A buffer of ``capacity`` holding the newest of these pairs (``load(path, planned_batch_size=...)``)."""
        order = np.arange(self.pos - self.size, self.pos) % self.capacity  # oldest first
        buffer = PlannedPairsBuffer(capacity, self.observations.shape[1], self.actions.shape[1])
        buffer.add(self.observations[order], self.actions[order])
        return buffer
