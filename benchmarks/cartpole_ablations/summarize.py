"""Summarise the RLAP-MOP ablations in one table: ``python benchmarks/cartpole_ablations/summarize.py``.

Reads every ``benchmarks/cartpole_ablations/[<prefix>/]<variant>/summary.json`` written by
``run.sh`` and compares each variant's final ER and SR with the same prefix's ``default`` (and with
the DDPG baseline of the matching regime) by the benchmark's own two-sided Welch t-test. Writes
``benchmarks/cartpole_ablations/summary.md``.
"""

from __future__ import annotations

import json
import os

from sb3_rlap.experiments.benchmark.stats import compare, mean_std

HERE = os.path.dirname(os.path.abspath(__file__))
BENCHMARKS = os.path.dirname(HERE)
# The DDPG baseline of each regime, from the main benchmark runs.
DDPG = {"": "cartpole_paper", "actor_lr_1e-4": "cartpole_actor_lr_1e-4"}
REGIMES = {"": "paper settings (actor lr 2.5e-5, critic lr 1e-3)", "actor_lr_1e-4": "actor lr 1e-4, critic lr 1e-3"}


def final(summary_path: str, algo: str) -> tuple[list[float], list[float]]:
    with open(summary_path) as file:
        results = json.load(file)["algorithms"][algo]["final"]
    return results["ER"], results["SR"]


def cell(values: list[float]) -> str:
    mean, std = mean_std(values)
    return f"{mean:.1f} ({std:.1f})" if abs(mean) >= 1 else f"{mean:.2f} ({std:.2f})"


def main() -> None:
    lines = ["# RLAP-MOP ablations on the cart-pole", ""]
    lines.append(
        "Each row changes one setting of RLAP-MOP (torch planner backend) from the default; final deterministic "
        "policy after 6000 steps, 20 fixed start states. p: two-sided Welch t-test of the final ER against the "
        "regime's RLAP-MOP default and against its DDPG baseline (`+` the variant is significantly better, `-` "
        "worse, `=` no significant difference at 5%)."
    )
    for prefix, regime in REGIMES.items():
        folder = os.path.join(HERE, prefix)
        if not os.path.isdir(os.path.join(folder, "default")):
            continue
        ddpg_er, ddpg_sr = final(os.path.join(BENCHMARKS, DDPG[prefix], "summary.json"), "ddpg")
        default_er, _ = final(os.path.join(folder, "default", "summary.json"), "rlap_mop")
        lines += ["", f"## {regime}", "", f"DDPG baseline: ER {cell(ddpg_er)}, SR {cell(ddpg_sr)} (10 seeds).", ""]
        lines += ["| variant | seeds | ER | SR | vs default: p | vs DDPG: p |", "|---|---:|---|---|---|---|"]
        variants = sorted(
            name for name in os.listdir(folder) if os.path.isfile(os.path.join(folder, name, "summary.json"))
        )
        for name in sorted(variants, key=lambda n: (n != "default", n)):
            er, sr = final(os.path.join(folder, name, "summary.json"), "rlap_mop")
            vs_default = compare(er, default_er) if name != "default" else None
            vs_ddpg = compare(er, ddpg_er)
            default_cell = f"{vs_default.mark} {vs_default.p:.2g}" if vs_default else "—"
            lines.append(
                f"| {name} | {len(er)} | {cell(er)} | {cell(sr)} | {default_cell} | {vs_ddpg.mark} {vs_ddpg.p:.2g} |"
            )
    text = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, "summary.md"), "w") as file:
        file.write(text)
    print(text)


if __name__ == "__main__":
    main()
