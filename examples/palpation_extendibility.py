"""Extendibility of the learned palpation policy with and without planning at inference (Pan et al. 2019, Fig. 5).

The paper (§4.2) trains RLAP-MOP on the soft-finger palpation task from an initial normal distance
``d_begin = 15 mm``, then runs the *deterministic* learned policy, with and without the additional planning in the
dangerous region, from 15, 20 and 25 mm (harder: a longer approach and less time to correct), 10 episodes each with
random initial noise. Its Fig. 5 plots the force F, the normal distance dn and the angle d_alpha over the episode,
marking successes with circles and failures with triangles; the policy with planning extends to the harder starts.

This script reproduces that experiment on ``sb3_rlap/Palpation-v1`` (``--env``; v1 is v0, the documented surrogate
of the paper's system in ``sb3_rlap.envs.palpation``, with the constants closest to the paper's DDPG level):

1. trains ``RLAP_MOP`` on the 15 mm task with the settings of ``sb3_rlap/hyperparams/rlap_mop.yml`` (the paper's:
   actor and critic learning rates 2.5e-5, ``lambda_c = 3e-4``, ``N = 50``, planning on rF, rn, r_alpha; 10000 steps),
   or loads a saved model with ``--model``;
2. runs ``model.predict(obs, deterministic=True)`` and ``model.predict(obs, deterministic=True, plan=True)`` from
   each ``d_begin`` on the same seeded start states (env seeds ``10000 + i``; the planner's RNG is reseeded with the
   same seed at every episode start, so each planned episode is reproducible on its own);
3. prints the table (success rate, mean final ``|F - Fd|``, ER = discounted return, gamma 0.99, as in the benchmark,
   episode length, share of planned steps, and which bound the failures crossed) and writes it to
   ``OUT/extendibility.md`` and ``OUT/extendibility.json`` (the JSON also holds every episode's trace), and draws
   ``OUT/extendibility.png``: rows policy / policy + planning, columns 15, 20, 25 mm, each panel three stacked
   plots of F, dn and d_alpha over the steps, one line per episode ending in a circle (success) or triangle (failure).

Run (about 10 minutes on one CPU core with the paper's 10000 steps)::

    python examples/palpation_extendibility.py                                   # train, save, evaluate, plot
    python examples/palpation_extendibility.py --timesteps 2000 --episodes 4     # a quick look
    python examples/palpation_extendibility.py --model runs/palpation_extendibility/model.zip   # evaluate only
    python examples/palpation_extendibility.py --env sb3_rlap/Palpation-v0 --out benchmarks/palpation_extendibility

The trained model is saved to ``--model-out`` (default ``OUT/model.zip``; ``--model-out none`` skips saving).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

import sb3_rlap  # noqa: F401  (registers the envs)
from sb3_rlap import RLAP_MOP
from sb3_rlap.envs.palpation import MOPalpationEnv
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.planners import PLANNER_NAMES

DEFAULT_ENV_ID = "sb3_rlap/Palpation-v1"
TRAIN_D_BEGIN_MM = 15.0
EVAL_DISTANCES_MM = (15.0, 20.0, 25.0)
ER_GAMMA = 0.99  # the benchmark's ER
EVAL_SEED_OFFSET = 10_000  # the benchmark's start states: env seeds 10000 + i
MODES = ((False, "policy"), (True, "policy + planning"))


class ProgressCallback(BaseCallback):
    """Print training progress every ``every`` steps."""

    def __init__(self, every: int = 1000) -> None:
        super().__init__()
        self.every = every
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            model: Any = self.model
            successes = list(getattr(model, "ep_success_buffer", []))
            lengths = [info["l"] for info in getattr(model, "ep_info_buffer", [])]
            print(
                f"  step {self.num_timesteps:6d}  episodes {model._episode_num:4d}  "
                f"mean length {np.mean(lengths) if lengths else float('nan'):5.1f}  "
                f"success (last {len(successes)}) {np.mean(successes) if successes else float('nan'):.2f}  "
                f"planned steps {model.total_planned_steps:5d}  {time.perf_counter() - self.start:6.0f} s",
                flush=True,
            )
        return True


def build_model(env_id: str, seed: int, planner: str) -> tuple[RLAP_MOP, int]:
    """RLAP-MOP with the ``env_id`` entry of ``rlap_mop.yml`` on the 15 mm task; returns it and ``n_timesteps``."""
    hyperparams = load_hyperparams("rlap_mop", env_id)
    env = gym.make(env_id, d_begin=TRAIN_D_BEGIN_MM / 1e3)
    kwargs, extra = model_kwargs(hyperparams, env.action_space.shape[0])  # type: ignore[index]
    model = RLAP_MOP(extra["policy"], env, seed=seed, planner=planner, **kwargs)
    return model, int(extra["n_timesteps"])


def failure_reason(info: dict[str, Any], base: MOPalpationEnv) -> str:
    """Which bound a failing step crossed (``F``, ``dn`` or ``d_alpha``; several joined by ``+``)."""
    crossed = []
    if info["force"] > base.bound_force:
        crossed.append("F")
    if info["dn"] > base.bound_normal:
        crossed.append("dn")
    if info["d_alpha"] > base.bound_angle:
        crossed.append("d_alpha")
    return "+".join(crossed)


def run_episode(model: RLAP_MOP, env_id: str, d_begin_mm: float, seed: int, plan: bool) -> dict[str, Any]:
    """One deterministic episode from ``d_begin_mm``; returns its trace (F [N], dn [mm], d_alpha [deg]) and metrics."""
    env = gym.make(env_id, d_begin=d_begin_mm / 1e3)
    base: MOPalpationEnv = env.unwrapped  # type: ignore[assignment]
    obs, info = env.reset(seed=seed)
    if plan:
        model.planner_rng = np.random.default_rng(seed)
    forces, normals, angles = [info["force"]], [info["dn"] * 1e3], [np.degrees(info["d_alpha"])]
    discounted, steps, planned_at = 0.0, 0, []
    while True:
        if plan and model.danger_region(obs[None])[0]:
            planned_at.append(steps)  # the planner chooses this step's action
        action, _ = model.predict(obs, deterministic=True, plan=plan)
        obs, reward, terminated, truncated, info = env.step(action)
        discounted += ER_GAMMA**steps * float(reward)
        steps += 1
        forces.append(info["force"])
        normals.append(info["dn"] * 1e3)
        angles.append(np.degrees(info["d_alpha"]))
        if terminated or truncated:
            break
    env.close()
    return {
        "seed": seed,
        "success": bool(info["is_success"]),
        # v2's second rate, v0/v1's success (in the band on the last step); None on v0/v1, where it is "success".
        "held": bool(info["is_success_held"]) if "is_success_held" in info else None,
        "terminated": bool(terminated),
        "failure": failure_reason(info, base) if terminated else "",
        "length": steps,
        "ER": discounted,
        "final_force_error": abs(info["force"] - base.desired_force),
        "planned_steps": len(planned_at),
        "planned_at": planned_at,
        "force": [round(float(v), 4) for v in forces],
        "dn_mm": [round(float(v), 4) for v in normals],
        "d_alpha_deg": [round(float(v), 4) for v in angles],
    }


def evaluate(model: RLAP_MOP, env_id: str, distances: list[float], n_episodes: int) -> list[dict[str, Any]]:
    """Every (distance, planning) cell: its episodes and summary metrics."""
    seeds = [EVAL_SEED_OFFSET + i for i in range(n_episodes)]
    cells = []
    for d_begin in distances:
        for plan, label in MODES:
            start = time.perf_counter()
            episodes = [run_episode(model, env_id, d_begin, seed, plan) for seed in seeds]
            returns = [e["ER"] for e in episodes]
            failures: dict[str, int] = {}
            for e in episodes:
                if e["failure"]:
                    failures[e["failure"]] = failures.get(e["failure"], 0) + 1
            cell = {
                "d_begin_mm": d_begin,
                "planning": plan,
                "mode": label,
                "SR": float(np.mean([e["success"] for e in episodes])),
                "SR_held": None if episodes[0]["held"] is None else float(np.mean([e["held"] for e in episodes])),
                "final_force_error_mean": float(np.mean([e["final_force_error"] for e in episodes])),
                "ER_mean": float(np.mean(returns)),
                "ER_std": float(np.std(returns)),
                "length_mean": float(np.mean([e["length"] for e in episodes])),
                "planned_fraction": sum(e["planned_steps"] for e in episodes) / sum(e["length"] for e in episodes),
                "failures": failures,
                "seconds": time.perf_counter() - start,
                "episodes": episodes,
            }
            cells.append(cell)
            print(f"  {d_begin:g} mm, {label:17s}: SR {cell['SR']:.2f}  ({cell['seconds']:.0f} s)", flush=True)
    return cells


def format_table(cells: list[dict[str, Any]]) -> str:
    """The results as a Markdown table."""
    held = cells[0]["SR_held"] is not None
    lines = [
        f"| d_begin [mm] | planning | SR |{' SR held |' if held else ''} mean final \\|F - Fd\\| [N] | ER mean (std) "
        "| mean length | planned steps | failures (bound crossed) |",
        f"|---:|:---|---:|{'---:|' if held else ''}---:|---:|---:|---:|:---|",
    ]
    for c in cells:
        failures = ", ".join(f"{k}: {v}" for k, v in sorted(c["failures"].items())) or "none"
        lines.append(
            f"| {c['d_begin_mm']:g} | {'yes' if c['planning'] else 'no'} | {c['SR']:.2f} "
            + (f"| {c['SR_held']:.2f} " if held else "")
            + f"| {c['final_force_error_mean']:.2f} | {c['ER_mean']:.2f} ({c['ER_std']:.2f}) | {c['length_mean']:.1f} "
            f"| {100 * c['planned_fraction']:.0f} % | {failures} |"
        )
    return "\n".join(lines)


def plot(cells: list[dict[str, Any]], env_id: str, path: str, title: str) -> None:
    """Fig. 5 layout: rows policy / policy + planning, columns the distances; F, dn, d_alpha stacked in each panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    base: MOPalpationEnv = gym.make(env_id).unwrapped  # type: ignore[assignment]
    fd, tol = base.desired_force, base.success_tolerance * base.desired_force
    bounds = (base.bound_force, base.bound_normal * 1e3, np.degrees(base.bound_angle))
    quantities = (("force", "F [N]"), ("dn_mm", "dn [mm]"), ("d_alpha_deg", r"d$\alpha$ [deg]"))
    distances = sorted({c["d_begin_mm"] for c in cells})
    by_key = {(c["d_begin_mm"], c["planning"]): c for c in cells}
    max_steps = base.max_steps
    colours = plt.get_cmap("tab10")

    fig = plt.figure(figsize=(5.0 * len(distances), 11.5))
    outer = fig.add_gridspec(2, len(distances), hspace=0.28, wspace=0.22, left=0.06, right=0.99, top=0.9, bottom=0.08)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for row, (plan, label) in enumerate(MODES):
        for col, d_begin in enumerate(distances):
            cell = by_key[(d_begin, plan)]
            inner = outer[row, col].subgridspec(3, 1, hspace=0.08)
            axes = [fig.add_subplot(inner[k]) for k in range(3)]
            for k, ((key, ylabel), bound, ax) in enumerate(zip(quantities, bounds, axes, strict=True)):
                if key == "force":
                    ax.axhspan(fd - tol, fd + tol, color="0.8", lw=0)
                    ax.axhline(fd, color="k", lw=0.8, ls=":")
                ax.axhline(bound, color="red", ls="--", lw=0.9)
                for i, episode in enumerate(cell["episodes"]):
                    values = episode[key]
                    colour = colours(i % 10)
                    ax.plot(range(len(values)), values, color=colour, lw=1.0, alpha=0.85)
                    if key == "dn_mm" and episode["planned_at"]:
                        at = episode["planned_at"]
                        ax.plot(at, [values[t] for t in at], ".", color=colour, ms=4, zorder=4)
                    marker = "o" if episode["success"] else "^"
                    ax.plot(
                        len(values) - 1,
                        values[-1],
                        marker,
                        ms=6,
                        mfc="none" if episode["success"] else colour,
                        mec=colour,
                        mew=1.3,
                        clip_on=False,
                        zorder=5,
                    )
                top = 1.15 * max(bound, max(max(e[key]) for e in cell["episodes"]))
                ax.set_ylim(-0.04 * top, top)
                ax.set_xlim(0, max_steps)
                ax.grid(alpha=0.3, lw=0.5)
                ax.tick_params(labelsize=8)
                if col == 0:
                    ax.set_ylabel(ylabel, fontsize=9)
                if k < 2:
                    ax.tick_params(labelbottom=False)
                else:
                    ax.set_xlabel("step (0.1 s each)", fontsize=9)
            n = len(cell["episodes"])
            successes = sum(e["success"] for e in cell["episodes"])
            axes[0].set_title(
                f"({letters[row * len(distances) + col]}) {label}, d_begin = {d_begin:g} mm: {successes}/{n} succeed",
                fontsize=10,
                fontweight="bold" if plan else "normal",
            )
    legend = [
        Line2D([], [], marker="o", ls="none", mfc="none", mec="k", label="episode end: success"),
        Line2D([], [], marker="^", ls="none", color="k", label="episode end: failure (a bound crossed)"),
        Line2D([], [], marker=".", ls="-", color="k", lw=1.0, ms=6, label="dn where the planner acted (plan=True)"),
        Line2D([], [], color="red", ls="--", label="bound (failure past it)"),
        Line2D([], [], color="0.8", lw=6, label=r"success band $|F - F_d| < 0.15\,F_d$"),
    ]
    fig.legend(handles=legend, loc="lower center", ncol=5, fontsize=9, frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--env", default=DEFAULT_ENV_ID, help=f"palpation env id (default {DEFAULT_ENV_ID})")
    parser.add_argument("--timesteps", type=int, default=None, help="training steps (default: the yml's, 10000)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    parser.add_argument("--episodes", type=int, default=10, help="evaluation episodes per cell (default 10)")
    parser.add_argument("--out", default="runs/palpation_extendibility", help="output folder")
    parser.add_argument("--model", default=None, help="load this saved RLAP_MOP model instead of training")
    parser.add_argument(
        "--model-out", default=None, help="where to save the trained model (default OUT/model.zip; 'none': don't)"
    )
    parser.add_argument("--planner", default="pymoo", choices=PLANNER_NAMES, help="planner (default pymoo)")
    parser.add_argument(
        "--distances", type=float, nargs="+", default=list(EVAL_DISTANCES_MM), help="d_begin values in mm"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if args.model is not None and (args.timesteps is not None or args.model_out is not None):
        parser.error("--model evaluates a saved model: it cannot be combined with --timesteps or --model-out")
    th.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)

    start = time.perf_counter()
    if args.model is not None:
        print(f"Loading {args.model}")
        model = RLAP_MOP.load(args.model, planner=args.planner, device="cpu")
        timesteps, train_seconds = int(model.num_timesteps), None
        args.seed = model.seed
    else:
        model, default_timesteps = build_model(args.env, args.seed, args.planner)
        timesteps = default_timesteps if args.timesteps is None else args.timesteps
        print(
            f"Training RLAP-MOP on {args.env} (d_begin = {TRAIN_D_BEGIN_MM:g} mm) for {timesteps} steps, seed "
            f"{args.seed}: actor lr {model.actor_lr_schedule(1.0):g}, critic lr {model.lr_schedule(1.0):g}, lambda_c "
            f"{model.msd_coef_growth:g}, N = {model.planner.population_size}, "
            f"planning objectives {model.planner.planning_objectives}",
            flush=True,
        )
        model.learn(timesteps, callback=ProgressCallback(max(timesteps // 10, 1)))
        train_seconds = time.perf_counter() - start
        model_out = os.path.join(args.out, "model.zip") if args.model_out is None else args.model_out
        if model_out.lower() != "none":
            model.save(model_out)
            print(f"Saved the model to {model_out}")
    last_seed = EVAL_SEED_OFFSET + args.episodes - 1
    print(f"Evaluating {args.episodes} episodes per cell (seeds {EVAL_SEED_OFFSET}..{last_seed})")
    eval_start = time.perf_counter()
    cells = evaluate(model, args.env, args.distances, args.episodes)
    eval_seconds = time.perf_counter() - eval_start

    table = format_table(cells)
    source = f"{timesteps} training steps, seed {args.seed}"
    if args.model:
        source += f", loaded from {args.model}"
    header = (
        f"RLAP-MOP trained on {args.env} from 15 mm ({source}, planner {args.planner}); deterministic policy "
        f"with and without planning at inference, {args.episodes} episodes per cell (env seeds "
        f"{EVAL_SEED_OFFSET}..{EVAL_SEED_OFFSET + args.episodes - 1}, the same for both modes)."
    )
    print()
    print(table)
    training = "Model loaded" if train_seconds is None else f"Training {train_seconds:.0f} s"
    with open(os.path.join(args.out, "extendibility.md"), "w") as file:
        file.write("# Palpation extendibility (paper Fig. 5)\n\n")
        file.write(header + "\n\n")
        file.write(table + "\n\n")
        file.write(
            "SR: success rate, the env's `info['is_success']` (v0, v1: |F - Fd| < 0.15 Fd on the last step, within "
            "the bounds; v2: that band reached within the bounds at some step; SR held, v2 only: v0/v1's). ER: "
            "discounted return (gamma = 0.99). Planned steps: share of the steps in the dangerous region, where "
            "`plan=True` acts with the planner. Failures: which bound ended the episode early.\n\n"
            f"{training}, evaluation {eval_seconds:.0f} s. Figure: `extendibility.png`.\n"
        )
    summary = {
        "env_id": args.env,
        "train_d_begin_mm": TRAIN_D_BEGIN_MM,
        "timesteps": timesteps,
        "seed": args.seed,
        "model": args.model,
        "planner": args.planner,
        "episodes": args.episodes,
        "eval_seeds": [EVAL_SEED_OFFSET + i for i in range(args.episodes)],
        "er_gamma": ER_GAMMA,
        "hyperparams": {k: repr(v) for k, v in load_hyperparams("rlap_mop", args.env).items()},
        "train_seconds": train_seconds,
        "eval_seconds": eval_seconds,
        "cells": cells,
    }
    with open(os.path.join(args.out, "extendibility.json"), "w") as file:
        json.dump(summary, file, indent=1)
    plot(
        cells,
        args.env,
        os.path.join(args.out, "extendibility.png"),
        f"Palpation extendibility (cf. paper Fig. 5): {source}",
    )
    elapsed = time.perf_counter() - start
    print(f"\nWrote {args.out}/extendibility.md, extendibility.json, extendibility.png ({elapsed:.0f} s)")
    return summary


if __name__ == "__main__":
    main()
