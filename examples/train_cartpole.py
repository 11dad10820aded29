"""Train RLAP-MOP on the multi-objective cart-pole with the paper's settings, then print ER/SR.

The run logs to TensorBoard (``tensorboard --logdir runs/tensorboard``; the run is named as ``learn()``
names it, ``RLAP_MOP_1`` for RLAP-MOP: SB3's scalars, ``rollout/failures`` and the ``rlap/*`` ones:
planned fraction, planner time, Pareto-set size, lambda, MSD and reward-model losses), shows a progress bar,
counts the training episodes that failed, saves the model, and evaluates the deterministic policy on the 20
seeded start states of the benchmark: ER is the discounted return (gamma 0.99),
SR the share of episodes that last 200 steps.

    python examples/train_cartpole.py                      # RLAP-MOP, 6000 steps, seed 0
    python examples/train_cartpole.py --algo ddpg          # the paper's DDPG baseline
    python examples/train_cartpole.py --planner torch --timesteps 20000
    python examples/train_cartpole.py --env sb3_rlap/MOCartPole-v0     # the first reconstruction
"""

from __future__ import annotations

import argparse
import os

import gymnasium as gym
import torch as th

import sb3_rlap
from sb3_rlap import TrainingFailuresCallback
from sb3_rlap.experiments.benchmark.evaluation import EVAL_SEED_OFFSET, evaluate, max_discounted_return
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.experiments.registry import algorithms

DEFAULT_ENV_ID = "sb3_rlap/MOCartPole-v1"  # calibrated to the paper's DDPG level (docs/calibration.md)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default=DEFAULT_ENV_ID, help="cart-pole version (default v1)")
    parser.add_argument("--algo", default="rlap_mop", choices=sorted(algorithms()))
    parser.add_argument("--timesteps", type=int, default=None, help="default: the paper's 6000")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--planner", default=None, help="pymoo (default) or torch")
    parser.add_argument("--out", default="runs", help="folder for the TensorBoard logs and the saved model")
    parser.add_argument("--eval-episodes", type=int, default=20)
    args = parser.parse_args()
    th.set_num_threads(1)  # the networks are tiny: threads cost more than they give

    kwargs, extra = model_kwargs(load_hyperparams(args.algo, args.env), action_dim=1)
    if args.planner is not None and args.algo != "ddpg":
        kwargs["planner"] = args.planner
    model = algorithms()[args.algo](
        extra["policy"], args.env, seed=args.seed, tensorboard_log=os.path.join(args.out, "tensorboard"), **kwargs
    )
    timesteps = args.timesteps or int(extra["n_timesteps"])
    print(f"sb3_rlap {sb3_rlap.__version__}: training {args.algo} on {args.env}, {timesteps} steps, seed {args.seed}")
    failures = TrainingFailuresCallback()
    model.learn(timesteps, callback=failures, progress_bar=True)
    path = os.path.join(args.out, f"{args.algo}_cartpole_seed{args.seed}.zip")
    model.save(path)

    envs = [gym.make(args.env) for _ in range(args.eval_episodes)]
    seeds = [EVAL_SEED_OFFSET + i for i in range(args.eval_episodes)]
    metrics = evaluate(model, envs, seeds)
    best = max_discounted_return(envs[0])
    print(f"saved {path}; TensorBoard: tensorboard --logdir {os.path.join(args.out, 'tensorboard')}")
    print(f"planned steps during training: {getattr(model, 'total_planned_steps', 0)} of {model.num_timesteps}")
    print(f"training episodes ended by a bound: {failures.failures} of {failures.episodes}")
    print(f"ER = {metrics['ER']:.1f} ({metrics['ER'] / best:.0%} of the maximum {best:.1f})")
    print(f"SR = {metrics['SR']:.2f} ({args.eval_episodes} seeded episodes, mean length {metrics['length']:.0f})")


if __name__ == "__main__":
    main()
