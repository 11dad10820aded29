"""``warm_generations=5`` against the fresh search on the tuning seeds: the paper's RLAP-MOP (torch planner) with
each planned env's search resumed for 5 generations, beside the same algorithm searching 20 generations afresh
(the study's paper rows), on the seeds both have.

    python benchmarks/v1/study/warm_rule.py

Prints per task ER, SR and the wall time per run (mean (std)), Welch's p of warm against fresh for ER and SR,
and whether neither differs significantly (at 5 %).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from auto_rule import cell, column, seeds_of

from sb3_rlap.experiments.benchmark.stats import welch

#: Per task: the fresh rows' folders and the warm-started one.
TASKS = {
    "cart-pole v1, paper lrs": (["paper"], "warm_generations_5"),
    "cart-pole v1, critic lr 2.5e-5": (["paper_clr"], "warm_generations_5_clr"),
    "Palpation-v2": (["palpation_v2/paper"], "palpation_v2/warm_generations_5"),
}
COLUMNS = ("ER", "SR", "wall_seconds", "planned_fraction")


def main() -> None:
    verdicts = []
    for task, (fresh_folders, warm_folder) in TASKS.items():
        warm = seeds_of([warm_folder])
        fresh = {seed: record for seed, record in seeds_of(fresh_folders).items() if seed in warm}
        print(f"\n### {task} (tuning seeds, {len(warm)} warm, {len(fresh)} fresh)\n")
        print("| row | " + " | ".join(COLUMNS) + " |")
        print("|---|" + "---|" * len(COLUMNS))
        for name, records in (("fresh, 20 generations", fresh), ("warm_generations=5", warm)):
            print(f"| {name} | " + " | ".join(cell(column(records, key)) for key in COLUMNS) + " |")
        if not warm:
            verdicts.append(f"{task}: warm not run")
            continue
        tests = {metric: welch(column(warm, metric), column(fresh, metric)) for metric in ("ER", "SR")}
        same = all(not p < 0.05 for _, p in tests.values())  # a NaN p (no variance) is no difference
        detail = ", ".join(f"{metric} p {p:.2g} (t {t:+.2f})" for metric, (t, p) in tests.items())
        verdicts.append(f"{task}: {'no significant change' if same else 'CHANGED'} ({detail})")
    print("\n" + "\n".join(f"- {line}" for line in verdicts))


if __name__ == "__main__":
    main()
