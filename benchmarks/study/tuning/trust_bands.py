"""How right the critic is, by the audit, in the windows where the rank estimate lies in each band.

    python benchmarks/v1/study/trust_bands.py NAME=FOLDER[,FOLDER...] ...

Per group of benchmark folders (RLAP runs made with the audit on), the share of audited windows whose rank estimate
in force (``critic_trust``) lies below 0.5, in [0.5, 0.8) and at 0.8 or above, and the audit's mean critic agreement
in each: where a threshold on the estimate separates critics that judge plans right from those that do not.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from trust_vs_audit import windows

BANDS = ((-np.inf, 0.5), (0.5, 0.8), (0.8, np.inf))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("groups", nargs="+", help="NAME=FOLDER[,FOLDER...]")
    args = parser.parse_args()
    labels = ["< 0.5", "[0.5, 0.8)", ">= 0.8"]
    print("| runs | windows | " + " | ".join(f"rho {label}: windows, agreement" for label in labels) + " |")
    print("|---|---|" + "---|" * len(BANDS))
    for group in args.groups:
        name, folders = group.split("=", 1)
        points = [point for folder in folders.split(",") for point in windows(folder)]
        rho = np.array([point["critic_trust"] for point in points])
        agreement = np.array([point["critic_agreement"] for point in points])
        cells = []
        for low, high in BANDS:
            inside = (rho >= low) & (rho < high)
            mean = f"{agreement[inside].mean():.2f}" if inside.any() else "—"
            cells.append(f"{100 * inside.mean():.0f} %, {mean}")
        print(f"| {name} | {len(points)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
