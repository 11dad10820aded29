"""Where palpation's training episodes fail, and whether RLAP's dangerous region saw them coming.

    python benchmarks/palpation_diagnosis.py [--env sb3_rlap/Palpation-v1] [--seeds 3] [--out FILE]

Trains DDPG and RLAP-MOP (torch planner) with the package's palpation settings (10000 steps) and records, for every
training episode, how it ended (success, time limit, or the bound it crossed: F, dn or d_alpha) and whether any of
its states lay in the dangerous region (some ``|s_i| > 0.8 bound_i`` of ``state_bounds``) before it ended. The
palpation task bounds the lateral offset per coordinate (``|x|, |y| <= bound_n``) in ``state_bounds`` but ends an
episode on the radial distance ``dn = sqrt(x^2 + y^2) > bound_n``. The box ``|x|, |y| < 0.8 bound_n`` outside the
dangerous region reaches out to a radius of ``0.8 sqrt(2) bound_n = 1.13 bound_n``, beyond the failure circle: a
diagonal drift can fail on ``dn`` with both coordinates below 80 % of their bound, and the planner is never asked.
For RLAP-MOP the planned steps are summarised as in ``cartpole_diagnosis.py`` (the same spy and table).

On an env with bounded features (``Palpation-v2``: F, dn and d_alpha from the observation) the dangerous region is
the one RLAP uses, on the features, and a failure is the env's ``info["failure"]``. Both versions also count the
failures the planner saw coming: those with a planned step among the 5 steps before them (the failing one
included).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import Counter
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cartpole_diagnosis import PlannedSteps, planned_summary, print_planned_steps_and_save

from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.experiments.benchmark.runner import make_env_factory
from sb3_rlap.experiments.benchmark.settings import resolve_hyperparams
from sb3_rlap.experiments.hyperparams import model_kwargs
from sb3_rlap.experiments.registry import algorithms

ENV_ID = "sb3_rlap/Palpation-v1"
#: A failure "was seen coming" when a planned action was executed in its last SEEN_WINDOW steps.
SEEN_WINDOW = 5


class EpisodeEnds(BaseCallback):
    """Per training episode: how it ended and whether any of its states was in the dangerous region."""

    def __init__(self, danger: DangerRegion, base: Any) -> None:
        super().__init__()
        self.danger, self.base = danger, base
        self.ends: list[dict[str, Any]] = []
        self._in_danger = False
        self.failure_steps: list[int] = []

    def _on_step(self) -> bool:
        done, info = bool(self.locals["dones"][0]), self.locals["infos"][0]
        obs = info["terminal_observation"] if done else self.locals["new_obs"][0]
        # The terminal state itself counts only if the planner could have acted there: it cannot, so leave it out.
        if not done:
            self._in_danger |= bool(self.danger(obs[None])[0])
        if done:
            base = self.base
            crossed = [
                name
                for name, value, bound in (
                    ("F", info["force"], base.bound_force),
                    ("dn", info["dn"], base.bound_normal),
                    ("d_alpha", info["d_alpha"], base.bound_angle),
                )
                if value > bound
            ]
            if "failure" in info:  # v2: success (the band reached) does not excuse a later failure
                failed = bool(info["failure"])
            else:
                failed = not info.get("TimeLimit.truncated", False) and not info.get("is_success", False) and crossed
            self.ends.append({"failed": bool(failed), "crossed": "+".join(crossed), "saw_danger": self._in_danger})
            if failed:
                self.failure_steps.append(int(self.num_timesteps))
            self._in_danger = False
        return True


def diagnose(env_id: str, algo: str, seed: int, planning: str = "paper") -> dict[str, Any]:
    overrides: dict[str, Any] = {} if algo == "ddpg" else {"planner": "torch", "planning": planning}
    params = resolve_hyperparams([algo], env_id, overrides=overrides)[0][algo]
    env = make_env_factory(env_id, None)()
    base = env.unwrapped
    kwargs, _ = model_kwargs(params, action_dim=env.action_space.shape[0])  # type: ignore[index]
    fraction = float(params.get("danger_fraction", 0.8))
    features = getattr(base, "danger_features", None), getattr(base, "feature_bounds", None)
    danger = DangerRegion(base.state_bounds, fraction, len(base.state_bounds[0]), *features)  # type: ignore[attr-defined]
    model = algorithms()[algo]("MlpPolicy", env, seed=seed, device="cpu", **kwargs)
    spy = PlannedSteps(model) if algo != "ddpg" else None
    callback = EpisodeEnds(danger, base)
    model.learn(int(params["n_timesteps"]), callback=callback)
    failures = [end for end in callback.ends if end["failed"]]
    planned = planned_summary(spy, callback.failure_steps, len(danger.center)) if spy is not None else {}
    if spy is not None:
        steps = np.array([row["step"] for row in spy.rows], dtype=int)
        seen = [bool(((steps >= f - SEEN_WINDOW) & (steps < f)).any()) for f in callback.failure_steps]
        planned["failures_planned_within_5"] = int(sum(seen))
    return {
        "algo": algo,
        "seed": seed,
        "episodes": len(callback.ends),
        "failures": len(failures),
        "failed_on": dict(Counter(end["crossed"] for end in failures)),
        "failures_never_in_danger": sum(not end["saw_danger"] for end in failures),
        "dn_failures_never_in_danger": sum(not end["saw_danger"] and "dn" in end["crossed"] for end in failures),
        "planned_steps": int(getattr(model, "total_planned_steps", 0)),
        **planned,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=ENV_ID)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--planning", default="paper", help="RLAP-MOP's planning preset (default: the paper's)")
    parser.add_argument("--out", default=None, help="also write the rows as JSON here")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = [
        diagnose(args.env, algo, seed, args.planning) for algo in ("ddpg", "rlap_mop") for seed in range(args.seeds)
    ]
    print(f"{args.env}, the package's settings, 10000 training steps; failures: training episodes ended by a bound")
    print(
        "| algorithm | seed | episodes | failures | failed on | failures never in danger (of them dn) | planned | "
        f"failures with a plan in their last {SEEN_WINDOW} steps |"
    )
    print("|---|---:|---:|---:|---|---:|---:|---:|")
    for row in rows:
        on = ", ".join(f"{k}: {v}" for k, v in sorted(row["failed_on"].items()))
        print(
            f"| {row['algo']} | {row['seed']} | {row['episodes']} | {row['failures']} | {on} | "
            f"{row['failures_never_in_danger']} ({row['dn_failures_never_in_danger']}) | {row['planned_steps']} | "
            f"{row.get('failures_planned_within_5', '—')} |"
        )
    print_planned_steps_and_save(rows, args)


if __name__ == "__main__":
    main()
