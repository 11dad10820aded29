"""The README's and docs/results.md's tables, from the committed runs (nothing is rerun).

    python benchmarks/tables.py            # both tables, in Markdown
    python benchmarks/tables.py --check    # exit 1 if a folder it reads is missing

Every cell is the mean (std) over the runs of one algorithm in one or more ``summary.json`` files (their
``per_seed`` records), and every mark compares that cell with the base algorithm's (DDPG, TD3 or SAC) on the
same seeds: a two-sided Welch t-test at 5 %, ``+`` significantly better (a higher ER or SR, fewer training
failures), ``−`` significantly worse, ``=`` no significant difference. benchmarks/README.md says which folder
and command each row comes from.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass

import numpy as np
from scipy import stats

HERE = os.path.dirname(os.path.abspath(__file__))

#: Where higher is better (ER, SR) and where lower is (training failures per 1000 steps).
METRICS = {"ER": ("ER", 1), "SR": ("SR", 1), "failures": ("failures_per_1000_steps", -1)}


@dataclass(frozen=True)
class Runs:
    """One algorithm's runs, pooled over folders (relative to benchmarks/)."""

    algo: str
    folders: tuple[str, ...]

    def per_seed(self, metric: str) -> dict[int, float]:
        key = METRICS[metric][0]
        values: dict[int, float] = {}
        for folder in self.folders:
            with open(os.path.join(HERE, folder, "summary.json")) as file:
                summary = json.load(file)
            for seed, record in summary["algorithms"][self.algo]["per_seed"].items():
                if record.get(key) is not None:
                    values[int(seed)] = float(record[key])
        return values


def runs(algo: str, *folders: str) -> Runs:
    return Runs(algo, folders)


def number(x: float) -> str:
    """Three significant figures, as the benchmark's own tables print them."""
    if x == 0:
        return "0"
    digits = max(0, 2 - math.floor(math.log10(abs(x))))
    return f"{x:.{digits}f}" if abs(x) < 1000 else f"{x:.0f}"


def cell(candidate: Runs | None, base: Runs, metric: str, std: bool = True) -> str:
    """``mean (std) mark`` of the candidate, marked against the base on the candidate's seeds."""
    if candidate is None:
        return "—"
    values = candidate.per_seed(metric)
    seeds = sorted(values)
    x = np.array([values[s] for s in seeds])
    text = number(float(x.mean())) + (f" ({number(float(x.std(ddof=1)))})" if std and len(x) > 1 else "")
    if candidate is base:
        return text
    reference = base.per_seed(metric)
    y = np.array([reference[s] for s in seeds if s in reference])
    if len(y) < 2 or (np.all(x == x[0]) and np.all(y == y[0])):
        return text + " ="
    p = stats.ttest_ind(x, y, equal_var=False).pvalue
    sign = METRICS[metric][1] * (x.mean() - y.mean())
    mark = "=" if not p < 0.05 else ("+" if sign > 0 else "−")
    return f"{text} {mark}"


V1 = "v1/cartpole_paper"
CLR = "v1/cartpole_critic_lr_2.5e-5"
PALP1 = "v1/palpation"
PALP2 = "v2/palpation"
IP = "v1/inverted_pendulum"
TD3SAC = "v1/cartpole_td3_sac"
C = "study/confirm/"
T = "study/tuning/"

