"""RLAP-MOP on a plain Gymnasium env, Pendulum-v1, as docs/own_env.md describes; DDPG alongside for reference.

SB3's DDPG example (``Pendulum-v1``, Gaussian action noise 0.1) with RLAP-MOP swapped in: the angular velocity
(the observation's third entry, clipped by the env at +-8 rad/s) bounded for ``BoundProximityObjectives``, the
failures callback, the algorithm's own TensorBoard run name (``runs/RLAP_MOP_1``). Prints the evaluation
return (10 seeded episodes) and, for RLAP, the planned steps and the final ``rlap/*`` fits. The runs of the guide's
"A newcomer's run" section:

    python examples/own_env_pendulum.py --algo ddpg
    python examples/own_env_pendulum.py --velocity-bound 8 --primary 1
    python examples/own_env_pendulum.py --velocity-bound 6 --primary 1 --planning-objectives 1
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.noise import NormalActionNoise

from sb3_rlap import RLAP_MOP, TrainingFailuresCallback
from sb3_rlap.common.wrappers import BoundProximityObjectives

EVAL_SEED = 10_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", default="rlap_mop", choices=["rlap_mop", "ddpg"])
    parser.add_argument("--timesteps", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--velocity-bound", type=float, default=8.0, help="rad/s; planning starts at 0.8 of it")
    parser.add_argument("--primary", type=int, default=1, help="primary objective (0: the env's reward)")
    parser.add_argument("--planning-objectives", type=int, nargs="+", default=None, help="default: all")
    parser.add_argument("--out", default="runs")
    args = parser.parse_args()
    th.set_num_threads(1)  # the networks are small: threads cost more than they give

    noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))  # SB3's DDPG adds none by default
    if args.algo == "ddpg":
        model = DDPG("MlpPolicy", "Pendulum-v1", action_noise=noise, seed=args.seed, tensorboard_log=args.out)
    else:
        bound = args.velocity_bound
        # cos(theta) and sin(theta) unbounded; the objectives: [the env's reward, exp(-10 |thetadot'| / bound)]
        bounds = [[-np.inf, -np.inf, -bound], [np.inf, np.inf, bound]]
        env = BoundProximityObjectives(gym.make("Pendulum-v1"), state_bounds=bounds)
        model = RLAP_MOP(
            "MlpPolicy",
            env,
            planner="torch",
            planner_kwargs=dict(primary_objective=args.primary, planning_objectives=args.planning_objectives),
            action_noise=noise,
            seed=args.seed,
            tensorboard_log=args.out,
        )
    failures = TrainingFailuresCallback()
    model.learn(args.timesteps, callback=failures)

    eval_env = make_vec_env("Pendulum-v1", seed=EVAL_SEED)  # the same 10 start states for every run
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=10, deterministic=True)
    print(f"{args.algo}: {args.timesteps} steps, evaluation return {mean:.1f} ({std:.1f}) over 10 episodes")
    print(f"training episodes: {failures.failures} failed, {failures.truncations} cut by the time limit")
    if isinstance(model, RLAP_MOP):
        print(f"planned steps: {model.total_planned_steps} of {model.num_timesteps}")
        for key, value in sorted(model.fit_quality().items()):
            print(f"{key}: {value:.4f}")


if __name__ == "__main__":
    main()
