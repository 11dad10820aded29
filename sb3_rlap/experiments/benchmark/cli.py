"""``sb3-rlap benchmark`` / ``python -m sb3_rlap.experiments.benchmark``: the paper's comparison in one command."""

from __future__ import annotations

import argparse
import datetime
import os
import shlex
import sys
from typing import Any

from sb3_rlap.experiments.benchmark.evaluation import ER_GAMMA, EVAL_SEED_OFFSET, max_discounted_return
from sb3_rlap.experiments.benchmark.report import render_table, write_report
from sb3_rlap.experiments.benchmark.runner import RunSpec, load_finished, run_all
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, ALGO_ORDER, PAPER_ALGOS, parse_set, resolve_hyperparams
from sb3_rlap.experiments.hyperparams import benchmark_algorithms
from sb3_rlap.rlap import RLAP

DESCRIPTION = """\
Train each algorithm with each seed, evaluate the deterministic policy every --eval-freq steps on
the same --eval-episodes start states (reset seeds 10000, 10001, ...), and write to --out:
summary.json, curves.csv, table.md (mean (std), Welch t-test against RLAP-MOP: + = -),
curves.png (median and inter-quartile band) and command.txt. Finished runs are kept in
OUT/runs/ and skipped on a rerun; a failing run leaves OUT/runs/{algo}_seed{seed}.error.txt
and the others go on.
"""

EPILOG = """\
hyperparameters: the package's YAML per algorithm (the paper's settings), or --hyperparams FILE:
  either per algorithm (top-level keys ddpg / rlap_sop / rlap_mop, each in the package's format;
  algorithms it does not name keep the package's file), or one entry set in the package's format
  (env id or 'default' -> keys) shared by all algorithms, each taking the keys it accepts.
  Then --set KEY=VALUE (YAML values; each key goes to every selected algorithm that accepts it,
  DDPG taking only SB3 DDPG's arguments and actor_learning_rate), then --critic-lr / --actor-lr.

examples:
  sb3-rlap benchmark --env sb3_rlap/MOCartPole-v0 --seeds 10 --out benchmarks/cartpole
  sb3-rlap benchmark --env sb3_rlap/MOCartPole-v0 --seeds 10 --critic-lr 2.5e-5 --out benchmarks/cartpole-clr
  sb3-rlap benchmark --env sb3_rlap/MOCartPole-v0 --algos rlap_mop --set reward_transform=none --out ablate/raw-r
"""


