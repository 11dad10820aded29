"""The mechanism table of the planning study (issue 19) from the study's benchmark folders.

    python benchmarks/v1/study/summarize.py [--root benchmarks/v1/study] [--reference paper] [--base ddpg]
    python benchmarks/v1/study/summarize.py --rows ddpg=benchmarks/v1/cartpole_paper:ddpg \
        paper=benchmarks/v1/cartpole_paper:rlap_mop guarded=benchmarks/v1/confirm/cartpole_paper:rlap_mop

One row per folder (a variant of RLAP-MOP, or the base): final ER and SR of the deterministic policy, training
failures per 1000 steps, the planned share of training steps, the planner audit's figures over the run
(plan against the policy's own action from the same states: failure rate within 10 steps, 10-step return,
critic's Q, the share of states where the plan returned more, how often the critic ranked the two as their
returns did), and Welch's p and Cohen's d of ER against the base and against the paper's RLAP-MOP.
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from sb3_rlap.experiments.benchmark.stats import cohens_d, mean_std, welch

AUDIT = (
    ("audit_plan_failure_rate", "fail plan"),
    ("audit_policy_failure_rate", "fail π"),
    ("audit_plan_return", "R10 plan"),
    ("audit_policy_return", "R10 π"),
    ("audit_plan_q", "Q plan"),
    ("audit_policy_q", "Q π"),
    ("audit_plan_better_fraction", "plan better"),
    ("audit_critic_agreement", "critic right"),
    ("audit_gate_open_fraction", "gate open"),
)


def per_seed(folder: str, algo: str | None = None) -> dict[str, dict[str, float]]:
    """The per-seed records of ``algo`` in a benchmark folder (default: the folder's one algorithm)."""
    with open(os.path.join(folder, "summary.json")) as file:
        summary = json.load(file)
    if algo is None:
        (entry,) = summary["algorithms"].values()
    else:
        entry = summary["algorithms"][algo]
    return entry["per_seed"]


def column(records: dict[str, dict[str, float]], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in records.values()], dtype=float)


def fmt(values: np.ndarray, digits: int = 3) -> str:
    mean, std = mean_std(values)
    if np.isnan(mean):
        return "—"
    return f"{mean:.{digits}g}" if np.isnan(std) else f"{mean:.{digits}g} ({std:.2g})"


def compare(values: np.ndarray, other: np.ndarray | None) -> str:
    if other is None:
        return "—"
    _, p = welch(values, other)
    return f"{p:.2g} / {cohens_d(values, other):+.2f}"


def study_rows(root: str, reference: str, base: str) -> dict[str, dict[str, dict[str, float]]]:
    """Every folder of ``root`` with a summary, the base and the reference first."""
    folders = sorted(name for name in os.listdir(root) if os.path.exists(os.path.join(root, name, "summary.json")))
    order = [name for name in (base, reference) if name in folders] + [
        name for name in folders if name not in (base, reference)
    ]
    return {name: per_seed(os.path.join(root, name)) for name in order}


def named_rows(specs: list[str]) -> dict[str, dict[str, dict[str, float]]]:
    """``label=folder[:algo][+folder[:algo]...]`` specs, in their order (``+`` joins the seeds of several folders)."""
    rows = {}
    for spec in specs:
        label, _, joined = spec.partition("=")
        rows[label] = {}
        for where in joined.split("+"):
            folder, _, algo = where.partition(":")
            rows[label].update(per_seed(folder, algo or None))
    return rows


def table(records: dict[str, dict[str, dict[str, float]]], reference: str, base: str) -> str:
    base_er = column(records[base], "ER") if base in records else None
    ref_er = column(records[reference], "ER") if reference in records else None
    head = ["variant", "seeds", "ER", "SR", "ER, SR with planning", "failures / 1000", "planned %"]
    head += [label for _, label in AUDIT]
    head += [f"p / d vs {base}", f"p / d vs {reference}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, rec in records.items():
        er = column(rec, "ER")
        row = [name, str(len(rec)), fmt(er), fmt(column(rec, "SR"))]
        row.append(f"{fmt(column(rec, 'ER_plan'))}, {fmt(column(rec, 'SR_plan'))}")
        row.append(fmt(column(rec, "failures_per_1000_steps")))
        row.append(fmt(100 * column(rec, "planned_fraction"), 2))
        row += [fmt(column(rec, key), 2) for key, _ in AUDIT]
        row.append("—" if name == base else compare(er, base_er))
        row.append("—" if name == reference else compare(er, ref_er))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--reference", default="paper", help="the folder of the paper's RLAP-MOP")
    parser.add_argument("--base", default="ddpg", help="the folder of the base algorithm")
    parser.add_argument("--rows", nargs="+", metavar="LABEL=FOLDER[:ALGO]", help="these rows instead of --root's")
    parser.add_argument("--common-seeds", action="store_true", help="keep only the seeds every row has")
    args = parser.parse_args()
    records = named_rows(args.rows) if args.rows else study_rows(args.root, args.reference, args.base)
    if args.common_seeds:
        common = set.intersection(*(set(rec) for rec in records.values()))
        records = {name: {seed: r for seed, r in rec.items() if seed in common} for name, rec in records.items()}
    print(table(records, args.reference, args.base))


if __name__ == "__main__":
    main()
