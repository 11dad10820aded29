"""Why RLAP-MOP's edge over DDPG is small on the cart-pole: what happens when training enters the dangerous region.

    python benchmarks/cartpole_diagnosis.py [--env sb3_rlap/MOCartPole-v0] [--seeds 3] [--actor-lr 2.5e-5]
        [--danger 0.8] [--out FILE]

Trains DDPG and RLAP-MOP (torch planner) with the package's cart-pole settings and records, for every training
episode that enters the dangerous region (some ``|s_i| > danger * bound_i``), whether it left the region again
without failing: a *rescue*, by the planner (RLAP-MOP) or by the noisy policy (DDPG). For the state at which each
episode entered the region it also asks the physics whether any rescue was possible: holding the full force
(+1 or -1) from there, does the state leave the region before a bound is crossed? If that oracle rescues few
entries, planning at this danger fraction cannot lengthen the training episodes, and RLAP can only help through
the MSD imitation of the planned actions.

For RLAP-MOP it also records where the planner's actions went: which bounded dimension put each planned state
in danger, how large the planned actions are against the policy's own (noisy) ones, how the critic values them
against the policy's, how often a training episode failed within 10 steps of a planned step, and at what share
of the planned states RLAP's blind-model check found the reward model unable to tell actions apart, per
objective.
"""

from __future__ import annotations

import argparse
import copy
import json
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.experiments.benchmark.runner import make_env_factory
from sb3_rlap.experiments.benchmark.settings import resolve_hyperparams
from sb3_rlap.experiments.hyperparams import model_kwargs
from sb3_rlap.experiments.registry import algorithms

ENV_ID = "sb3_rlap/MOCartPole-v0"
FAIL_WINDOW = 10  # steps after a planned step in which a failure is attributed to it


def full_force_rescues(state: np.ndarray, danger: DangerRegion, physics: Any, max_steps: int = 100) -> bool:
    """Whether holding action +1 or -1 from ``state`` leaves the dangerous region before a bound is crossed."""
    env = copy.deepcopy(physics)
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
        self.failure_steps: list[int] = []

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
            if not info.get("TimeLimit.truncated", False):
                self.failure_steps.append(int(self.num_timesteps))
        return True


class PlannedSteps:
    """Spy on ``model._plan``: per planned state, what put it in danger and how the plan compares with the policy's
    own action (still planning exactly as before)."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.rows: list[dict[str, Any]] = []
        self.blind = np.zeros(model.reward_dim, dtype=np.int64)
        self._plan = model._plan
        model._plan = self
        count_blind = model._count_blind

        def counted(obs: th.Tensor) -> None:  # RLAP's own blind-model check, totalled over training
            before = model._blind_counts.copy()
            count_blind(obs)
            self.blind += model._blind_counts - before

        model._count_blind = counted

    def __call__(self, obs, policy_actions, rng, check_blind=False, envs=None):  # type: ignore[no-untyped-def]
        actions, rows, pareto, spread = self._plan(obs, policy_actions, rng, check_blind, envs)
        raw_obs = self.model._raw_obs(obs)
        region = self.model.danger_region
        beyond = np.abs(raw_obs - region.center) > region.threshold
        if region.features is not None:  # then the bounded features (Palpation-v2's F, dn, d_alpha)
            low, high = region.feature_bounds
            half = self.model.danger_fraction * (high - low) / 2
            beyond = np.hstack([beyond, np.abs(region.features(raw_obs) - (low + high) / 2) > half])
        with th.no_grad():
            o = th.as_tensor(obs, dtype=th.float32)
            q_plan = self.model._critic_value(o, th.as_tensor(actions, dtype=th.float32)).numpy()
            q_policy = self.model._critic_value(o, th.as_tensor(policy_actions, dtype=th.float32)).numpy()
        for i in range(len(obs)):
            self.rows.append(
                {
                    "step": int(self.model.num_timesteps),
                    "beyond": beyond[i].tolist(),
                    "plan": float(np.abs(actions[i]).mean()),
                    "policy": float(np.abs(policy_actions[i]).mean()),
                    "same_sign": bool(np.sign(actions[i][0]) == np.sign(policy_actions[i][0])),
                    "q_gain": float(q_plan[i] - q_policy[i]),
                }
            )
        return actions, rows, pareto, spread


def planned_summary(spy: PlannedSteps, failure_steps: list[int], obs_dim: int) -> dict[str, Any]:
    rows = spy.rows
    if not rows:
        return {}
    steps = np.array([row["step"] for row in rows])
    failures = np.array(failure_steps)
    followed = [bool(((failures > s) & (failures <= s + FAIL_WINDOW)).any()) for s in steps]
    return {
        "planned_states": len(rows),
        "triggered_by_dim": np.mean([row["beyond"] for row in rows], axis=0).round(3).tolist(),
        "only_velocity": float(np.mean([not row["beyond"][0] and not row["beyond"][2] for row in rows]))
        if obs_dim == 4
        else None,
        "mean_abs_plan": float(np.mean([row["plan"] for row in rows])),
        "saturated_plan": float(np.mean([row["plan"] > 0.95 for row in rows])),
        "mean_abs_policy": float(np.mean([row["policy"] for row in rows])),
        "same_sign_as_policy": float(np.mean([row["same_sign"] for row in rows])),
        "q_plan_minus_q_policy": float(np.mean([row["q_gain"] for row in rows])),
        "failure_within_10_steps": float(np.mean(followed)),
        "blind_share_by_objective": (spy.blind / len(rows)).round(3).tolist(),
    }


def print_planned_steps_and_save(rows: list[dict[str, Any]], args: argparse.Namespace) -> None:
    """A diagnosis's last part: the planned-steps table, then the rows as JSON to ``args.out`` (if given)."""
    print_planned_steps(rows)
    if args.out:
        with open(args.out, "w") as file:
            json.dump({"settings": vars(args), "rows": rows}, file, indent=1)


