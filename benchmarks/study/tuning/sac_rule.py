"""Phase k's rule (CHOICE.md) on the tuning seeds: ``planning="auto"`` on the rank estimate at SAC's threshold 0.5
against SAC, with the paper's, the guarded and ``auto`` at 0.8 beside them, on the cart-pole v1.

    python benchmarks/v1/study/sac_rule.py

Prints the rows (mean (std) over the seeds each has; Welch's p against SAC) and whether the rule holds: the
candidate's training failures not significantly above SAC's and its ER not significantly below (Welch at 5 %).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from auto_rule import cell, column, seeds_of

from sb3_rlap.experiments.benchmark.stats import welch

ROWS = {
    "SAC": ["sac", "more/sac"],
    "paper": ["sac_paper", "more/sac_paper"],
    "guarded": ["sac_guarded", "more/sac_guarded"],
    "auto, rank at 0.8": ["sac_auto_rank"],
    "auto, rank at 0.5": ["sac_auto_rank_0.5"],
}
COLUMNS = ("ER", "SR", "failures_per_1000_steps", "planned_fraction", "critic_trust")
METRICS = ("failures_per_1000_steps", "ER")


def main() -> None:
    records = {name: seeds_of(folders) for name, folders in ROWS.items()}
    base = records["SAC"]
    print("\n### SAC, cart-pole v1 (tuning seeds)\n")
    print("| row | seeds | " + " | ".join(COLUMNS) + " | p failures vs SAC | p ER vs SAC |")
    print("|---|---|" + "---|" * (len(COLUMNS) + 2))
    for name, rows in records.items():
        tests = [welch(column(rows, key), column(base, key))[1] if name != "SAC" else float("nan") for key in METRICS]
        cells = " | ".join(cell(column(rows, key)) for key in COLUMNS)
        print(f"| {name} | {len(rows)} | {cells} | " + " | ".join(f"{p:.2g}" for p in tests) + " |")
    candidate = records["auto, rank at 0.5"]
    if not candidate:
        print("\n- the candidate has not run")
        return
    t_fail, p_fail = welch(column(candidate, METRICS[0]), column(base, METRICS[0]))
    t_er, p_er = welch(column(candidate, "ER"), column(base, "ER"))
    holds = not (t_fail > 0 and p_fail < 0.05) and not (t_er < 0 and p_er < 0.05)
    print(
        f"\n- SAC, cart-pole v1: {'holds' if holds else 'FAILS'} (failures p {p_fail:.2g} (t {t_fail:+.2f}), "
        f"ER p {p_er:.2g} (t {t_er:+.2f}); {len(candidate)} seeds against {len(base)})"
    )


if __name__ == "__main__":
    main()
