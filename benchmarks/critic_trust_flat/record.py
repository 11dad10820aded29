"""Record the windows the critic's trust is estimated on, where the realised returns differ and where they hardly do.

Two runs, as a user would start them: RLAP-MOP (``planning="auto"``) on the cart-pole v1 at the paper's settings,
6000 steps, and RLAP-MOP (``planning="guarded"``) on InvertedDoublePendulum-v5 with the tip height as a bounded
feature, nets [64, 64], 16000 steps, where the episodes reach the 1000-step limit from about 12000 steps on. At
every estimate (1000 steps) the script prints the realised returns' coefficient of variation, the share of
truncated transitions and the rank estimate, and stores the window (the realised returns, bootstrapped at a time
limit, and the critic's Q) in ``windows.npz``, which ``tests/test_critic_trust.py`` replays::

    python benchmarks/critic_trust_flat/record.py > benchmarks/critic_trust_flat/record.txt
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.statistics import spearman
from sb3_rlap.common.wrappers import BoundProximityObjectives
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.rlap.critic_trust import realised_returns

HERE = os.path.dirname(os.path.abspath(__file__))
KEEP = {"cartpole": (3000, 6000), "double_pendulum": (3000, 11000, 12000, 16000)}


def tip_height(obs: np.ndarray) -> np.ndarray:
    s1, s2, c1, c2 = obs[:, 1], obs[:, 2], obs[:, 3], obs[:, 4]
    return (0.6 * c1 + 0.6 * (c1 * c2 - s1 * s2))[:, None]


class Windows(BaseCallback):
    """The trust estimate's window at every estimate: realised returns (bootstrapped as the estimate does) and Q."""

    def __init__(self, task: str, store: dict[str, np.ndarray]) -> None:
        super().__init__()
        self.task, self.store = task, store

    def _on_step(self) -> bool:
        model = self.model
        if model.num_timesteps % 1000:
            return True
        buffer = model.replay_buffer
        found = realised_returns(buffer, model.critic_trust.window, model.gamma)
        if len(found.rows) < 100:
            return True
        returns = found.returns.copy()
        with th.no_grad():
            q = model._critic_value(
                th.as_tensor(buffer.observations[found.rows, found.envs]),
                th.as_tensor(buffer.actions[found.rows, found.envs]),
            ).numpy()
            if found.truncated.any():
                last = th.as_tensor(
                    buffer.next_observations[found.tail_rows[found.truncated], found.envs[found.truncated]]
                )
                tail = model._critic_value(last, model.policy._predict(last, deterministic=True)).numpy()
                returns[found.truncated] += found.tail_discount[found.truncated] * tail
        step = model.num_timesteps
        print(
            f"{self.task} {step}: cv {returns.std() / np.abs(returns).mean():.3f}, truncated "
            f"{found.truncated.mean():.2f}, rank {spearman(q, returns):.3f}",
            flush=True,
        )
        if step in KEEP[self.task]:
            self.store[f"{self.task}_{step}_returns"] = returns.astype(np.float32)
            self.store[f"{self.task}_{step}_q"] = q.astype(np.float32)
        return True


def main() -> None:
    th.set_num_threads(1)
    store: dict[str, np.ndarray] = {}
    kwargs, extra = model_kwargs(load_hyperparams("rlap_mop", "sb3_rlap/MOCartPole-v1"), action_dim=1)
    cartpole = RLAP_MOP(
        extra["policy"], "sb3_rlap/MOCartPole-v1", seed=0, planning="auto", planner="torch", device="cpu", **kwargs
    )
    cartpole.learn(6000, callback=Windows("cartpole", store))
    bounds = [[1.0], [1.4]]
    env = BoundProximityObjectives(
        gym.make("InvertedDoublePendulum-v5"),
        state_bounds=[[-np.inf] * 9, [np.inf] * 9],
        danger_features=tip_height,
        feature_bounds=bounds,
    )
    pendulum = RLAP_MOP(
        "MlpPolicy",
        env,
        danger_features=tip_height,
        feature_bounds=bounds,
        planning="guarded",
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        planner="torch",
        planner_kwargs=dict(primary_objective=1),
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
        device="cpu",
    )
    pendulum.learn(16000, callback=Windows("double_pendulum", store))
    np.savez_compressed(os.path.join(HERE, "windows.npz"), **store)


if __name__ == "__main__":
    main()
