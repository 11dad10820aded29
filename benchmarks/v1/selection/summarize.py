"""Fig. 6 on cart-pole v1: RLAP-MOP's selection rules, seeds 0-9, against the default (q_then_primary, from
benchmarks/v1/cartpole_paper). Prints the table of benchmarks/v1/selection/summary.md:

    python benchmarks/v1/selection/summarize.py > benchmarks/v1/selection/summary.md
"""

from __future__ import annotations

import json
import os

from sb3_rlap.experiments.benchmark.stats import compare, mean_std

HERE = os.path.dirname(os.path.abspath(__file__))
RULES = ("q", "aggregate", "primary", "knee")


def final(path: str, seeds: range) -> dict[str, list[float]]:
    with open(path) as file:
        per_seed = json.load(file)["algorithms"]["rlap_mop"]["per_seed"]
    return {key: [per_seed[str(s)][key] for s in seeds] for key in ("ER", "SR", "failures_per_1000_steps")}


def main() -> None:
    seeds = range(10)
    default = final(os.path.join(HERE, "..", "cartpole_paper", "summary.json"), seeds)
    print("| rule (seeds 0-9) | ER | p, d vs q_then_primary | SR | failures / 1000 steps |")
    print("|---|---|---|---|---|")
    for rule in ("q_then_primary (default)", *RULES):
        values = default if rule.startswith("q_then") else final(os.path.join(HERE, rule, "summary.json"), seeds)
        er, sr, fails = (mean_std(values[key]) for key in ("ER", "SR", "failures_per_1000_steps"))
        cell = ""
        if values is not default:
            test = compare(default["ER"], values["ER"])
            cell = f"{test.p:.2g}, {test.d:.2f} ({test.mark})"
        row = f"| {rule} | {er[0]:.1f} ({er[1]:.1f}) | {cell} | {sr[0]:.2f} ({sr[1]:.2f}) "
        print(row + f"| {fails[0]:.1f} ({fails[1]:.1f}) |")


if __name__ == "__main__":
    main()
