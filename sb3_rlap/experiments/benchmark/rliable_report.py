"""rliable's statistics for finished benchmarks, from their ``summary.json`` alone (no rerun: the per-seed
finals are there), beside the Welch verdicts they carry, and aggregated over benchmarks on ``ER / max_er``.

    python -m sb3_rlap.experiments.benchmark.rliable_report --out docs/results_rliable.md \\
        benchmarks/v1/cartpole_paper benchmarks/v1/palpation \\
        --aggregate "v1=benchmarks/v1/cartpole_paper,benchmarks/v1/palpation"
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from sb3_rlap.experiments.benchmark.report import interval_cell, mean_std_cell
from sb3_rlap.experiments.benchmark.robust_stats import (
    BOOTSTRAP_REPS,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    METRICS,
    aggregate,
    benchmark_statistics,
)
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, REFERENCE_OF


def load_summary(folder: str) -> dict[str, Any]:
    """``folder/summary.json``."""
    with open(os.path.join(folder, "summary.json")) as file:
        return json.load(file)


def title(summary: dict[str, Any]) -> str:
    """What a benchmark compared, from its settings: the env, the learning-rate and ``--set`` overrides."""
    settings = summary["settings"]
    overrides = settings.get("overrides") or {}
    parts = [settings["env_id"]]
    if overrides.get("critic_lr") is not None:
        parts.append(f"critic lr {overrides['critic_lr']:g}")
    if overrides.get("actor_lr") is not None:
        parts.append(f"actor lr {overrides['actor_lr']:g}")
    parts += list(overrides.get("set") or [])
    return ", ".join(parts)


def statistics(summary: dict[str, Any], reps: int, seed: int) -> dict[str, Any]:
    """rliable's statistics of one benchmark, recomputed from its per-seed finals."""
    finals = {algo: entry["final"] for algo, entry in summary["algorithms"].items() if entry["seeds"]}
    references = {algo: REFERENCE_OF[algo] for algo in finals if algo in REFERENCE_OF}
    return benchmark_statistics(finals, references, summary["settings"].get("max_er"), reps, seed)


def _agreement(welch: str | None, robust: str) -> str:
    return "—" if not welch else "yes" if welch == robust else "**no**"


