"""The critic's trust estimates against the planner audit's critic agreement, one point per run and window.

    python benchmarks/v1/study/trust_vs_audit.py [--out benchmarks/v1/study/trust_vs_audit.png] FOLDER...

Each FOLDER is a benchmark folder of RLAP runs made with the audit on (``--audit-freq``): its summary's per-seed
``audit_windows`` hold, per 1000-step window, the audit's critic agreement (how often the critic ranked plan and
``pi(s)`` as their 10-step returns did) and the two estimates in force during the window (``critic_trust``:
Spearman's rho of Q against the realised return; ``critic_trust_r2``: R^2). Prints, per estimate, Spearman's
correlation with the audit's agreement over all points (the rule of CHOICE.md, phase g) and per folder, and
draws both.
"""

from __future__ import annotations

import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sb3_rlap.common.statistics import spearman

ESTIMATES = (
    ("critic_trust", "rank: Spearman's rho(Q, realised return)"),
    ("critic_trust_r2", "r2: R² of the return by Q"),
)


def windows(folder: str) -> list[dict[str, float]]:
    """Every audited window of every run in ``folder`` with both estimates finite."""
    with open(os.path.join(folder, "summary.json")) as file:
        summary = json.load(file)
    points = []
    for entry in summary["algorithms"].values():
        for record in entry["per_seed"].values():
            for window in record.get("audit_windows", []):
                values = [window.get("critic_agreement"), *(window.get(key) for key, _ in ESTIMATES)]
                if all(value is not None and np.isfinite(value) for value in values):
                    points.append(window)
    return points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "trust_vs_audit.png"))
    args = parser.parse_args()
    by_folder = {folder: windows(folder) for folder in args.folders}
    pooled = [point for points in by_folder.values() for point in points]
    agreement = np.array([point["critic_agreement"] for point in pooled])
    print(f"{len(pooled)} windows from {len(args.folders)} folders")
    print(
        "| estimate | rho with the audit's critic agreement, all windows | "
        + " | ".join(os.path.relpath(folder, os.path.dirname(args.out)) for folder in args.folders)
        + " |"
    )
    print("|---|---|" + "---|" * len(args.folders))
    for key, label in ESTIMATES:
        estimate = np.array([point[key] for point in pooled])
        cells = []
        for points in by_folder.values():
            x = np.array([point[key] for point in points])
            y = np.array([point["critic_agreement"] for point in points])
            cells.append(f"{spearman(x, y):.2f} ({len(points)})" if len(points) > 2 else "—")
        print(f"| {label} | **{spearman(estimate, agreement):.3f}** | " + " | ".join(cells) + " |")

    figure, axes = plt.subplots(1, len(ESTIMATES), figsize=(5 * len(ESTIMATES), 4), sharey=True)
    for axis, (key, label) in zip(axes, ESTIMATES):
        for folder, points in by_folder.items():
            x = [point[key] for point in points]
            y = [point["critic_agreement"] for point in points]
            axis.scatter(x, y, s=10, alpha=0.6, label=os.path.relpath(folder, os.path.dirname(args.out)))
        axis.axhline(0.5, color="grey", lw=0.5)
        axis.axvline(0.5, color="grey", lw=0.5, ls="--")
        axis.set_xlabel(label)
        if key == "critic_trust_r2":
            axis.set_xlim(-2, 1)
    axes[0].set_ylabel("audit: critic ranks plan vs π(s) right")
    axes[-1].legend(fontsize=6, loc="lower right")
    figure.tight_layout()
    figure.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