def build_parser() -> argparse.ArgumentParser:
    """The benchmark's argument parser."""
    parser = argparse.ArgumentParser(
        prog="sb3-rlap benchmark",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--env", required=True, help="Gymnasium id, e.g. sb3_rlap/MOCartPole-v0")
    parser.add_argument(
        "--algos",
        nargs="+",
        choices=ALGO_ORDER,
        default=list(PAPER_ALGOS),
        metavar="ALGO",
        help="any of " + " ".join(ALGO_ORDER) + " (default: the paper's ddpg rlap_sop rlap_mop)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=[5],
        metavar="N",
        help="one number N: seeds 0..N-1; several: those seeds (default 5)",
    )
    parser.add_argument(
        "--timesteps", type=int, metavar="N", help="training steps per run (default: the YAML's n_timesteps)"
    )
    parser.add_argument(
        "--eval-freq", type=int, metavar="N", help="environment steps between evaluations (default: timesteps/20)"
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=20, metavar="N", help="fixed start states per evaluation (default 20)"
    )
    parser.add_argument("--eval-plan", action="store_true", help="also evaluate RLAP with planning at inference")
    parser.add_argument(
        "--audit-freq",
        type=int,
        default=0,
        metavar="N",
        help="run RLAP with the counterfactual planner audit (PlannerAuditCallback), a window every N steps; "
        "its figures over the run go to each run's record (default 0: no audit)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="worker processes (default: the CPU count; 1: no workers)",
    )
    parser.add_argument("--hyperparams", metavar="FILE", help="hyperparameter YAML (see below)")
    parser.add_argument("--critic-lr", type=float, metavar="LR", help="the critic's learning rate (learning_rate)")
    parser.add_argument("--actor-lr", type=float, metavar="LR", help="the actor's learning rate (actor_learning_rate)")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a hyperparameter"
    )
    parser.add_argument(
        "--max-er",
        type=float,
        metavar="X",
        help="maximum possible ER for the 'ER / max' column (default: from the env)",
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (reused: finished runs are kept)")
    return parser


def _seeds(values: list[int]) -> list[int]:
    if len(values) == 1:
        if values[0] < 1:
            raise ValueError(f"--seeds N needs N >= 1, got {values[0]}")
        return list(range(values[0]))
    return list(dict.fromkeys(values))


def _timesteps(requested: int | None, hyperparams: dict[str, dict[str, Any]]) -> int:
    if requested is not None:
        return requested
    budgets = {algo: params.get("n_timesteps") for algo, params in hyperparams.items()}
    if None in budgets.values() or len(set(budgets.values())) != 1:
        raise ValueError(f"the hyperparameters give n_timesteps {budgets}: pass --timesteps")
    (budget,) = set(budgets.values())
    return int(budget)  # type: ignore[arg-type]  # not None: checked above


def _max_er(env_id: str, given: float | None) -> float | None:
    if given is not None:
        return given
    import gymnasium as gym

    import sb3_rlap  # noqa: F401  (registers the package's envs)

    env = gym.make(env_id)
    try:
        return max_discounted_return(env, ER_GAMMA)
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark described by ``argv`` (default ``sys.argv[1:]``).

    :return: 0 if every run finished, 1 if some failed (the report still covers the others),
        2 for invalid arguments or a ``--out`` holding runs made with other settings
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    command = shlex.join(["sb3-rlap", "benchmark", *argv])
    algos = [algo for algo in ALGO_ORDER if algo in args.algos]
    try:
        seeds = _seeds(args.seeds)
        hyperparams, sources = resolve_hyperparams(
            algos, args.env, args.hyperparams, parse_set(args.overrides), args.critic_lr, args.actor_lr
        )
        timesteps = _timesteps(args.timesteps, hyperparams)
        eval_freq = args.eval_freq or max(timesteps // 20, 1)
        if timesteps < 1 or eval_freq < 1 or args.eval_episodes < 1:
            raise ValueError("--timesteps, --eval-freq and --eval-episodes must be >= 1")
        max_er = _max_er(args.env, args.max_er)
    except (ValueError, KeyError, OSError) as exc:
        parser.print_usage(sys.stderr)
        print(f"sb3-rlap benchmark: error: {exc}", file=sys.stderr)
        return 2

    out_dir = os.path.abspath(args.out)
    specs = [
        RunSpec(
            algo,
            seed,
            args.env,
            hyperparams[algo],
            timesteps,
            eval_freq,
            args.eval_episodes,
            args.eval_plan,
            out_dir,
            args.audit_freq if issubclass(benchmark_algorithms()[algo], RLAP) else 0,  # the audit audits plans
        )
        for algo in algos
        for seed in seeds
    ]
    try:
        for spec in specs:
            load_finished(spec)  # refuse a folder of runs made with other settings before touching it
    except ValueError as exc:
        print(f"sb3-rlap benchmark: error: {exc}", file=sys.stderr)
        return 2
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "command.txt"), "w") as file:  # before the runs: a long benchmark shows its command
        file.write(command + "\n")
    outcome = run_all(specs, max(args.jobs, 1))

    import sb3_rlap

    settings = {
        "env_id": args.env,
        "algos": algos,
        "seeds": seeds,
        "timesteps": timesteps,
        "eval_freq": eval_freq,
        "eval_episodes": args.eval_episodes,
        "eval_seed_offset": EVAL_SEED_OFFSET,
        "eval_plan": args.eval_plan,
        "audit_freq": args.audit_freq,
        "er_gamma": ER_GAMMA,
        "max_er": max_er,
        "jobs": args.jobs,
        "hyperparams": hyperparams,
        "hyperparams_sources": sources,
        "overrides": {"set": args.overrides, "critic_lr": args.critic_lr, "actor_lr": args.actor_lr},
        "command": command,
        "argv": sys.argv,
        "version": sb3_rlap.__version__,
        "finished_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    summary = write_report(out_dir, outcome.records, algos, seeds, settings, outcome.errors)

    print(render_table(summary))
    ran = len(outcome.records) - len(outcome.skipped)
    print(
        f"{ran} run(s) finished, {len(outcome.skipped)} skipped (already in {out_dir}/runs), "
        f"{len(outcome.errors)} failed; report in {out_dir}"
    )
    for algo, entry in summary["algorithms"].items():
        if entry["seeds"]:
            wall = entry["mean"]["wall_seconds"]
            print(f"  {ALGO_LABELS[algo]}: {len(entry['seeds'])} run(s), {wall:.1f} s per run")
    for name, error in outcome.errors.items():
        lines = error.strip().splitlines()
        print(f"  FAILED {name}: {lines[-1] if lines else ''} (see {out_dir}/runs/{name}.error.txt)", file=sys.stderr)
    return 1 if outcome.errors else 0