def render_setting(folder: str, summary: dict[str, Any], robust: dict[str, Any]) -> list[str]:
    """One benchmark's section: mean (std) with the Welch marks, IQM, probability of improvement, agreement."""
    seeds = sorted({len(entry["seeds"]) for entry in summary["algorithms"].values()})
    lines = [
        f"### {title(summary)}",
        "",
        f"`{folder}`, {'/'.join(map(str, seeds))} seeds per algorithm.",
        "",
        "| algorithm | ER mean (std), Welch | IQM ER [95 % CI] | IQM SR [95 % CI] | P(MOP > it), ER | agrees (ER) "
        "| SR mean, Welch | P(MOP > it), SR | agrees (SR) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    comparisons = summary.get("comparisons", {})
    verdicts = []
    for algo, entry in summary["algorithms"].items():
        if algo not in robust["iqm"]:
            continue
        iqm = robust["iqm"][algo]
        improvement = robust["probability_of_improvement"].get(algo)
        cells = [ALGO_LABELS.get(algo, algo)]
        row: dict[str, list[str]] = {}
        for metric in METRICS:
            welch = comparisons.get(metric, {}).get(algo, {}).get("mark")
            test = improvement[metric] if improvement else None
            row[metric] = [
                mean_std_cell(entry, metric) + (f" {welch}" if welch else ""),
                f"{interval_cell(test, 'p')} {test['verdict']}" if test else "—",
                _agreement(welch, test["verdict"]) if test else "—",
            ]
            if test and welch:
                verdicts.append((algo, metric, welch, test["verdict"]))
        cells += [row["ER"][0], interval_cell(iqm["ER"]), interval_cell(iqm["SR"]), row["ER"][1], row["ER"][2]]
        cells += row["SR"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(_verdict_sentence(verdicts))
    lines.append("")
    return lines


def _verdict_sentence(verdicts: list[tuple[str, str, str, str]]) -> str:
    if not verdicts:
        return "No comparison."
    differing = [v for v in verdicts if v[2] != v[3]]
    if not differing:
        return "The probability-of-improvement verdicts agree with the Welch verdicts on every comparison."
    return (
        "The verdicts differ on "
        + "; ".join(
            f"{ALGO_LABELS.get(algo, algo)} {metric} (Welch {welch}, rliable {robust})"
            for algo, metric, welch, robust in differing
        )
        + "; they agree on the rest."
    )


def render_aggregate(
    name: str, folders: list[str], summaries: dict[str, dict[str, Any]], reps: int, seed: int
) -> list[str]:
    """The aggregate over ``folders``: IQM of ``ER / max_er`` and the mean probability of improvement."""
    scores = {}
    for folder in folders:
        summary = summaries[folder]
        max_er = summary["settings"]["max_er"]
        scores[folder] = {
            algo: np.asarray([value for value in entry["final"]["ER"] if value is not None], dtype=float) / max_er
            for algo, entry in summary["algorithms"].items()
            if entry["seeds"]
        }
    result = aggregate(scores, REFERENCE_OF, reps, seed)
    lines = [
        f"### {name}",
        "",
        "Over " + ", ".join(f"`{folder}`" for folder in folders) + " (each a stratum of the bootstrap).",
        "",
        "| algorithm | IQM of ER / max [95 % CI] | P(MOP > it) [95 % CI] |",
        "|---|---|---|",
    ]
    for algo, entry in result["iqm"].items():
        improvement = result["probability_of_improvement"].get(algo)
        cells = [ALGO_LABELS.get(algo, algo), interval_cell(entry)]
        cells.append(f"{interval_cell(improvement, 'p')} {improvement['verdict']}" if improvement else "—")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def render(
    folders: list[str],
    aggregates: dict[str, list[str]],
    command: str,
    reps: int = BOOTSTRAP_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> str:
    """The whole document."""
    summaries = {
        folder: load_summary(folder)
        for folder in dict.fromkeys([*folders, *(folder for group in aggregates.values() for folder in group)])
    }
    lines = [
        "# Results with rliable: interquartile means, probabilities of improvement",
        "",
        f"Generated by `{command}` from the committed `summary.json` files (their per-seed final ER and SR; "
        "nothing rerun). The statistics of Agarwal et al. (NeurIPS 2021) by their library, rliable: the IQM over "
        f"seeds with {CONFIDENCE:.0%} stratified-bootstrap CIs (percentile, {reps} resamples, seed {seed}), and "
        "P(MOP > it), the probability that RLAP-MOP (on the row's base) scores higher than the row's algorithm "
        "on a seed, with its CI. Its verdict is `+` when the CI lies above 0.5, `-` below, `=` when it holds "
        "0.5; the Welch marks (two-sided Welch t-test at 5 % on the means, from each `summary.json`) use the "
        "same signs. `sb3-rlap benchmark` writes the same statistics into every new report (`table.md`, "
        "`summary.json`, `rliable.png`).",
        "",
        "## Per benchmark",
        "",
    ]
    for folder in folders:
        summary = summaries[folder]
        lines += render_setting(folder, summary, statistics(summary, reps, seed))
    if aggregates:
        lines += [
            "## Over benchmarks",
            "",
            "On the normalised score ER / max_er (max_er: the task's largest discounted return, `max_er` in each "
            "`summary.json`); the IQM pools all runs of all benchmarks, P(MOP > it) is the mean over benchmarks.",
            "",
        ]
        for name, group in aggregates.items():
            lines += render_aggregate(name, group, summaries, reps, seed)
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write the document described by ``argv`` (default ``sys.argv[1:]``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="python -m sb3_rlap.experiments.benchmark.rliable_report", description=__doc__
    )
    parser.add_argument("folders", nargs="+", metavar="DIR", help="benchmark folders (with a summary.json)")
    parser.add_argument(
        "--aggregate", action="append", default=[], metavar="NAME=DIR,DIR,...", help="an aggregate over benchmarks"
    )
    parser.add_argument(
        "--reps", type=int, default=BOOTSTRAP_REPS, help=f"bootstrap resamples (default {BOOTSTRAP_REPS})"
    )
    parser.add_argument("--out", required=True, metavar="FILE", help="the Markdown file to write")
    args = parser.parse_args(argv)
    aggregates = {}
    for item in args.aggregate:
        name, sep, folders = item.partition("=")
        if not sep or not folders:
            parser.error(f"--aggregate takes NAME=DIR,DIR,..., got {item!r}")
        aggregates[name] = folders.split(",")
    command = shlex.join(["python", "-m", "sb3_rlap.experiments.benchmark.rliable_report", *argv])
    text = render(args.folders, aggregates, command, args.reps)
    with open(args.out, "w") as file:
        file.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
