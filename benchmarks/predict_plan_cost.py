"""The cost of ``predict(plan=True)`` at inference, against plain ``predict()``, in the same process.

Trains RLAP-MOP briefly on ``sb3_rlap/MOCartPole-v1`` (the package's hyperparameters, torch planner, seed 0),
saves it, and loads it twice, with ``planner="pymoo"`` and ``"torch"`` (the same networks), then on
one torch thread, one observation per call (as a deployed policy acts):

1. per call, on the states the deterministic policy visits in the evaluation episodes: the median time of
   ``predict()`` and of ``predict(plan=True)``, at states outside the dangerous region (plan=True only checks
   the bounds there) and inside it (where it plans), calls interleaved;
2. per episode, on the benchmark's seeded start states: the wall time of whole episodes (env steps included)
   with and without planning, interleaved episode by episode, and the share of steps that planned.

The ratio over a whole run is about ``1 + danger share x (plan ratio - 1)``: it depends on how often the
policy is near its bounds, which is why the episode figures of a poorly trained policy are the largest.

Usage::

    python benchmarks/predict_plan_cost.py [--steps 2000] [--episodes 5] [--repeats 5] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch as th

import sb3_rlap
from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.benchmark.evaluation import EVAL_SEED_OFFSET
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs

ENV_ID = "sb3_rlap/MOCartPole-v1"
BACKENDS = ("pymoo", "torch")


def train(steps: int, seed: int, path: str) -> None:
    kwargs, extra = model_kwargs(load_hyperparams("rlap_mop", ENV_ID), action_dim=1)
    kwargs["planner"] = "torch"
    model = RLAP_MOP(extra["policy"], ENV_ID, seed=seed, **kwargs)
    model.learn(steps)
    model.save(path)


def episode(model: RLAP_MOP, env: gym.Env, seed: int, plan: bool) -> tuple[float, float, bool, int, list[np.ndarray]]:
    """One deterministic episode: wall seconds, return, success, steps in the dangerous region, the observations."""
    obs, _ = env.reset(seed=seed)
    visited, total, done = [], 0.0, False
    start = time.perf_counter()
    while not done:
        visited.append(obs)
        action, _ = model.predict(obs, deterministic=True, plan=plan)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        done = terminated or truncated
    seconds = time.perf_counter() - start
    in_danger = int(model.danger_region(np.stack(visited)).sum())
    return seconds, total, bool(info.get("is_success", False)), in_danger, visited


def per_call_ms(model: RLAP_MOP, states: list[np.ndarray], repeats: int) -> dict[str, float]:
    """Median milliseconds per call of either predict over ``states``, in blocks that alternate ``repeats`` times
    (blocks, not single calls: a plan evicts the caches a plain call that follows it would find warm)."""
    times: dict[bool, list[float]] = {False: [], True: []}
    for r in range(repeats):
        for plan in (r % 2 == 1, r % 2 == 0):  # alternate which block goes first
            for obs in states:
                start = time.perf_counter()
                model.predict(obs, deterministic=True, plan=plan)
                times[plan].append(time.perf_counter() - start)
    return {"plain": 1e3 * statistics.median(times[False]), "plan": 1e3 * statistics.median(times[True])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="training steps of the model (default 2000)")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the per-call timing")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)

    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "model.zip")
        train(args.steps, args.seed, path)
        models = {backend: RLAP_MOP.load(path, planner=backend) for backend in BACKENDS}
    env = gym.make(ENV_ID)
    seeds = [EVAL_SEED_OFFSET + i for i in range(args.episodes)]
    print(
        f"sb3_rlap {sb3_rlap.__version__}, torch {th.__version__}, 1 thread; RLAP-MOP on {ENV_ID} trained "
        f"{args.steps} steps (seed {args.seed}); population 50 x 20 generations; batch 1"
    )

    # The states the deterministic policy visits, split by whether plan=True would plan there.
    states = [obs for seed in seeds for obs in episode(models["torch"], env, seed, plan=False)[4]]
    danger = models["torch"].danger_region(np.stack(states))
    groups = {
        "outside": [s for s, d in zip(states, danger) if not d],
        "inside": [s for s, d in zip(states, danger) if d],
    }
    print(
        f"\n1. per call: {len(states)} visited states, {len(groups['inside'])} in the dangerous region; "
        f"median ms, {args.repeats} alternating blocks"
    )
    print("| backend | states | predict() ms | predict(plan=True) ms | ratio |")
    print("|---|---|---:|---:|---:|")
    for backend, model in models.items():
        for name, group in groups.items():
            if group:
                ms = per_call_ms(model, group, args.repeats)
                print(f"| {backend} | {name} | {ms['plain']:.3f} | {ms['plan']:.3f} | {ms['plan'] / ms['plain']:.1f} |")

    print(f"\n2. whole episodes (env steps included), {args.episodes} seeded starts, interleaved")
    print("| backend | | seconds | steps | in danger | mean return | successes | seconds over predict()'s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for backend, model in models.items():
        totals = {plan: np.zeros(5) for plan in (False, True)}  # seconds, steps, in danger, return, successes
        for i, seed in enumerate(seeds):
            for plan in (False, True) if i % 2 == 0 else (True, False):
                seconds, total, success, in_danger, visited = episode(model, env, seed, plan)
                totals[plan] += (seconds, len(visited), in_danger, total, success)
        for plan, (time_s, steps, danger_steps, returns, successes) in totals.items():
            name, ratio = ("predict(plan=True)", time_s / totals[False][0]) if plan else ("predict()", 1.0)
            print(
                f"| {backend} | {name} | {time_s:.2f} | {steps:.0f} | {danger_steps / steps:.0%} | "
                f"{returns / len(seeds):.1f} | {successes:.0f} | {ratio:.1f} |"
            )


if __name__ == "__main__":
    main()