#: README: the paper's algorithms and the guarded mode on the seeds every benchmark ran (0-29, 0-19, 0-9).
README_ROWS = [
    (
        "cart-pole v1, paper settings (30): ER",
        "ER",
        runs("ddpg", V1),
        runs("rlap_sop", V1),
        runs("rlap_mop", V1),
        runs("rlap_mop", C + "cartpole_paper"),
        "91.6 / 105 / 115",
    ),
    (
        "cart-pole v1, paper settings (30): SR",
        "SR",
        runs("ddpg", V1),
        runs("rlap_sop", V1),
        runs("rlap_mop", V1),
        runs("rlap_mop", C + "cartpole_paper"),
        "0.98 / 0.90 / 1.00",
    ),
    (
        "cart-pole v1, paper settings (30): failures",
        "failures",
        runs("ddpg", V1),
        runs("rlap_sop", V1),
        runs("rlap_mop", V1),
        runs("rlap_mop", C + "cartpole_paper"),
        "—",
    ),
    (
        "cart-pole v1, critic lr 2.5e-5 (30): ER",
        "ER",
        runs("ddpg", CLR),
        runs("rlap_sop", CLR),
        runs("rlap_mop", CLR),
        runs("rlap_mop", C + "cartpole_critic_lr_2.5e-5"),
        "0.45 / 51.9 / 66.6",
    ),
    (
        "Palpation-v1 (20): ER",
        "ER",
        runs("ddpg", PALP1),
        runs("rlap_sop", PALP1),
        runs("rlap_mop", PALP1),
        runs("rlap_mop", C + "palpation"),
        "3.37 / 3.22 / 9.96",
    ),
    (
        "Palpation-v2 (20): SR",
        "SR",
        runs("ddpg", PALP2),
        runs("rlap_sop", PALP2),
        runs("rlap_mop", PALP2),
        runs("rlap_mop", C + "palpation_v2"),
        "0.17 / 0.13 / 0.73",
    ),
    (
        "InvertedPendulum-v5 (30): ER",
        "ER",
        runs("ddpg", IP),
        None,
        runs("rlap_mop", IP),
        runs("rlap_mop", C + "inverted_pendulum"),
        "—",
    ),
    (
        "on TD3, cart-pole v1 (10): ER",
        "ER",
        runs("td3", TD3SAC),
        None,
        runs("rlap_mop_td3", TD3SAC),
        runs("rlap_mop_td3", C + "cartpole_td3_sac"),
        "—",
    ),
    (
        "on TD3, cart-pole v1 (10): failures",
        "failures",
        runs("td3", TD3SAC),
        None,
        runs("rlap_mop_td3", TD3SAC),
        runs("rlap_mop_td3", C + "cartpole_td3_sac"),
        "—",
    ),
    (
        "on SAC, cart-pole v1 (10): ER",
        "ER",
        runs("sac", TD3SAC),
        None,
        runs("rlap_mop_sac", TD3SAC),
        runs("rlap_mop_sac", C + "cartpole_td3_sac"),
        "—",
    ),
    (
        "on SAC, cart-pole v1 (10): failures",
        "failures",
        runs("sac", TD3SAC),
        None,
        runs("rlap_mop_sac", TD3SAC),
        runs("rlap_mop_sac", C + "cartpole_td3_sac"),
        "—",
    ),
]

DDPG_TUNING = ("ddpg", T + "ddpg", T + "more/ddpg", T + "more2/ddpg", T + "more3/ddpg")
DDPG_TUNING_CLR = ("ddpg", T + "ddpg_clr", T + "more/ddpg_clr", T + "more2/ddpg_clr", T + "more3/ddpg_clr")
F3, F4, F5 = "study/fresh_300/", "study/fresh_400/", "study/fresh_500/"

