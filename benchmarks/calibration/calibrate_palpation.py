"""Calibrate Palpation-v1's unspecified constants to the paper's DDPG level (SR ~0.17 at 10000 steps), DDPG only.

    python benchmarks/calibration/calibrate_palpation.py screen [--candidates NAME ...] [--seeds 0 1 2]
    python benchmarks/calibration/calibrate_palpation.py table
    python benchmarks/calibration/calibrate_palpation.py --version v2 screen|table   (Palpation-v2, issue 20)

With ``--version v2`` the env is ``MOPalpationV2Env`` (the paper's success: the band reached; candidates are
overrides of *its* defaults, ``V2_CANDIDATES``), the results go to ``results_palpation_v2.jsonl``, and each run
also records ``held``, the v0/v1 success (in the band on the last step).

As ``calibrate_cartpole.py`` (same training and evaluation code, imported from it): ``sb3_rlap.DDPGBaseline`` with
the ``sb3_rlap/Palpation-v0`` entry of ``sb3_rlap/hyperparams/ddpg.yml`` (both learning rates 2.5e-5, 10000 steps),
on ``MOPalpationEnv(**constants)`` scalarised with unit weights; the final deterministic policy on 20 episodes
(reset seeds 10000-10019): SR and ER (gamma 0.99). RLAP is never run. One JSON line per finished run in
``results_palpation.jsonl``; a rerun skips the finished ones.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from calibrate_cartpole import train_and_evaluate

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results_palpation.jsonl")
HP_ENTRY = "sb3_rlap/Palpation-v0"

CM_RAD = [100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 100.0]

# Every candidate tried, as overrides of v0's constructor defaults (bound_normal 5 mm, bound_angle 0.3 rad,
# dt 0.1 s, max_linear_speed 8 mm/s, max_angular_speed 0.2 rad/s, max_cable_speed 2 mm/s, position_noise 1 mm,
# angle_noise 0.05 rad). Appended to as the search went on; never edited.
CANDIDATES: dict[str, dict[str, Any]] = {
    "v0": {},
    # v0's deterministic DDPG policy fails every episode in ~5 steps: lateral/angular drift out of the bounds.
    "bn10_w0.05": {"bound_normal": 0.01, "max_angular_speed": 0.05},
    "bn10_v16_w0.05": {"bound_normal": 0.01, "max_linear_speed": 0.016, "max_angular_speed": 0.05},
    # Faster TCP = faster lateral failure. Observation units: centimetres and radians (O(1) inputs, no tanh
    # saturation), alone and with the wider lateral bound and slower rotation.
    "cmrad": {"obs_scale": CM_RAD},
    "cmrad_bn10_w0.05": {"obs_scale": CM_RAD, "bound_normal": 0.01, "max_angular_speed": 0.05},
    # Still every episode fails on dn within ~10 steps, having descended only ~4 mm: lateral drift. A slower
    # lateral TCP speed (new v1 argument max_lateral_speed; the normal axis keeps 8 mm/s).
    "lat2_w0.05": {"max_lateral_speed": 0.002, "max_angular_speed": 0.05},
    "lat2_bn10_w0.05": {"max_lateral_speed": 0.002, "bound_normal": 0.01, "max_angular_speed": 0.05},
    # Now contact at 3.8-5.5 N, then failing on dn (tip snap of a buckled, tendon-bent finger?) or force.
    # A slower cable (0.5 mm/s) limits how far the policy can bend the finger.
    "lat2_bn10_w0.05_c0.5": {
        "max_lateral_speed": 0.002,
        "bound_normal": 0.01,
        "max_angular_speed": 0.05,
        "max_cable_speed": 0.0005,
    },
    # Same trajectory: not the cable. Tilting the TCP swings the tip (5 cm finger): slower rotation, 0.02 rad/s.
    "lat2_bn10_w0.02": {"max_lateral_speed": 0.002, "bound_normal": 0.01, "max_angular_speed": 0.02},
    # Identical ends again: the final actor is saturated in x, y and z (the straight finger's tip is the TCP, so
    # rotation does not move it). Slower lateral motion (1 mm/s) so a saturated drift cannot leave dn in 50 steps.
    "lat1_bn10_w0.02": {"max_lateral_speed": 0.001, "bound_normal": 0.01, "max_angular_speed": 0.02},
    # No dn failures now, but z stays saturated: the finger presses through the band and fails on F at step 33.
    # A slower approach (5 mm/s: 25 mm in 50 steps) so that pressing on is not an immediate failure.
    "lat1_v5_bn10_w0.02": {
        "max_lateral_speed": 0.001,
        "max_linear_speed": 0.005,
        "bound_normal": 0.01,
        "max_angular_speed": 0.02,
    },
    # Ends at ~5 N, out of the band, z still saturated. The same in centimetres and radians.
    "cmrad_lat1_v5_bn10_w0.02": {
        "obs_scale": CM_RAD,
        "max_lateral_speed": 0.001,
        "max_linear_speed": 0.005,
        "bound_normal": 0.01,
        "max_angular_speed": 0.02,
    },
}


# Palpation-v2: overrides of MOPalpationV2Env's defaults (v1's constants: bound_normal 10 mm, 0.05 rad/s).
V2_CANDIDATES: dict[str, dict[str, Any]] = {
    # v1's physics under the paper's success definition (v1's lateral speed, 8 mm/s).
    "v1_constants": {"max_lateral_speed": None},
    # v1's DDPG never touches (9 of its 10 seeds end at F = 0, failing on dn): SR stays 0 under any success
    # definition. v1's search showed slower lateral TCP motion leads to contact (lat2_bn10_w0.05 ends at 3.8-5.5 N):
    # it and a lateral speed between it and v1's 8 mm/s.
    "lat2": {"max_lateral_speed": 0.002},
    "lat4": {"max_lateral_speed": 0.004},
    # lat4 never reaches the band (SR 0 on seeds 0-1), lat2 passes through it in 17 of 20 episodes (seed 0,
    # then fails on dn): between them.
    "lat3": {"max_lateral_speed": 0.003},
    # lat3 does not reach it either (seeds 0-1): half-way between lat2 and lat3.
    "lat2.5": {"max_lateral_speed": 0.0025},
    # lat2.5's SR (0.375 over 10 seeds) is above the band (0.07-0.27), lat3's 0 below it: half-way between.
    "lat2.75": {"max_lateral_speed": 0.00275},
}


def make_env(constants: dict[str, float] | None) -> Any:
    import sb3_rlap  # noqa: F401
    from sb3_rlap.common.wrappers import UnitLinearReward
    from sb3_rlap.envs.palpation import MOPalpationEnv

    return UnitLinearReward(MOPalpationEnv(**(constants or {})))


def make_env_v2(constants: dict[str, float] | None) -> Any:
    from sb3_rlap.common.wrappers import UnitLinearReward
    from sb3_rlap.envs.palpation import MOPalpationV2Env

    return UnitLinearReward(MOPalpationV2Env(**(constants or {})))


def last_step(env: Any, info: dict[str, Any]) -> dict[str, float]:
    """How each evaluation episode ended: which bound failed, and the force and distances at the end."""
    base = env.unwrapped
    return {
        "fail_force": float(info["force"] > base.bound_force),
        "fail_dn": float(info["dn"] > base.bound_normal),
        "fail_angle": float(info["d_alpha"] > base.bound_angle),
        "end_buckled": float(info["buckled"]),
        "end_force": float(info["force"]),
        "end_d_mm": 1e3 * float(info["d"]),
        **({"held": float(info["is_success_held"])} if "is_success_held" in info else {}),
    }


def load_results() -> list[dict[str, Any]]:
    if not os.path.exists(RESULTS):
        return []
    with open(RESULTS) as file:
        return [json.loads(line) for line in file if line.strip()]


def run(names: list[str], seeds: list[int], stage: str) -> None:
    th.set_num_threads(1)
    done = {json.dumps([r["constants"], r["seed"]]) for r in load_results()}
    for name in names:
        constants = dict(CANDIDATES[name])
        for seed in seeds:
            if json.dumps([constants, seed]) in done:
                continue
            start = time.perf_counter()
            make = make_env_v2 if CANDIDATES is V2_CANDIDATES else make_env
            metrics = train_and_evaluate(constants, seed, make=make, entry=HP_ENTRY, last_step=last_step)
            metrics = {k: v for k, v in metrics.items() if k not in ("failed_theta", "failed_x")}
            row = {"stage": stage, "candidate": name, "constants": constants, "seed": seed, "steps": 10000}
            row.update(metrics, wall_seconds=round(time.perf_counter() - start, 1))
            with open(RESULTS, "a") as file:
                file.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)


def describe(value: Any) -> str:
    if value is None:
        return "v1's"
    if isinstance(value, list):
        return "cm,rad" if value == CM_RAD else "(" + ",".join(f"{v:g}" for v in value) + ")"
    return f"{value:g}"


def table() -> str:
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in load_results():
        groups.setdefault(row["candidate"], []).append(row)
    v2 = CANDIDATES is V2_CANDIDATES
    lines = [
        f"| candidate | constants (changed from {'v1' if v2 else 'v0'}) | seeds | SR mean (std) | ER mean (std) | "
        f"failed / 20 | length |{' SR held |' if v2 else ''}",
        f"|---|---|---|---:|---:|---:|---:|{'---:|' if v2 else ''}",
    ]
    for name, runs in groups.items():
        sr, er = np.array([r["SR"] for r in runs]), np.array([r["ER"] for r in runs])
        sr_std, er_std = (sr.std(ddof=1), er.std(ddof=1)) if len(runs) > 1 else (0.0, 0.0)
        seeds = ",".join(str(r["seed"]) for r in sorted(runs, key=lambda r: r["seed"]))
        constants = ", ".join(f"{k}={describe(v)}" for k, v in runs[0]["constants"].items()) or "(defaults)"
        failed = np.mean([r["failed"] for r in runs])
        length = np.mean([r["mean_length"] for r in runs])
        metrics = f"{sr.mean():.3f} ({sr_std:.3f}) | {er.mean():.2f} ({er_std:.2f}) | {failed:.1f} | {length:.1f}"
        held = f" {np.mean([r['held'] for r in runs]):.3f} |" if v2 else ""
        lines.append(f"| {name} | {constants} | {seeds} | {metrics} |{held}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=["screen", "table"])
    parser.add_argument("--candidates", nargs="+", default=None)
    parser.add_argument("--seeds", nargs="+", type=int, default=None)
    parser.add_argument("--stage", default="screen", help="label of the runs in the results file (screen, confirm)")
    parser.add_argument("--version", choices=["v1", "v2"], default="v1", help="which palpation task to calibrate")
    args = parser.parse_args()
    if args.version == "v2":
        global CANDIDATES, RESULTS, HP_ENTRY
        CANDIDATES, RESULTS = V2_CANDIDATES, os.path.join(HERE, "results_palpation_v2.jsonl")
        HP_ENTRY = "sb3_rlap/Palpation-v2"
    if args.command == "screen":
        run(args.candidates or list(CANDIDATES), args.seeds or [0, 1, 2], args.stage)
    else:
        print(table())


if __name__ == "__main__":
    main()
