"""Why RLAP-MOP's edge over DDPG is small on the cart-pole: what happens when training enters the dangerous region.

    python benchmarks/cartpole_diagnosis.py [--seeds 3] [--actor-lr 2.5e-5] [--danger 0.8] [--out FILE]

Trains DDPG and RLAP-MOP (torch planner) with the package's cart-pole settings and records, for every training
episode that enters the dangerous region (some ``|s_i| > danger * bound_i``), whether it left the region again
without failing: a *rescue*, by the planner (RLAP-MOP) or by the noisy policy (DDPG). For the state at which each
episode entered the region it also asks the physics whether any rescue was possible: holding the full force
(+1 or -1) from there, does the state leave the region before a bound is crossed? If that oracle rescues few
entries, planning at this danger fraction cannot lengthen the training episodes, and RLAP can only help through
the MSD imitation of the planned actions.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.envs.cartpole import MOCartPoleEnv
from sb3_rlap.experiments.benchmark.runner import make_env_factory
from sb3_rlap.experiments.benchmark.settings import resolve_hyperparams
from sb3_rlap.experiments.hyperparams import algorithms, model_kwargs

ENV_ID = "sb3_rlap/MOCartPole-v0"


def full_force_rescues(state: np.ndarray, danger: DangerRegion, max_steps: int = 100) -> bool:
    """Whether holding action +1 or -1 from ``state`` leaves the dangerous region before a bound is crossed."""
    env = MOCartPoleEnv()
    env.reset(seed=0)
    for action in (1.0, -1.0):
        env.state, env.steps = state.astype(np.float64).copy(), 0
        for _ in range(max_steps):
            obs, _, terminated, _, _ = env.step(np.array([action]))
            if terminated:
                break
            if not danger(obs[None])[0]:
                return True
    return False


class DangerEntries(BaseCallback):
    """Per training episode: the state where it first entered the dangerous region, and whether it left it."""

    def __init__(self, danger: DangerRegion) -> None:
        super().__init__()
        self.danger = danger
        self.entries: list[np.ndarray] = []
        self.rescued: list[bool] = []
        self.lengths: list[int] = []
        self._inside = False
        self._length = 0

    def _on_step(self) -> bool:
        done, info = bool(self.locals["dones"][0]), self.locals["infos"][0]
        obs = info["terminal_observation"] if done else self.locals["new_obs"][0]
        inside = bool(self.danger(obs[None])[0])
        self._length += 1
        if inside and not self._inside:
            self.entries.append(np.asarray(obs, dtype=np.float64))
            self.rescued.append(False)
        if self._inside and not inside and not done:
            self.rescued[-1] = True
        self._inside = inside and not done
        if done:
            self.lengths.append(self._length)
            self._length = 0
        return True


def diagnose(algo: str, seed: int, actor_lr: float, danger_fraction: float) -> dict[str, Any]:
    overrides: dict[str, Any] = {"planner_backend": "torch", "danger_fraction": danger_fraction}
    if algo == "ddpg":
        overrides = {}
    params = resolve_hyperparams([algo], ENV_ID, overrides=overrides, actor_lr=actor_lr)[0][algo]
    kwargs, extra = model_kwargs(params, action_dim=1)
    env = make_env_factory(ENV_ID, extra.get("env_wrapper"))()
    danger = DangerRegion(env.unwrapped.state_bounds, danger_fraction)
    model = algorithms()[algo]("MlpPolicy", env, seed=seed, device="cpu", **kwargs)
    callback = DangerEntries(danger)
    model.learn(int(params["n_timesteps"]), callback=callback)
    entries = len(callback.entries)
    possible = sum(full_force_rescues(state, danger) for state in callback.entries)
    return {
        "algo": algo,
        "seed": seed,
        "episodes": len(callback.lengths),
        "mean_episode_length": float(np.mean(callback.lengths)),
        "danger_entries": entries,
        "rescued": int(sum(callback.rescued)),
        "full_force_could_rescue": int(possible),
        "planned_steps": int(getattr(model, "total_planned_steps", 0)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--actor-lr", type=float, default=2.5e-5)
    parser.add_argument("--danger", type=float, default=0.8)
    parser.add_argument("--out", default=None, help="also write the rows as JSON here")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = [
        diagnose(algo, seed, args.actor_lr, args.danger) for algo in ("ddpg", "rlap_mop") for seed in range(args.seeds)
    ]
    print(f"actor lr {args.actor_lr:g}, danger fraction {args.danger:g}, 6000 training steps")
    print("| algorithm | seed | episodes | mean length | entered danger | left it again | full force could |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        print(
            f"| {row['algo']} | {row['seed']} | {row['episodes']} | {row['mean_episode_length']:.1f} | "
            f"{row['danger_entries']} | {row['rescued']} | {row['full_force_could_rescue']} |"
        )
    if args.out:
        with open(args.out, "w") as file:
            json.dump({"settings": vars(args), "rows": rows}, file, indent=1)


if __name__ == "__main__":
    main()
