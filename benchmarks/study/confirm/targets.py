"""The default's targets on the report seeds: a confirmed mode (``benchmarks/v1/confirm/{mode}/``) against the
committed runs of DDPG (or the base) and the paper's RLAP-MOP on the same seeds and settings.

    python benchmarks/v1/confirm/targets.py [--mode auto_rank] [--reuse auto_rank]
    python benchmarks/v1/confirm/targets.py --fresh benchmarks/v1/fresh --mode phase_n
    python benchmarks/v1/confirm/targets.py --fresh benchmarks/v1/fresh_500 --mode phase_r \
        --paper-controls paper_controls
    python benchmarks/v1/confirm/targets.py --trusted-seeds FOLDER

``--reuse`` names a confirmed mode whose runs stand for this mode's on the tasks it did not run (a mode that trains
those tasks bitwise as that one does, benchmarks/fingerprints.py). Prints per task the rows (mean (std)), Welch's p
of the mode against the base and the paper's RLAP-MOP, and whether the target holds (Welch at 5 %); a task whose
runs are missing is reported as not run. ``--fresh DIR`` reads every row from another set of seeds: the base and
the paper's RLAP-MOP from ``DIR/<task folder>``, the mode from ``DIR/<mode>/<task folder>`` (the task folders of
``confirm/<mode>/``). ``--paper-controls SUB`` reads the paper's runs from ``DIR/SUB/<task folder>`` instead: run
on some control seeds and on every seed where the mode trusted its critic; on the other seeds the mode trains as the
paper's, so its runs stand for the paper's there, provided every control ends exactly as the mode's run on its seed.
``--trusted-seeds FOLDER`` prints the seeds of FOLDER's runs whose critic was trusted in some audit window.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from sb3_rlap.experiments.benchmark.stats import welch

V1 = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Per task: the committed folder (below benchmarks/v1/) of the base and the paper's RLAP-MOP, the base, the RLAP
#: algorithm, the mode's folder below confirm/{mode}/ (the first of "a|b" that holds the algorithm's runs), and the
#: target's kind.
TASKS = {
    "cart-pole v1, paper lrs": ("cartpole_paper", "ddpg", "rlap_mop", "cartpole_paper", "harmless"),
    "cart-pole v1, critic lr 2.5e-5": (
        "cartpole_critic_lr_2.5e-5", "ddpg", "rlap_mop", "cartpole_critic_lr_2.5e-5", "helps ER"
    ),
    "Palpation-v1": ("palpation", "ddpg", "rlap_mop", "palpation", "helps ER"),
    "Palpation-v2": ("../v2/palpation", "ddpg", "rlap_mop", "palpation_v2", "helps SR"),
    "TD3, cart-pole v1": ("cartpole_td3_sac", "td3", "rlap_mop_td3", "cartpole_td3_sac|cartpole_td3", "base"),
    "SAC, cart-pole v1": ("cartpole_td3_sac", "sac", "rlap_mop_sac", "cartpole_td3_sac|cartpole_sac", "base"),
    "InvertedPendulum-v5": ("inverted_pendulum", "ddpg", "rlap_mop", "inverted_pendulum", "ER only"),
}  # fmt: skip
COLUMNS = ("ER", "SR", "failures_per_1000_steps", "planned_fraction")


def per_seed(folder: str, algo: str) -> dict[str, dict]:
    import json

    path = os.path.join(folder, "summary.json")
    if not os.path.exists(path):
        return {}
    with open(path) as file:
        entry = json.load(file)["algorithms"].get(algo)
    return entry["per_seed"] if entry else {}


def first_runs(root: str, folders: str, algo: str) -> dict[str, dict]:
    """The runs of ``algo`` under ``root`` in the first of ``folders`` (``"a|b"``) that holds them."""
    for folder in folders.split("|"):
        records = per_seed(os.path.join(root, folder), algo)
        if records:
            return records
    return {}


def column(records: dict[str, dict], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in records.values()], dtype=float)


def cell(values: np.ndarray) -> str:
    values = values[~np.isnan(values)]
    return "—" if not len(values) else f"{values.mean():.3g} ({values.std(ddof=1) if len(values) > 1 else 0:.2g})"


def trusted_seeds(folder: str) -> list[str]:
    """The seeds of the RLAP runs in ``folder`` whose rank estimate reached the trust threshold in some window."""
    import json

    with open(os.path.join(folder, "summary.json")) as file:
        summary = json.load(file)
    seeds = []
    for algo, entry in summary["algorithms"].items():
        threshold = float(summary["settings"]["hyperparams"][algo]["trust_threshold"])
        for seed, record in entry["per_seed"].items():
            if any((w["critic_trust"] or 0.0) >= threshold for w in record["audit_windows"]):
                seeds.append(seed)
    return seeds


def paper_from_controls(controls: dict[str, dict], mode: dict[str, dict], trusted: list[str]) -> tuple[dict, str]:
    """The paper's row: its runs on the controls and trusted seeds, the mode's on the others; or why not."""
    differ = [seed for seed in controls if seed in mode and (controls[seed]["ER"], controls[seed]["SR"]) !=
              (mode[seed]["ER"], mode[seed]["SR"]) and seed not in trusted]  # fmt: skip
    missing = [seed for seed in trusted if seed not in controls]
    if differ or missing:
        return {}, f"controls differing from the mode's runs: {differ}; trusted seeds without a paper run: {missing}"
    return {seed: controls.get(seed, record) for seed, record in mode.items()}, (
        f"the paper's runs on {len(controls)} seeds (every control equal to the mode's run), the mode's on the others"
    )


def verdict(kind: str, mode: dict, base: dict, paper: dict) -> tuple[bool, str]:
    """Whether the target of ``kind`` holds, and its figures."""

    def test(key: str, other: dict) -> tuple[float, float]:
        return welch(column(mode, key), column(other, key))

    below = lambda t, p: t < 0 and p < 0.05  # noqa: E731
    above = lambda t, p: t > 0 and p < 0.05  # noqa: E731
    er, fail = test("ER", base), test("failures_per_1000_steps", base)
    if kind == "harmless":
        sr_gap = np.nanmean(column(mode, "SR")) - np.nanmean(column(base, "SR"))
        return not below(*er) and sr_gap >= -0.05 and not above(*fail), (
            f"ER p {er[1]:.2g} (t {er[0]:+.2f}), SR - base's {sr_gap:+.3f}, failures p {fail[1]:.2g} (t {fail[0]:+.2f})"
        )
    if kind == "base":
        return not below(*er) and not above(*fail), f"ER p {er[1]:.2g} (t {er[0]:+.2f}), failures p {fail[1]:.2g}"
    if kind == "ER only":
        return not below(*er), f"ER p {er[1]:.2g} (t {er[0]:+.2f})"
    metric = kind.split()[1]
    vs_base, vs_paper = test(metric, base), test(metric, paper)
    return above(*vs_base) and not below(*vs_paper), (
        f"{metric} vs base p {vs_base[1]:.2g} (t {vs_base[0]:+.2f}), "
        f"vs paper p {vs_paper[1]:.2g} (t {vs_paper[0]:+.2f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", default="auto_rank", help="the folder under benchmarks/v1/confirm/")
    parser.add_argument("--reuse", help="the folder under benchmarks/v1/confirm/ of the tasks --mode did not run")
    parser.add_argument("--fresh", help="a folder of runs on other seeds: every row from it (see above)")
    parser.add_argument("--paper-controls", help="with --fresh: the subfolder of the paper's control runs (see above)")
    parser.add_argument("--trusted-seeds", metavar="FOLDER", help="print the seeds where FOLDER's runs trusted")
    args = parser.parse_args()
    if args.trusted_seeds:
        print(" ".join(trusted_seeds(args.trusted_seeds)))
        return
    confirm = os.path.join(V1, "confirm") if args.fresh is None else args.fresh
    lines = []
    for task, (folder, base, algo, mode_folder, kind) in TASKS.items():
        if args.fresh is None:
            base_runs, paper_runs = per_seed(os.path.join(V1, folder), base), per_seed(os.path.join(V1, folder), algo)
        else:
            base_runs, paper_runs = first_runs(args.fresh, mode_folder, base), first_runs(args.fresh, mode_folder, algo)
        rows = {
            "base": base_runs,
            "paper": paper_runs,
            args.mode: first_runs(os.path.join(confirm, args.mode), mode_folder, algo),
        }
        note = ""
        if args.paper_controls and rows[args.mode] and kind.startswith("helps"):
            controls = first_runs(os.path.join(args.fresh, args.paper_controls), mode_folder, algo)
            mode_dir = next(os.path.join(confirm, args.mode, f) for f in mode_folder.split("|")
                            if os.path.exists(os.path.join(confirm, args.mode, f, "summary.json")))  # fmt: skip
            rows["paper"], note = paper_from_controls(controls, rows[args.mode], trusted_seeds(mode_dir))
            print(f"The paper's row: {note}.")
        reused = not rows[args.mode] and args.reuse is not None
        if reused:
            rows[args.mode] = first_runs(os.path.join(confirm, args.reuse), mode_folder, algo)
        seeds = "report seeds" if args.fresh is None else f"seeds of {args.fresh}"
        print(f"\n### {task} ({seeds}{f'; the {args.mode} row is {args.reuse}' if reused else ''})\n")
        print("| row | seeds | " + " | ".join(COLUMNS) + " |")
        print("|---|---|" + "---|" * len(COLUMNS))
        for name, records in rows.items():
            print(f"| {name} | {len(records)} | " + " | ".join(cell(column(records, key)) for key in COLUMNS) + " |")
        mode = rows[args.mode]
        if not rows["base"] or len(mode) < len(rows["base"]):
            lines.append(f"{task}: not run ({len(mode)} of {len(rows['base'])} seeds)")
            continue
        if kind.startswith("helps") and len(rows["paper"]) < len(rows["base"]):
            lines.append(f"{task}: not judged (the paper's row has {len(rows['paper'])} of {len(rows['base'])} seeds)")
            continue
        holds, detail = verdict(kind, mode, rows["base"], rows["paper"])
        lines.append(f"{task}: {'holds' if holds else 'FAILS'} ({detail}; {len(mode)} seeds)")
    print("\n" + "\n".join(f"- {line}" for line in lines))


if __name__ == "__main__":
    main()