def print_planned_steps(rows: list[dict[str, Any]]) -> None:
    """The table of :func:`planned_summary` for the rows that planned ("only a velocity": cart-pole only)."""
    planned = [row for row in rows if "planned_states" in row]
    if not planned:
        return
    print(
        "\nRLAP-MOP's planned steps (triggered by dim: share of planned states beyond 80 % of each bound, the state's "
        "dimensions, then the danger features where the env has them):"
    )
    print(
        "| seed | planned | triggered by dim | only a velocity | mean abs plan / policy | plan saturated | "
        "same sign | Q(plan) - Q(policy) | failure within 10 steps | blind share per objective |"
    )
    print("|---:|---:|---|---:|---|---:|---:|---:|---:|---|")
    for row in planned:
        only = "—" if row["only_velocity"] is None else f"{row['only_velocity']:.2f}"
        print(
            f"| {row['seed']} | {row['planned_states']} | {row['triggered_by_dim']} | {only} | "
            f"{row['mean_abs_plan']:.2f} / {row['mean_abs_policy']:.2f} | {row['saturated_plan']:.2f} | "
            f"{row['same_sign_as_policy']:.2f} | {row['q_plan_minus_q_policy']:.3f} | "
            f"{row['failure_within_10_steps']:.2f} | {row['blind_share_by_objective']} |"
        )


def diagnose(env_id: str, algo: str, seed: int, actor_lr: float, danger_fraction: float) -> dict[str, Any]:
    # The paper's algorithm, as in the committed diagnosis (RLAP's default is planning="guarded" since issue 19).
    overrides: dict[str, Any] = {"planner": "torch", "danger_fraction": danger_fraction, "planning": "paper"}
    if algo == "ddpg":
        overrides = {}
    params = resolve_hyperparams([algo], env_id, overrides=overrides, actor_lr=actor_lr)[0][algo]
    kwargs, extra = model_kwargs(params, action_dim=1)
    env = make_env_factory(env_id, extra.get("env_wrapper"))()
    danger = DangerRegion(env.unwrapped.state_bounds, danger_fraction)  # type: ignore[attr-defined]
    model = algorithms()[algo]("MlpPolicy", env, seed=seed, device="cpu", **kwargs)
    spy = PlannedSteps(model) if algo != "ddpg" else None
    callback = DangerEntries(danger)
    model.learn(int(params["n_timesteps"]), callback=callback)
    entries = len(callback.entries)
    possible = sum(full_force_rescues(state, danger, env.unwrapped) for state in callback.entries)
    planned = planned_summary(spy, callback.failure_steps, len(danger.center)) if spy is not None else {}
    return {
        "algo": algo,
        "seed": seed,
        "episodes": len(callback.lengths),
        "mean_episode_length": float(np.mean(callback.lengths)),
        "danger_entries": entries,
        "rescued": int(sum(callback.rescued)),
        "full_force_could_rescue": int(possible),
        "planned_steps": int(getattr(model, "total_planned_steps", 0)),
        "training_failures": len(callback.failure_steps),
        **planned,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=ENV_ID)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--actor-lr", type=float, default=2.5e-5)
    parser.add_argument("--danger", type=float, default=0.8)
    parser.add_argument("--out", default=None, help="also write the rows as JSON here")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = [
        diagnose(args.env, algo, seed, args.actor_lr, args.danger)
        for algo in ("ddpg", "rlap_mop")
        for seed in range(args.seeds)
    ]
    print(f"{args.env}, actor lr {args.actor_lr:g}, danger fraction {args.danger:g}, 6000 training steps")
    print(
        "| algorithm | seed | episodes | failures | mean length | entered danger | left it again | full force could |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        print(
            f"| {row['algo']} | {row['seed']} | {row['episodes']} | {row['training_failures']} | "
            f"{row['mean_episode_length']:.1f} | {row['danger_entries']} | {row['rescued']} | "
            f"{row['full_force_could_rescue']} |"
        )
    print_planned_steps_and_save(rows, args)


if __name__ == "__main__":
    main()
