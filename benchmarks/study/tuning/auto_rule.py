"""The rules of phases h, i and l-s (CHOICE.md) on the tuning seeds: ``planning="auto"`` against the base
(DDPG, TD3 or SAC) and the paper's RLAP, with the guarded RLAP beside them, on each task of the study.

    python benchmarks/v1/study/auto_rule.py [--auto auto_rank] [--sac-auto FOLDER] [--fill palpation_v2/auto_rank]
        [--more2 | --more3]

``--fill`` names folders whose runs stand for the candidate's of the same task (the same parent folder) on the seeds
the candidate did not run: those of an earlier candidate that trains them bitwise as this one does.

Prints one table per task (mean (std) over the seeds each row has, Welch's p against the base and against the
paper's RLAP) and, per rule, whether it holds. A task whose ``auto`` folder is missing is reported as not run.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from sb3_rlap.experiments.benchmark.stats import welch

HERE = os.path.dirname(os.path.abspath(__file__))
#: Per task: its rows (each the folders whose seeds it joins), the metric its rule is about and the rule's kind:
#: "harmless" (rule 1), "helps" (rules 2-3) or "base" (phase l's TD3 and SAC).
TASKS = {
    "cart-pole v1, paper lrs": (
        {
            "base": ["ddpg", "more/ddpg"],
            "paper": ["paper", "more/paper"],
            "guarded": ["accept_q_imitation_q", "more/accept_q_imitation_q"],
            "auto": ["auto"],
        },
        "ER",
        "harmless",
    ),
    "cart-pole v1, critic lr 2.5e-5": (
        {
            "base": ["ddpg_clr", "more/ddpg_clr"],
            "paper": ["paper_clr", "more/paper_clr"],
            "guarded": ["accept_q_imitation_q_clr", "more/accept_q_imitation_q_clr"],
            "auto": ["auto_clr"],
        },
        "ER",
        "helps",
    ),
    "Palpation-v1": (
        {
            "base": ["palpation_v1/ddpg", "palpation_v1/more/ddpg"],
            "paper": ["palpation_v1/paper", "palpation_v1/more/paper"],
            "guarded": ["palpation_v1/guarded"],
            "auto": ["palpation_v1/auto"],
        },
        "ER",
        "helps",
    ),
    "Palpation-v2": (
        {
            "base": ["palpation_v2/ddpg"],
            "paper": ["palpation_v2/paper"],
            "guarded": ["palpation_v2/guarded"],
            "auto": ["palpation_v2/auto"],
        },
        "SR",
        "helps",
    ),
    "SAC, cart-pole v1": (
        {
            "base": ["sac", "more/sac"],
            "paper": ["sac_paper", "more/sac_paper"],
            "guarded": ["sac_guarded", "more/sac_guarded"],
            "auto": ["sac_auto"],
        },
        "ER",
        "base",
    ),
    "TD3, cart-pole v1": (
        {"base": ["td3"], "paper": ["td3_paper"], "guarded": ["td3_guarded"], "auto": ["td3_auto"]},
        "ER",
        "base",
    ),
}
COLUMNS = ("ER", "SR", "failures_per_1000_steps", "critic_trust", "critic_trust_r2")


def seeds_of(folders: list[str]) -> dict[str, dict]:
    import json

    records: dict[str, dict] = {}
    for folder in folders:
        path = os.path.join(HERE, folder, "summary.json")
        if os.path.exists(path):
            with open(path) as file:
                (entry,) = json.load(file)["algorithms"].values()
            records.update(entry["per_seed"])
    return records


def column(records: dict[str, dict], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in records.values()], dtype=float)


def cell(values: np.ndarray) -> str:
    values = values[~np.isnan(values)]
    return "—" if not len(values) else f"{values.mean():.3g} ({values.std(ddof=1) if len(values) > 1 else 0:.2g})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--auto", default="auto", help="the candidate's folder name (auto_rank: phase i)")
    parser.add_argument("--sac-auto", help="the candidate's SAC folder, where it is not sac_{--auto}")
    parser.add_argument("--fill", nargs="*", default=[], help="folders standing for the candidate's missing seeds")
    parser.add_argument("--more2", action="store_true", help="the cart-pole's DDPG and paper rows with more2/ seeds")
    parser.add_argument("--more3", action="store_true", help="as --more2, with the more3/ seeds as well")
    args = parser.parse_args()
    verdicts = []
    for task, (rows, metric, kind) in TASKS.items():
        auto = [folder.replace("auto", args.auto, 1) for folder in rows["auto"]]
        if task.startswith("SAC") and args.sac_auto:
            auto = [args.sac_auto]
        # The candidate's own runs come last and replace a filled seed's.
        auto = [fill for fill in args.fill if os.path.dirname(fill) == os.path.dirname(auto[0])] + auto
        folders_of = {**rows, "auto": auto}
        # Phase q: seeds 120-139 beside the base and the paper; phase s: 140-179 as well.
        extra = ["more2/"] if args.more2 else ["more2/", "more3/"] if args.more3 else []
        if task.startswith("cart-pole"):
            for name in ("base", "paper"):
                folders_of[name] = rows[name] + [more + rows[name][0] for more in extra]
        records = {name: seeds_of(folders) for name, folders in folders_of.items()}
        print(f"\n### {task} (tuning seeds)\n")
        print("| row | seeds | " + " | ".join(COLUMNS) + f" | p {metric} vs base | p {metric} vs paper |")
        print("|---|---|" + "---|" * (len(COLUMNS) + 2))
        for name, rec in records.items():
            if not rec:
                print(f"| {name} | 0 | " + " | ".join("—" for _ in COLUMNS) + " | — | — |")
                continue
            p_base = welch(column(rec, metric), column(records["base"], metric))[1] if name != "base" else np.nan
            p_paper = welch(column(rec, metric), column(records["paper"], metric))[1] if name != "paper" else np.nan
            cells = " | ".join(cell(column(rec, key)) for key in COLUMNS)
            print(f"| {name} | {len(rec)} | {cells} | {p_base:.2g} | {p_paper:.2g} |")
        auto, base, paper = records["auto"], records["base"], records["paper"]
        if not auto:
            verdicts.append(f"{task}: auto not run")
            continue
        t_base, p_base = welch(column(auto, metric), column(base, metric))
        t_paper, p_paper = welch(column(auto, metric), column(paper, metric))
        if kind in ("harmless", "base"):
            t_fail, p_fail = welch(column(auto, "failures_per_1000_steps"), column(base, "failures_per_1000_steps"))
            sr_gap = np.nanmean(column(auto, "SR")) - np.nanmean(column(base, "SR")) if kind == "harmless" else 0.0
            holds = not (t_base < 0 and p_base < 0.05) and sr_gap >= -0.05 and not (t_fail > 0 and p_fail < 0.05)
            detail = f"ER p {p_base:.2g} (t {t_base:+.2f}), failures p {p_fail:.2g} (t {t_fail:+.2f})"
            if kind == "harmless":
                detail += f", SR - the base's {sr_gap:+.3f}"
        else:
            holds = t_base > 0 and p_base < 0.05 and not (t_paper < 0 and p_paper < 0.05)
            detail = f"{metric} vs base p {p_base:.2g} (t {t_base:+.2f}), vs paper p {p_paper:.2g} (t {t_paper:+.2f})"
        verdicts.append(f"{task}: {'holds' if holds else 'FAILS'} ({detail}; {len(auto)} seeds)")
    print("\n" + "\n".join(f"- {line}" for line in verdicts))


if __name__ == "__main__":
    main()
