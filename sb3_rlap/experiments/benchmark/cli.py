"""``sb3-rlap benchmark`` / ``python -m sb3_rlap.experiments.benchmark``: the paper's comparison in one command."""

from __future__ import annotations

import argparse
import datetime
import os
import shlex
import sys
from dataclasses import dataclass
from typing import Any

from sb3_rlap.experiments.benchmark.evaluation import ER_GAMMA, EVAL_SEED_OFFSET, max_discounted_return
from sb3_rlap.experiments.benchmark.executors import EXECUTORS, ExecutorOptions, make_executor
from sb3_rlap.experiments.benchmark.report import render_table, write_report
from sb3_rlap.experiments.benchmark.robust_stats import BOOTSTRAP_REPS
from sb3_rlap.experiments.benchmark.runner import Outcome, RunSpec, StalePolicy, check_finished, provenance, run_all
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, ALGO_ORDER, PAPER_ALGOS, parse_set, resolve_hyperparams
from sb3_rlap.experiments.registry import benchmark_algorithms
from sb3_rlap.rlap import RLAP

DESCRIPTION = """\
Train each algorithm with each seed, evaluate the deterministic policy every --eval-freq steps on
the same --eval-episodes start states (reset seeds 10000, 10001, ...), and write to --out:
summary.json, curves.csv, table.md (mean (std), Welch t-test against RLAP-MOP: + = -),
curves.png (median and inter-quartile band), rliable.md and rliable.png (interquartile means
with stratified-bootstrap CIs, probability of improvement, performance profiles) and command.txt.
Finished runs are kept in OUT/runs/ and skipped on a rerun (refused if another version of the
code wrote them, unless --rerun-stale or --accept-stale); a failing run leaves
OUT/runs/{algo}_seed{seed}.error.txt and the others go on. The runs go to worker processes here,
to a Ray cluster or to SLURM (--executor; docs/scaling.md).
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
  sb3-rlap benchmark --env sb3_rlap/MOCartPole-v1 --seeds 30 --executor ray --ray-address auto --out /shared/cp
  sb3-rlap benchmark --env sb3_rlap/MOCartPole-v1 --seeds 30 --executor slurm --slurm-partition cpu \
      --slurm-time 30 --out /shared/cp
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
        help="--executor local: worker processes (default: the CPU count; 1: no workers); "
        "--executor ray without a cluster: the CPUs of the Ray started here",
    )
    group = parser.add_argument_group("executors (pip install 'sb3_rlap[distributed]' for ray and slurm)")
    group.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local: worker processes here (default); ray: one Ray task per run; slurm: one SLURM job per run "
        "(submitit); submitit-local: submitit's jobs as processes here",
    )
    group.add_argument(
        "--ray-address", metavar="ADDR", help="a running Ray cluster (default: RAY_ADDRESS, else a Ray started here)"
    )
    group.add_argument("--slurm-partition", metavar="NAME", help="SLURM partition (default: the cluster's)")
    group.add_argument(
        "--slurm-time", type=int, default=60, metavar="MIN", help="time limit per job, minutes (default 60)"
    )
    group.add_argument("--cpus-per-job", type=int, default=1, metavar="N", help="CPUs per job or Ray task (default 1)")
    group.add_argument("--mem-gb", type=float, metavar="GB", help="memory per SLURM job (default: the cluster's)")
    group.add_argument("--submitit-folder", metavar="DIR", help="submitit's job files and logs (default: OUT/submitit)")
    stale = parser.add_mutually_exclusive_group()
    stale.add_argument(
        "--rerun-stale", action="store_true", help="rerun finished runs that another version of the code wrote"
    )
    stale.add_argument(
        "--accept-stale",
        action="store_true",
        help="reuse finished runs that another version of the code wrote (listed in summary.json)",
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
    parser.add_argument(
        "--bootstrap-reps",
        type=int,
        default=BOOTSTRAP_REPS,
        metavar="N",
        help=f"resamples of rliable's stratified bootstraps (default {BOOTSTRAP_REPS}; seeded)",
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


@dataclass(frozen=True)
class _Resolved:
    """What the arguments resolve to, checked before anything runs."""

    algos: list[str]
    seeds: list[int]
    hyperparams: dict[str, dict[str, Any]]
    sources: dict[str, str]
    timesteps: int
    eval_freq: int
    max_er: float | None


def _resolve(args: argparse.Namespace) -> _Resolved:
    """The algorithms, seeds, hyperparameters and budgets ``args`` ask for (``ValueError``, ``KeyError`` or
    ``OSError`` on invalid ones)."""
    algos = [algo for algo in ALGO_ORDER if algo in args.algos]
    seeds = _seeds(args.seeds)
    hyperparams, sources = resolve_hyperparams(
        algos, args.env, args.hyperparams, parse_set(args.overrides), args.critic_lr, args.actor_lr
    )
    timesteps = _timesteps(args.timesteps, hyperparams)
    eval_freq = args.eval_freq or max(timesteps // 20, 1)
    if timesteps < 1 or eval_freq < 1 or args.eval_episodes < 1:
        raise ValueError("--timesteps, --eval-freq and --eval-episodes must be >= 1")
    return _Resolved(algos, seeds, hyperparams, sources, timesteps, eval_freq, _max_er(args.env, args.max_er))


def _specs(args: argparse.Namespace, resolved: _Resolved, out_dir: str) -> list[RunSpec]:
    """One run per algorithm and seed; the audit only for algorithms that plan."""
    specs = []
    for algo in resolved.algos:
        plans = issubclass(benchmark_algorithms()[algo], RLAP)
        for seed in resolved.seeds:
            specs.append(
                RunSpec(
                    algo,
                    seed,
                    args.env,
                    resolved.hyperparams[algo],
                    resolved.timesteps,
                    resolved.eval_freq,
                    args.eval_episodes,
                    args.eval_plan,
                    out_dir,
                    args.audit_freq if plans else 0,
                )
            )
    return specs


def _run(args: argparse.Namespace, specs: list[RunSpec], out_dir: str, stale: StalePolicy) -> Outcome:
    """The runs on ``--executor`` (an interrupted benchmark leaves the runs still going: a rerun collects what
    they write)."""
    options = ExecutorOptions(
        jobs=max(args.jobs, 1),
        ray_address=args.ray_address,
        folder=args.submitit_folder or os.path.join(out_dir, "submitit"),
        slurm_partition=args.slurm_partition,
        time_min=args.slurm_time,
        cpus_per_job=args.cpus_per_job,
        mem_gb=args.mem_gb,
    )
    executor = make_executor(args.executor, options)
    try:
        outcome = run_all(specs, executor, stale=stale)
    except BaseException:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
        raise
    if executor is not None:
        executor.shutdown()
    return outcome


def _settings(
    args: argparse.Namespace, resolved: _Resolved, command: str, outcome: Outcome, stale: StalePolicy
) -> dict[str, Any]:
    """The report's record of how it was made."""
    import sb3_rlap

    return {
        "env_id": args.env,
        "algos": resolved.algos,
        "seeds": resolved.seeds,
        "timesteps": resolved.timesteps,
        "eval_freq": resolved.eval_freq,
        "eval_episodes": args.eval_episodes,
        "eval_seed_offset": EVAL_SEED_OFFSET,
        "eval_plan": args.eval_plan,
        "audit_freq": args.audit_freq,
        "er_gamma": ER_GAMMA,
        "max_er": resolved.max_er,
        "bootstrap_reps": args.bootstrap_reps,
        "jobs": args.jobs,
        "executor": args.executor,
        "hyperparams": resolved.hyperparams,
        "hyperparams_sources": resolved.sources,
        "overrides": {"set": args.overrides, "critic_lr": args.critic_lr, "actor_lr": args.actor_lr},
        "command": command,
        "argv": sys.argv,
        "version": sb3_rlap.__version__,
        **provenance(),
        # Finished runs that other code wrote, reused on --accept-stale, and the code that wrote them.
        "accepted_stale_runs": {
            name: {key: outcome.records[name].get(key) for key in ("code", "versions")}
            for name in (outcome.stale if stale == "accept" else [])
        },
        "finished_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def _print_outcome(summary: dict[str, Any], outcome: Outcome, out_dir: str) -> None:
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


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark described by ``argv`` (default ``sys.argv[1:]``).

    :return: 0 if every run finished, 1 if some failed (the report still covers the others),
        2 for invalid arguments or a ``--out`` holding runs made with other settings
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        resolved = _resolve(args)
    except (ValueError, KeyError, OSError) as exc:
        parser.print_usage(sys.stderr)
        print(f"sb3-rlap benchmark: error: {exc}", file=sys.stderr)
        return 2
    out_dir = os.path.abspath(args.out)
    specs = _specs(args, resolved, out_dir)
    stale: StalePolicy = "rerun" if args.rerun_stale else "accept" if args.accept_stale else "refuse"
    try:
        # Refuse a folder of runs made with other settings or (unless told) by other code before touching it.
        check_finished(specs, stale)
    except ValueError as exc:
        print(f"sb3-rlap benchmark: error: {exc}", file=sys.stderr)
        return 2
    os.makedirs(out_dir, exist_ok=True)
    command = shlex.join(["sb3-rlap", "benchmark", *argv])
    with open(os.path.join(out_dir, "command.txt"), "w") as file:  # before the runs: a long benchmark shows its command
        file.write(command + "\n")
    outcome = _run(args, specs, out_dir, stale)
    summary = write_report(
        out_dir,
        outcome.records,
        resolved.algos,
        resolved.seeds,
        _settings(args, resolved, command, outcome, stale),
        outcome.errors,
    )
    _print_outcome(summary, outcome, out_dir)
    return 1 if outcome.errors else 0
