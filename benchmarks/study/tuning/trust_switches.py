"""How often the rank estimate would switch a run back to untrusted, at one threshold or with a lower exit one.

    python benchmarks/v1/study/trust_switches.py FOLDER ... [--enter 0.8] [--exit 0.5]

Per benchmark folder (RLAP runs made with the audit on, whose 1000-step windows record the estimate in force), read
off the recorded estimates only (a run under another rule would train, and estimate, differently): the runs that,
once trusted (an estimate at least ``--enter``), are untrusted again by a later estimate below ``--enter``, the same
where only an estimate below ``--exit`` ends the trust, and the share of windows trusted under the second rule.
"""

from __future__ import annotations

import argparse
import glob
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def trusted_windows(estimates: list[float], enter: float, exit_below: float) -> tuple[list[bool], bool]:
    """Per window, whether the critic is trusted when trust starts at ``enter`` and ends below ``exit_below``
    (a window without an estimate keeps the state), and whether it was ever untrusted again."""
    state, lost, states = False, False, []
    for value in estimates:
        if not np.isnan(value):
            if not state and value >= enter:
                state = True
            elif state and value < exit_below:
                state, lost = False, True
        states.append(state)
    return states, lost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", help="folders below benchmarks/v1/study/")
    parser.add_argument("--enter", type=float, default=0.8)
    parser.add_argument("--exit", type=float, default=0.5, dest="exit_below")
    args = parser.parse_args()
    print(f"| runs | n | untrusted again at {args.enter} | with exit below {args.exit_below} | trusted windows |")
    print("|---|---|---|---|---|")
    for folder in args.folders:
        records = []
        for path in sorted(glob.glob(os.path.join(HERE, folder, "runs", "*.json"))):
            with open(path) as file:
                records.append(json.load(file))
        one = hysteresis = 0
        shares = []
        for record in records:
            estimates = [float(w["critic_trust"]) for w in record["train_stats"]["audit_windows"]]
            one += trusted_windows(estimates, args.enter, args.enter)[1]
            states, lost = trusted_windows(estimates, args.enter, args.exit_below)
            hysteresis += lost
            shares.append(np.mean(states[1:]) if len(states) > 1 else 0.0)  # the first window has no estimate
        print(f"| {folder} | {len(records)} | {one} | {hysteresis} | {np.mean(shares):.2f} |")


if __name__ == "__main__":
    main()
