"""Where an RLAP candidate loses to its base on fresh seeds, read off the runs' planner audit (a diagnosis).

    python benchmarks/v1/fresh/audit_diagnosis.py CANDIDATE_FOLDER BASE_FOLDER... [--algo rlap_mop] [--base-algo ddpg]
        [--after 3000]

CANDIDATE_FOLDER holds RLAP runs made with the audit on (``--audit-freq``), the BASE_FOLDERs the base's runs on the
same seeds. Prints the final ER of both, paired by seed (paired t-test); their mean ER curves (where the runs keep
them); per audit window, the means over runs of the trust estimate in force and the audit's figures (its critic
agreement: how often the critic ranked the plan and ``pi(s)`` as their 10-step returns did; the share of the plans
the guards accepted; the share of states where the plan did better); the audit's critic agreement pooled over the
audited states of the windows from ``--after`` steps on (a binomial test against 0.5, a coin's), and Spearman's
correlation of the estimate with it over those windows.
"""

from __future__ import annotations

import argparse
import glob
import json
import os

import numpy as np
from scipy import stats

WINDOW_KEYS = ("critic_trust", "critic_agreement", "accepted_fraction", "plan_better_fraction")


def runs(folder: str, algo: str) -> dict[int, dict]:
    """The runs of ``algo`` in ``folder``, by seed: its ``runs/`` files, or where it keeps none its summary's per-seed
    records (final scores and training statistics, no curve)."""
    found = {}
    for path in glob.glob(os.path.join(folder, "runs", f"{algo}_seed*.json")):
        with open(path) as file:
            run = json.load(file)
        found[run["config"]["seed"]] = run
    if not found:
        with open(os.path.join(folder, "summary.json")) as file:
            records = json.load(file)["algorithms"][algo]["per_seed"]
        found = {int(seed): {"final": record, "train_stats": record} for seed, record in records.items()}
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("candidate")
    parser.add_argument("base", nargs="+")
    parser.add_argument("--algo", default="rlap_mop")
    parser.add_argument("--base-algo", default="ddpg")
    parser.add_argument("--after", type=float, default=3000.0)
    args = parser.parse_args()
    candidate = runs(args.candidate, args.algo)
    base = {seed: run for folder in args.base for seed, run in runs(folder, args.base_algo).items()}
    seeds = sorted(set(candidate) & set(base))
    if not seeds:
        raise SystemExit("no seed has runs in both folders")
    ours = np.array([candidate[s]["final"]["ER"] for s in seeds])
    theirs = np.array([base[s]["final"]["ER"] for s in seeds])
    test = stats.ttest_rel(ours, theirs)
    print(f"{len(seeds)} seeds: ER {ours.mean():.1f} against the base's {theirs.mean():.1f}, paired difference")
    print(f"{(ours - theirs).mean():+.1f} (p {test.pvalue:.2g}, t {test.statistic:+.2f})")
    with_curves = all("curve" in group[s] for group in (candidate, base) for s in seeds)
    steps = [point["step"] for point in candidate[seeds[0]]["curve"]] if with_curves else []
    for name, group in (("candidate", candidate), ("base", base)) if with_curves else ():
        curve = np.mean([[point["ER"] for point in group[s]["curve"]] for s in seeds], axis=0)
        print(f"ER curve, {name:>9}: " + " ".join(f"{step:g}:{value:.1f}" for step, value in zip(steps, curve)))

    by_step: dict[float, list[list[float]]] = {}
    pooled_right = pooled_states = 0.0
    late: list[tuple[float, float]] = []
    for s in seeds:
        for window in candidate[s]["train_stats"].get("audit_windows", []):
            row = [window.get(key, np.nan) for key in WINDOW_KEYS]
            by_step.setdefault(window["step"], []).append(row)
            if window["step"] >= args.after:
                pooled_right += window["critic_agreement"] * window["n_states"]
                pooled_states += window["n_states"]
                if np.isfinite(window.get("critic_trust", np.nan)):
                    late.append((window["critic_trust"], window["critic_agreement"]))
    print("\n| window end | runs | " + " | ".join(WINDOW_KEYS) + " |")
    print("|---|---|" + "---|" * len(WINDOW_KEYS))
    for step in sorted(by_step):
        values = np.array(by_step[step], dtype=float)
        means = [f"{np.nanmean(column):.3f}" if np.isfinite(column).any() else "—" for column in values.T]
        print(f"| {step:g} | {len(values)} | " + " | ".join(means) + " |")
    if pooled_states:
        right = round(pooled_right)
        binomial = stats.binomtest(right, int(pooled_states), 0.5)
        share = right / pooled_states
        print(f"\nFrom {args.after:g} steps on: the critic right about plan against pi(s) in {share:.3f}")
        print(f"of {int(pooled_states)} audited states (binomial p {binomial.pvalue:.2g} against 0.5)")
    if len(late) > 2:
        rho = stats.spearmanr(*np.array(late).T)
        print(f"Spearman of the estimate with the agreement over those {len(late)} windows: {rho.statistic:+.3f}")
        print(f"(p {rho.pvalue:.2g})")


if __name__ == "__main__":
    main()
