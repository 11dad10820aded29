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
from stable_baselines3.common.noise import NormalActionNoise

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import calibrate_palpation as cp
from calibrate_cartpole import hyperparams


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("candidate", choices=sorted(cp.CANDIDATES))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    from sb3_rlap import DDPGBaseline

    constants, params = cp.CANDIDATES[args.candidate], hyperparams(cp.HP_ENTRY)
    model = DDPGBaseline(
        params["policy"],
        cp.make_env(constants),
        policy_kwargs=eval(params["policy_kwargs"], {"th": th, "dict": dict}),
        learning_rate=float(params["learning_rate"]),
        actor_learning_rate=float(params["actor_learning_rate"]),
        gamma=float(params["gamma"]),
        buffer_size=int(params["buffer_size"]),
        batch_size=int(params["batch_size"]),
        learning_starts=int(params["learning_starts"]),
        tau=float(params["tau"]),
        action_noise=NormalActionNoise(np.zeros(7), float(params["noise_std"]) * np.ones(7)),
        seed=args.seed,
        device="cpu",
    )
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
