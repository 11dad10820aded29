"""Seeded training fingerprints: a hash of every network's parameters after a short seeded run.

Refactors that must leave training bitwise unchanged print the same lines before and after:
    python benchmarks/fingerprints.py > before.txt
    # ... change ...
    python benchmarks/fingerprints.py | diff before.txt -
The hashes also depend on the machine (the CPU kernels numpy and torch pick, e.g. with or without AVX-512) and
the library versions: compare two commits on one machine (a worktree of the old one, run beside the new).
"""

from __future__ import annotations

import argparse
import hashlib

import torch as th

import sb3_rlap
from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3, RLAP_SOP, DDPGBaseline
from sb3_rlap.experiments.benchmark.settings import parse_value

ENV = "sb3_rlap/MOCartPole-v1"
SMALL = dict(policy_kwargs=dict(net_arch=[50]), learning_starts=200, batch_size=64, buffer_size=6000)
CASES = {
    "ddpg": (DDPGBaseline, dict(actor_learning_rate=1e-4)),
    "rlap_sop_pymoo": (RLAP_SOP, dict(actor_learning_rate=1e-4, planner_kwargs=dict(n_generations=5))),
    "rlap_mop_pymoo": (RLAP_MOP, dict(actor_learning_rate=1e-4, planner_kwargs=dict(n_generations=5))),
    "rlap_mop_torch": (RLAP_MOP, dict(actor_learning_rate=1e-4, planner="torch")),
    "rlap_mop_td3": (RLAP_MOP_TD3, dict(planner="torch")),
    "rlap_mop_sac": (RLAP_MOP_SAC, dict(planner="torch")),
}


def fingerprint(model: object) -> str:
    digest = hashlib.sha256()
    for name, tensor in sorted(model.policy.state_dict().items()):  # type: ignore[attr-defined]
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().numpy().tobytes())
    return digest.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument(
        "--extra", default="", help="KEY=VALUE,... passed to every RLAP case, parsed as --set's (e.g. planning=paper)"
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    extra = {key: parse_value(value) for key, value in (item.split("=", 1) for item in args.extra.split(",") if item)}
    for name, (cls, kwargs) in CASES.items():
        more = {} if cls is DDPGBaseline else extra
        model = cls("MlpPolicy", ENV, seed=args.seed, device="cpu", **SMALL, **kwargs, **more)  # type: ignore[operator]
        model.learn(args.steps)
        planned = getattr(model, "total_planned_steps", "-")
        print(f"{name:16s} {fingerprint(model)} planned={planned} episodes={model._episode_num}", flush=True)
    print(f"sb3_rlap {sb3_rlap.__version__}")


if __name__ == "__main__":
    main()
