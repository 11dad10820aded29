"""The benchmark's outputs, built from whatever runs finished.

``summary.json`` (per algorithm: per-seed final metrics and wall seconds, the settings, the
command, the version, the t-tests, rliable's statistics), ``curves.csv`` (one row per evaluation),
``table.md`` (the paper's Tables 1-2 form, then rliable's IQMs and probabilities of improvement),
``curves.png`` (the paper's Figs. 2 and 4: median and inter-quartile band over seeds, ER and SR
panels), ``rliable.png`` (IQMs with their CIs and the performance profile) and ``command.txt``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sb3_rlap.experiments.benchmark.evaluation import BASE_METRICS, PLAN_SUFFIX
from sb3_rlap.experiments.benchmark.robust_stats import BOOTSTRAP_REPS, NORMALISED, benchmark_statistics
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, ALGO_ORDER, REFERENCE_ALGO, REFERENCE_OF
from sb3_rlap.experiments.benchmark.stats import ALPHA, compare, mean_std
from sb3_rlap.experiments.registry import REGISTRY

TESTED_METRICS = ("ER", "SR")
# Palpation-v2's second success rate: in the force band on the last step (v0/v1's definition), where an env has it.
HELD = "SR_held"
# Training-time safety (the paper's motivation): episodes ended by a bound, per 1000 training steps.
FAILURES = "failures_per_1000_steps"
LOWER_IS_BETTER = {FAILURES}
TIMING_KEYS = ("wall_seconds", "train_seconds", "eval_seconds")


def _clean(value: Any) -> Any:
    """NaN and infinities -> ``None`` (strict JSON), recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {key: _clean(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(item) for item in value]
    return value


def _float(value: Any) -> float:
    return math.nan if value is None else float(value)


def _metric_keys(records: Iterable[dict[str, Any]]) -> list[str]:
    """Every metric an evaluation row has, in a stable order: base, objectives, then the planned ones."""
    keys: list[str] = []
    for record in records:
        for row in record["curve"]:
            keys.extend(key for key in row if key != "step" and key not in keys)

    def order(key: str) -> tuple[int, int, str]:
        base = key.removesuffix(PLAN_SUFFIX)
        rank = BASE_METRICS.index(base) if base in BASE_METRICS else len(BASE_METRICS)
        return int(key.endswith(PLAN_SUFFIX)), rank, base

    return sorted(keys, key=order)


def build_summary(
    records: dict[str, dict[str, Any]],
    algos: list[str],
    seeds: list[int],
    settings: dict[str, Any],
    errors: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The content of ``summary.json``.

    :param records: run records by run name (``{algo}_seed{seed}``), the finished ones
    :param algos: the selected algorithms
    :param seeds: the selected seeds
    :param settings: the benchmark's settings (``env_id``, ``hyperparams`` per algorithm, ``max_er``, ...)
    :param errors: tracebacks of the failed runs by run name
    """
    errors = errors or {}
    all_records = list(records.values())
    metrics = _metric_keys(all_records)
    summary: dict[str, Any] = {"settings": settings, "algorithms": {}, "failed": []}
    max_er = settings.get("max_er")
    for algo in algos:
        finished = [seed for seed in seeds if f"{algo}_seed{seed}" in records]
        per_seed = {}
        for seed in finished:
            record = records[f"{algo}_seed{seed}"]
            row = {key: record["final"].get(key) for key in metrics}
            if max_er:
                row["ER_fraction"] = _float(row["ER"]) / max_er
            row.update({key: record[key] for key in TIMING_KEYS})
            row.update(record.get("train_stats", {}))
            per_seed[str(seed)] = row
        columns = [*metrics, *(["ER_fraction"] if max_er else []), *TIMING_KEYS, FAILURES, "training_failures"]
        final = {key: [_float(per_seed[str(seed)].get(key)) for seed in finished] for key in columns}
        stats = {key: mean_std(values) for key, values in final.items()}
        summary["algorithms"][algo] = {
            "label": ALGO_LABELS.get(algo, algo),
            "hyperparams": settings.get("hyperparams", {}).get(algo),
            "seeds": finished,
            "failed_seeds": [seed for seed in seeds if f"{algo}_seed{seed}" in errors],
            "per_seed": per_seed,
            "final": final,
            "mean": {key: value[0] for key, value in stats.items()},
            "std": {key: value[1] for key, value in stats.items()},
        }
    for name, error in errors.items():
        lines = error.strip().splitlines()
        last = lines[-1] if lines else ""
        summary["failed"].append({"run": name, "error": last, "traceback": f"runs/{name}.error.txt"})
    comparisons: dict[str, Any] = {"reference": REFERENCE_ALGO, "alpha": ALPHA}
    for metric in (*TESTED_METRICS, *([HELD] if HELD in metrics else []), FAILURES):
        comparisons[metric] = {}
        for algo, entry in summary["algorithms"].items():
            reference = summary["algorithms"].get(REFERENCE_OF.get(algo, ""))
            if reference is None or not reference["seeds"] or not entry["seeds"]:
                continue
            result = compare(
                reference["final"][metric], entry["final"][metric], higher_is_better=metric not in LOWER_IS_BETTER
            )
            comparisons[metric][algo] = {
                "t": result.t,
                "p": result.p,
                "d": result.d,
                "mark": result.mark,
                "vs": REFERENCE_OF[algo],
            }
    summary["comparisons"] = comparisons
    summary["rliable"] = benchmark_statistics(
        {algo: entry["final"] for algo, entry in summary["algorithms"].items()},
        {algo: REFERENCE_OF[algo] for algo in summary["algorithms"] if algo in REFERENCE_OF},
        max_er,
        reps=settings.get("bootstrap_reps", BOOTSTRAP_REPS),
    )
    return _clean(summary)


def _fmt(value: Any, spec: str = ".3g") -> str:
    value = _float(value)
    return "—" if math.isnan(value) else format(value, spec)


def mean_std_cell(entry: dict[str, Any], key: str) -> str:
    if math.isnan(_float(entry["mean"].get(key))):
        return "—"
    std = _float(entry["std"].get(key))
    return _fmt(entry["mean"][key]) + ("" if math.isnan(std) else f" ({_fmt(std)})")


def _seed_text(seeds: list[int]) -> str:
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return f"seed{'s' if len(seeds) != 1 else ''} {', '.join(map(str, seeds))}"


def render_table(summary: dict[str, Any]) -> str:
    """``table.md``: mean (std) over seeds per algorithm, marks and p-values against RLAP-MOP."""
    settings = summary["settings"]
    max_er = settings.get("max_er")
    eval_plan = bool(settings.get("eval_plan"))
    comparisons = summary.get("comparisons", {})
    reference = ALGO_LABELS.get(comparisons.get("reference", REFERENCE_ALGO), REFERENCE_ALGO)
    alpha = comparisons.get("alpha", ALPHA)
    first_seed = settings.get("eval_seed_offset", 10_000)
    lines = [
        f"# Benchmark: {settings.get('env_id')}",
        "",
        f"{settings.get('timesteps')} training steps, {_seed_text(settings.get('seeds', []))}; metrics of the final "
        f"deterministic policy on {settings.get('eval_episodes')} fixed start states (reset seeds {first_seed}-"
        f"{first_seed + settings.get('eval_episodes', 1) - 1}), mean (std) over seeds. ER: discounted return "
        f"(gamma = {settings.get('er_gamma', 0.99)})"
        + (f", maximum possible {max_er:.1f}" if max_er else "")
        + "; SR: success rate.",
        f"Welch t-test (two-sided, {alpha:.0%}) of {reference} against each algorithm (of RLAP-MOP on TD3 / SAC "
        f"against TD3 / SAC): `+` the RLAP-MOP significantly better, `=` no significant difference, `-` "
        "significantly worse.",
        "",
    ]
    held = HELD in comparisons
    header = ["algorithm", "runs", "ER", "p (ER)", "d (ER)", *(["ER / max"] if max_er else []), "SR", "p (SR)"]
    if held:
        header += ["SR held", "p (SR held)"]
    if eval_plan:
        header += ["ER (plan)", "SR (plan)", *(["SR held (plan)"] if held else [])]
    header += ["failures / 1000 steps", "p (failures)", "failures in training"]
    header.append("wall s / run")
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join("---:" if name in ("runs", "wall s / run") else "---" for name in header) + "|")
    for algo, entry in summary["algorithms"].items():
        cells = [entry["label"], str(len(entry["seeds"]))]
        if not entry["seeds"]:
            lines.append("| " + " | ".join(cells + ["—"] * (len(header) - 2)) + " |")
            continue
        for metric in (*TESTED_METRICS, *([HELD] if held else [])):
            test = comparisons.get(metric, {}).get(algo)
            mark = f" {test['mark']}" if test and test["mark"] else ""
            cells += [mean_std_cell(entry, metric) + mark, _fmt(test["p"], ".2g") if test else "—"]
            if metric == "ER":
                cells.append(_fmt(test.get("d"), ".2f") if test else "—")
                if max_er:
                    cells.append(mean_std_cell(entry, "ER_fraction"))
        if eval_plan:
            cells += [mean_std_cell(entry, f"ER{PLAN_SUFFIX}"), mean_std_cell(entry, f"SR{PLAN_SUFFIX}")]
            cells += [mean_std_cell(entry, f"{HELD}{PLAN_SUFFIX}")] if held else []
        test = comparisons.get(FAILURES, {}).get(algo)
        mark = f" {test['mark']}" if test and test["mark"] else ""
        cells += [
            mean_std_cell(entry, FAILURES) + mark,
            _fmt(test["p"], ".2g") if test else "—",
            mean_std_cell(entry, "training_failures"),
        ]
        cells.append(_fmt(entry["mean"].get("wall_seconds")))
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "d (ER): Cohen's d of the RLAP-MOP over the row's algorithm. Failures: training episodes ended by a bound "
        "(terminated, not a success), per 1000 training steps and in total; for them `+` means the RLAP-MOP "
        "failed significantly less.",
    ]
    if held:
        lines += ["", "SR held: v0/v1's stricter success, in the force band on the last step (SR: reached in time)."]
    if eval_plan:
        lines += ["", "ER (plan), SR (plan): the same policy acting with RLAP's planner in the dangerous region."]
    if summary.get("failed"):
        lines += ["", "Failed runs (not in the table):"]
        lines += [f"- {item['run']}: {item['error']} (`{item['traceback']}`)" for item in summary["failed"]]
    lines += render_rliable_table(summary)
    lines += ["", f"sb3_rlap {settings.get('version')}; command: `{settings.get('command')}`", ""]
    return "\n".join(lines)


def interval_cell(entry: dict[str, Any] | None, key: str = "iqm") -> str:
    if not entry:
        return "—"
    return f"{_fmt(entry[key])} [{_fmt(entry['ci'][0])}, {_fmt(entry['ci'][1])}]"


def render_rliable_table(summary: dict[str, Any]) -> list[str]:
    """The lines of ``table.md``'s second table: rliable's IQMs and probabilities of improvement."""
    robust = summary.get("rliable")
    if not robust or not robust["iqm"]:
        return []
    bootstrap = robust["bootstrap"]
    normalised = any(NORMALISED in entry for entry in robust["iqm"].values())
    header = ["algorithm", "IQM ER [95 % CI]", *(["IQM ER / max"] if normalised else []), "IQM SR [95 % CI]"]
    header += ["P(RLAP-MOP > it), ER", "P(RLAP-MOP > it), SR"]
    lines = [
        "",
        "## rliable: interquartile means and probabilities of improvement",
        "",
        f"IQM over seeds with {bootstrap['confidence']:.0%} stratified-bootstrap CIs (percentile, "
        f"{bootstrap['reps']} resamples, seed {bootstrap['seed']}); P(RLAP-MOP > it): the probability that "
        "RLAP-MOP (on the row's base) scores higher than the row's algorithm on a seed, with its CI: "
        "`+` the CI above 0.5, `=` it holds 0.5, `-` below. Performance profile in `rliable.png`.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
    ]
    for algo, entry in robust["iqm"].items():
        cells = [ALGO_LABELS.get(algo, algo), interval_cell(entry["ER"])]
        if normalised:
            cells.append(interval_cell(entry.get(NORMALISED)))
        cells.append(interval_cell(entry["SR"]))
        improvement = robust["probability_of_improvement"].get(algo)
        for metric in ("ER", "SR"):
            test = improvement[metric] if improvement else None
            cells.append(f"{interval_cell(test, 'p')} {test['verdict']}" if test else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_curves_csv(path: str, records: dict[str, dict[str, Any]]) -> None:
    """``curves.csv``: algorithm, seed, step, ER, SR, return, length, per-objective returns (and the planned ones)."""
    ordered = sorted(records.values(), key=lambda r: (_algo_rank(r["config"]["algo"]), r["config"]["seed"]))
    columns = ["algorithm", "seed", "step", *_metric_keys(ordered)]
    with open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, columns, restval="")
        writer.writeheader()
        for record in ordered:
            for row in record["curve"]:
                writer.writerow({"algorithm": record["config"]["algo"], "seed": record["config"]["seed"], **row})


def _algo_rank(algo: str) -> int:
    return ALGO_ORDER.index(algo) if algo in ALGO_ORDER else len(ALGO_ORDER)


def _band(records: list[dict[str, Any]], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Steps and the median, first and third quartiles over seeds of ``key`` at each step."""
    by_step: dict[int, list[float]] = {}
    for record in records:
        for row in record["curve"]:
            value = _float(row.get(key))
            if not math.isnan(value):
                by_step.setdefault(int(row["step"]), []).append(value)
    steps = np.array(sorted(by_step))
    if steps.size == 0:
        return steps, steps, steps, steps
    q1, median, q3 = (np.array([np.percentile(by_step[s], q) for s in steps]) for q in (25, 50, 75))
    return steps, median, q1, q3


def plot_curves(path: str, records: dict[str, dict[str, Any]], algos: list[str], max_er: float | None = None) -> None:
    """``curves.png``: median (squares) and inter-quartile band over seeds, per algorithm, ER and SR panels.

    Planned evaluations (``--eval-plan``) are drawn dashed.
    """
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for ax, metric, title in zip(axes, TESTED_METRICS, ("episode return (ER)", "success rate (SR)"), strict=True):
        for algo in algos:
            runs = [r for r in records.values() if r["config"]["algo"] == algo]
            for suffix, style in (("", "-"), (PLAN_SUFFIX, "--")):
                steps, median, q1, q3 = _band(runs, metric + suffix)
                if steps.size == 0:
                    continue
                label = ALGO_LABELS.get(algo, algo) + (" + planning" if suffix else "") + f" ({len(runs)} runs)"
                color = _color(algo)
                ax.plot(steps, median, style, marker="s", markersize=3.5, color=color, label=label)
                ax.fill_between(steps, q1, q3, color=color, alpha=0.2 if not suffix else 0.1, linewidth=0)
        if metric == "ER" and max_er:
            ax.axhline(max_er, color="grey", linestyle=":", linewidth=1, label=f"maximum ({max_er:.1f})")
        if metric == "SR":
            ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("training steps")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize="small", loc="best")
    fig.suptitle("median and inter-quartile range over seeds", fontsize="medium")
    fig.savefig(path, dpi=120)


def _color(algo: str) -> str | None:
    return REGISTRY[algo].color if algo in REGISTRY else None


def plot_rliable(path: str, summary: dict[str, Any]) -> None:
    """``rliable.png``: the IQM of the (normalised) ER and of the SR with their CIs per algorithm, and the
    performance profile (the fraction of runs whose score exceeds each threshold, with its CI band)."""
    robust = summary["rliable"]
    fig = Figure(figsize=(13, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    algos = list(robust["iqm"])
    score = robust["profile_score"]
    er_key = NORMALISED if score != "ER" else "ER"
    for ax, metric, title in ((axes[0], er_key, f"IQM of {score}"), (axes[1], "SR", "IQM of SR")):
        for row, algo in enumerate(algos):
            entry = robust["iqm"][algo][metric]
            low, high = entry["ci"]
            ax.barh(row, high - low, left=low, height=0.6, color=_color(algo), alpha=0.6)
            ax.plot([entry["iqm"]] * 2, [row - 0.3, row + 0.3], color="black", linewidth=1.5)
        ax.set_yticks(range(len(algos)), [ALGO_LABELS.get(algo, algo) for algo in algos])
        ax.set_ylim(max(len(algos), 1) - 0.5, -0.5)  # the first algorithm on top
        if metric != "ER":  # scores in [0, 1]
            ax.set_xlim(-0.02, 1.02)
        ax.set_title(f"{title} (95 % CI)")
        ax.grid(axis="x", alpha=0.3)
    profile = robust["performance_profile"]
    for algo, entry in profile["profiles"].items():
        axes[2].plot(profile["taus"], entry["fraction"], color=_color(algo), label=ALGO_LABELS.get(algo, algo))
        axes[2].fill_between(profile["taus"], *entry["ci"], color=_color(algo), alpha=0.15, linewidth=0)
    axes[2].set_xlabel(f"threshold τ on {score}")
    axes[2].set_ylabel(f"fraction of runs with {score} > τ")
    axes[2].set_title("performance profile")
    axes[2].set_ylim(-0.02, 1.02)
    axes[2].grid(alpha=0.3)
    if algos:
        axes[2].legend(fontsize="small", loc="best")
    fig.suptitle("rliable: final deterministic policy, stratified bootstrap over seeds", fontsize="medium")
    fig.savefig(path, dpi=120)


def write_report(
    out_dir: str,
    records: dict[str, dict[str, Any]],
    algos: list[str],
    seeds: list[int],
    settings: dict[str, Any],
    errors: dict[str, str] | None = None,
) -> dict[str, Any]:
    """Write all six files into ``out_dir`` and return the summary.

    :param records: the finished runs' records by run name
    :param settings: as for :func:`build_summary`; ``command`` goes to ``command.txt``
    """
    os.makedirs(out_dir, exist_ok=True)
    summary = build_summary(records, algos, seeds, settings, errors)
    with open(os.path.join(out_dir, "summary.json"), "w") as file:
        json.dump(summary, file, indent=1, allow_nan=False, default=str)
    write_curves_csv(os.path.join(out_dir, "curves.csv"), records)
    with open(os.path.join(out_dir, "table.md"), "w") as file:
        file.write(render_table(summary))
    plot_curves(os.path.join(out_dir, "curves.png"), records, algos, settings.get("max_er"))
    plot_rliable(os.path.join(out_dir, "rliable.png"), summary)
    with open(os.path.join(out_dir, "command.txt"), "w") as file:
        file.write(settings.get("command", "") + "\n")
    return summary