#: docs/results.md: every planning mode by regime, on every set of seeds it ran on (base, paper, guarded, auto).
MODE_ROWS = [
    (
        "cart-pole v1, paper settings: ER",
        "0-29",
        "ER",
        runs("ddpg", V1),
        runs("rlap_mop", V1),
        runs("rlap_mop", C + "cartpole_paper"),
        None,
    ),
    (
        "",
        "300-329",
        "ER",
        runs("ddpg", F3 + "cartpole_paper"),
        runs("rlap_mop", F3 + "cartpole_paper"),
        runs("rlap_mop", F3 + "guarded/cartpole_paper"),
        None,
    ),
    (
        "",
        "400-429",
        "ER",
        runs("ddpg", F4 + "cartpole_paper"),
        runs("rlap_mop", F4 + "paper/cartpole_paper"),
        None,
        runs("rlap_mop", F4 + "phase_r/cartpole_paper"),
    ),
    (
        "",
        "100-179 ¹",
        "ER",
        runs(*DDPG_TUNING),
        runs("rlap_mop", T + "paper", T + "more/paper"),
        runs("rlap_mop", T + "accept_q_imitation_q", T + "more/accept_q_imitation_q"),
        runs("rlap_mop", T + "auto_rank_exit"),
    ),
    (
        "cart-pole v1, critic lr 2.5e-5: ER",
        "0-29",
        "ER",
        runs("ddpg", CLR),
        runs("rlap_mop", CLR),
        runs("rlap_mop", C + "cartpole_critic_lr_2.5e-5"),
        None,
    ),
    (
        "",
        "500-599",
        "ER",
        runs("ddpg", F5 + "cartpole_critic_lr_2.5e-5"),
        None,
        None,
        runs("rlap_mop", F5 + "phase_r/cartpole_critic_lr_2.5e-5"),
    ),
    (
        "",
        "100-179 ¹",
        "ER",
        runs(*DDPG_TUNING_CLR),
        runs("rlap_mop", T + "paper_clr", T + "more/paper_clr", T + "more2/paper_clr", T + "more3/paper_clr"),
        runs("rlap_mop", T + "accept_q_imitation_q_clr", T + "more/accept_q_imitation_q_clr"),
        runs("rlap_mop", T + "auto_rank_exit_clr"),
    ),
    (
        "Palpation-v1: ER",
        "0-19",
        "ER",
        runs("ddpg", PALP1),
        runs("rlap_mop", PALP1),
        runs("rlap_mop", C + "palpation"),
        None,
    ),
    (
        "",
        "100-119 ¹",
        "ER",
        runs("ddpg", T + "palpation_v1/ddpg", T + "palpation_v1/more/ddpg"),
        runs("rlap_mop", T + "palpation_v1/paper", T + "palpation_v1/more/paper"),
        runs("rlap_mop", T + "palpation_v1/guarded"),
        runs("rlap_mop", T + "palpation_v1/auto_rank_exit"),
    ),
    (
        "Palpation-v2: SR",
        "0-19",
        "SR",
        runs("ddpg", PALP2),
        runs("rlap_mop", PALP2),
        runs("rlap_mop", C + "palpation_v2"),
        None,
    ),
    (
        "InvertedPendulum-v5: ER",
        "0-29",
        "ER",
        runs("ddpg", IP),
        runs("rlap_mop", IP),
        runs("rlap_mop", C + "inverted_pendulum"),
        None,
    ),
    (
        "on TD3, cart-pole v1: failures",
        "0-9",
        "failures",
        runs("td3", TD3SAC),
        runs("rlap_mop_td3", TD3SAC),
        runs("rlap_mop_td3", C + "cartpole_td3_sac"),
        None,
    ),
    (
        "",
        "100-109 ¹",
        "failures",
        runs("td3", T + "td3"),
        runs("rlap_mop_td3", T + "td3_paper"),
        runs("rlap_mop_td3", T + "td3_guarded"),
        runs("rlap_mop_td3", T + "td3_auto_rank_exit"),
    ),
    (
        "on TD3, cart-pole v1: ER",
        "0-9",
        "ER",
        runs("td3", TD3SAC),
        runs("rlap_mop_td3", TD3SAC),
        runs("rlap_mop_td3", C + "cartpole_td3_sac"),
        None,
    ),
    (
        "",
        "100-109 ¹",
        "ER",
        runs("td3", T + "td3"),
        runs("rlap_mop_td3", T + "td3_paper"),
        runs("rlap_mop_td3", T + "td3_guarded"),
        runs("rlap_mop_td3", T + "td3_auto_rank_exit"),
    ),
    (
        "on SAC, cart-pole v1: failures",
        "0-9",
        "failures",
        runs("sac", TD3SAC),
        runs("rlap_mop_sac", TD3SAC),
        runs("rlap_mop_sac", C + "cartpole_td3_sac"),
        runs("rlap_mop_sac", C + "auto_start_guarded/cartpole_sac"),
    ),
    (
        "",
        "300-309",
        "failures",
        runs("sac", F3 + "cartpole_sac"),
        runs("rlap_mop_sac", F3 + "cartpole_sac"),
        None,
        runs("rlap_mop_sac", F3 + "phase_n/cartpole_sac"),
    ),
    (
        "",
        "100-119 ¹",
        "failures",
        runs("sac", T + "sac", T + "more/sac"),
        runs("rlap_mop_sac", T + "sac_paper", T + "more/sac_paper"),
        runs("rlap_mop_sac", T + "sac_guarded", T + "more/sac_guarded"),
        runs("rlap_mop_sac", T + "sac_auto_start_guarded_0.5"),
    ),
    (
        "on SAC, cart-pole v1: ER",
        "0-9",
        "ER",
        runs("sac", TD3SAC),
        runs("rlap_mop_sac", TD3SAC),
        runs("rlap_mop_sac", C + "cartpole_td3_sac"),
        runs("rlap_mop_sac", C + "auto_start_guarded/cartpole_sac"),
    ),
]


def readme_table() -> list[str]:
    lines = [
        "| task (seeds): measure | DDPG (or the base) | RLAP-SOP | RLAP-MOP | RLAP-MOP, `guarded` "
        "| paper: DDPG / SOP / MOP |",
        "|---|---|---|---|---|---|",
    ]
    for label, metric, base, sop, mop, guarded, paper in README_ROWS:
        std = metric != "SR"
        cells = [cell(algo, base, metric, std) for algo in (base, sop, mop, guarded)]
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {paper} |")
    return lines


def modes_table() -> list[str]:
    lines = [
        "| regime: measure | seeds | base | `paper` | `guarded` | `auto` |",
        "|---|---|---|---|---|---|",
    ]
    for label, seeds, metric, base, paper, guarded, auto in MODE_ROWS:
        cells = [cell(algo, base, metric, std=False) for algo in (base, paper, guarded, auto)]
        lines.append(f"| {label} | {seeds} | " + " | ".join(cells) + " |")
    return lines


def folders() -> set[str]:
    used = set()
    for row in README_ROWS + MODE_ROWS:
        for item in row:
            if isinstance(item, Runs):
                used.update(item.folders)
    return used


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only check that every folder read exists")
    args = parser.parse_args()
    missing = sorted(f for f in folders() if not os.path.exists(os.path.join(HERE, f, "summary.json")))
    if missing or args.check:
        print("\n".join(f"missing: benchmarks/{f}" for f in missing) or "every folder is there")
        return 1 if missing else 0
    print("README.md:\n")
    print("\n".join(readme_table()))
    print("\ndocs/results.md, the planning modes by regime:\n")
    print("\n".join(modes_table()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
