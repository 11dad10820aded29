"""Soak test: a long RLAP-MOP run with several envs, memory sampled as it goes (issue: long runs).

    python benchmarks/soak.py                       # 100 000 steps, 4 envs, sample every 10 000
    python benchmarks/soak.py --steps 20000 --planner pymoo

Prints the resident memory (RSS) after every ``--sample-every`` steps and the growth from the
first sample to the last, plus every distinct warning raised during the run and how often. A
bounded run has a flat memory series (the replay buffer is preallocated and full by the first
sample, the planned-pairs buffer
is a ring of ``H`` pairs, the ``rlap/*`` statistics are reset at every log dump) and no warning
repeated per step.
"""

from __future__ import annotations

import argparse
import collections
import os
import time
import warnings

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.planners import PLANNER_NAMES

ENV_ID = "sb3_rlap/MOCartPole-v0"


def rss_mib() -> float:
    """Current resident set size of this process, from /proc (Linux)."""
    with open("/proc/self/statm") as file:
        pages = int(file.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class MemorySampler(BaseCallback):
    """Record (steps, RSS MiB, planned steps, lambda) every ``every`` environment steps."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self.samples: list[tuple[int, float, int, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every < self.training_env.num_envs:
            row = (self.num_timesteps, rss_mib(), self.model.total_planned_steps, self.model.current_msd_coef)
            self.samples.append(row)
            print(f"{row[0]:>8d} steps  RSS {row[1]:8.1f} MiB  planned {row[2]:>7d}  lambda {row[3]:.3g}", flush=True)
        return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--sample-every", type=int, default=10_000)
    parser.add_argument("--planner", default="torch", choices=PLANNER_NAMES)
    # numpy's zero-filled buffers become resident as they are written: a buffer larger than the first
    # sample would show as growth while it fills, so the default fills it before the first sample.
    parser.add_argument("--buffer-size", type=int, default=10_000)
    args = parser.parse_args()
    th.set_num_threads(1)

    kwargs, _ = model_kwargs(load_hyperparams("rlap_mop", ENV_ID), action_dim=1)
    kwargs.update(buffer_size=args.buffer_size, planner=args.planner)
    env = make_vec_env(ENV_ID, n_envs=args.n_envs, seed=0)
    model = RLAP_MOP("MlpPolicy", env, seed=0, **kwargs)
    # The logs go through SB3's logger as in any run (dumped every episode), without files.
    model.set_logger(configure(None, []))
    sampler = MemorySampler(args.sample_every)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.learn(args.steps, callback=sampler, log_interval=1)
    wall = time.perf_counter() - start

    first, last = sampler.samples[0][1], sampler.samples[-1][1]
    print(f"\n{args.steps} steps, {args.n_envs} envs, planner {args.planner}: {wall:.0f} s")
    print(f"RSS {first:.1f} -> {last:.1f} MiB ({last - first:+.1f} MiB from the first sample to the last)")
    print(f"planned pairs kept: {len(model.planned_pairs)} (capacity {model.planned_pairs.capacity})")
    counts = collections.Counter(f"{w.category.__name__}: {str(w.message)[:100]}" for w in caught)
    print(f"warnings: {sum(counts.values())} in all, {len(counts)} distinct")
    for message, count in counts.most_common():
        print(f"  {count:>6d} x {message}")


if __name__ == "__main__":
    main()
