"""The deterministic DDPG actor's actions on palpation, before and after training (the saturation check).

    python benchmarks/calibration/palpation_actions.py CANDIDATE [--seed 0]

Trains DDPG exactly as ``calibrate_palpation.py`` does (``sb3_rlap/Palpation-v0`` entry of ddpg.yml, 10000 steps)
on a candidate of that script and prints the action of the untrained actor at the first evaluation start
(reset seed 10000), then the trained actor's action and the observation every 10 steps of that episode, and how
the episode ended. Writes nothing.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import calibrate_palpation as cp
from calibrate_cartpole import hyperparams, make_baseline


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("candidate", choices=sorted(cp.CANDIDATES))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    constants, params = cp.CANDIDATES[args.candidate], hyperparams(cp.HP_ENTRY)
    model = make_baseline(params, cp.make_env(constants), args.seed)
    env = cp.make_env(constants)
    obs, _ = env.reset(seed=10000)
    print("untrained actor:", np.round(model.predict(obs, deterministic=True)[0], 2))
    model.learn(int(params["n_timesteps"]))
    obs, _ = env.reset(seed=10000)
    for t in range(env.unwrapped.max_steps):
        action, _ = model.predict(obs, deterministic=True)
        if t % 10 == 0:
            print(f"step {t}: action {np.round(action, 3)}  obs {np.round(obs, 2)}")
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    keys = ("force", "d", "dn", "d_alpha", "buckled", "is_success")
    print(f"ended after {t + 1} steps:", {key: info[key] for key in keys})


if __name__ == "__main__":
    main()
