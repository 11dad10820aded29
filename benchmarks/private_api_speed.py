"""What the library's three uses of private APIs buy, each against the public way, in one process:

- ``RewardModelPolicy.set_training_mode`` setting ``module.__dict__["training"]`` on a cached module list,
  against ``nn.Module.train`` (SB3's ``set_training_mode`` and the reward model's);
- a soft update with ``torch._foreach_mul_`` / ``_foreach_add_`` (the library's until its saving was measured
  here: 0.8 % of a DDPG step; it now calls SB3's ``polyak_update``), against ``polyak_update``;
- the pymoo planner's initial populations drawn by the algorithm's sampling's ``Sampling._do`` (the array, no
  ``Population`` built), against ``Sampling.do(...).get("X")``.

    python benchmarks/private_api_speed.py [--repeats 200]

Each line gives the median time of either way, run in turn, and the saving as a share of one step of DDPG's
``learn()`` (the paper's cart-pole settings, one thread) or, for the planner, of one plan.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update

from sb3_rlap import RLAP_MOP, DDPGBaseline
from sb3_rlap.planners import pymoo_arrays, pymoo_backend


def paired_medians(first, second, repeats: int) -> tuple[float, float]:
    """The median times of two functions, run in turn (so that a busy machine slows both alike)."""
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(repeats):
        for function, record in ((first, times[0]), (second, times[1])):
            start = time.perf_counter()
            function()
            record.append(time.perf_counter() - start)
    return float(np.median(times[0])), float(np.median(times[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    th.set_num_threads(1)
    settings = dict(
        policy_kwargs=dict(net_arch=[50], optimizer_class=th.optim.RMSprop),
        learning_rate=1e-3,
        actor_learning_rate=2.5e-5,
        batch_size=64,
        learning_starts=200,
        tau=0.01,
        seed=0,
        device="cpu",
    )
    model = RLAP_MOP("MlpPolicy", "sb3_rlap/MOCartPole-v1", buffer_size=6000, **settings)
    model.learn(1000)
    ddpg = DDPGBaseline("MlpPolicy", "sb3_rlap/MOCartPole-v1", buffer_size=6000, **settings)
    ddpg.learn(1000)
    start = time.perf_counter()
    ddpg.learn(1000, reset_num_timesteps=False)
    step = (time.perf_counter() - start) / 1000
    print(f"DDPG's learn() per environment step (a gradient step each): {1e6 * step:.0f} us")

    policy = model.policy

    def cached() -> None:
        policy.set_training_mode(True)
        policy.set_training_mode(False)

    def public() -> None:
        for mode in (True, False):
            BasePolicy.set_training_mode(policy, mode)
            policy.reward_model.set_training_mode(mode)

    fast, plain = paired_medians(cached, public, args.repeats)
    # SB3 switches to eval mode to collect each step and to training mode for each train() call.
    print(
        f"set_training_mode, both modes: cached {1e6 * fast:.1f} us, nn.Module.train {1e6 * plain:.1f} us; "
        f"saving {100 * (plain - fast) / step:.1f} % of a DDPG step per step"
    )

    pairs = [(model.critic, model.critic_target), (model.actor, model.actor_target)]

    def sb3() -> None:
        for source, target in pairs:
            polyak_update(source.parameters(), target.parameters(), 0.01)

    sources = [p for source, _ in pairs for p in source.parameters()]
    targets = [p for _, target in pairs for p in target.parameters()]

    @th.no_grad()
    def foreach() -> None:
        th._foreach_mul_(targets, 1.0 - 0.01)
        th._foreach_add_(targets, sources, alpha=0.01)

    fused, loop = paired_medians(foreach, sb3, args.repeats)
    print(
        f"soft update: _foreach {1e6 * fused:.1f} us, polyak_update {1e6 * loop:.1f} us; "
        f"saving {100 * (loop - fused) / step:.1f} % of a DDPG step"
    )

    planner = pymoo_backend.PymooNSGA2Planner(
        action_dim=1,
        population_size=50,
        n_generations=20,
        planning_objectives=[0, 1],
        primary_objective=0,
        n_candidates=5,
        selection="q_then_primary",
        objective_weights=np.ones(2),
    )
    obs = th.as_tensor([[0.27, 0.0, 0.1, 0.0]], dtype=th.float32)
    rng = np.random.default_rng(0)
    repeats = max(5, args.repeats // 20)
    private = pymoo_arrays.sample

    def public_sample(
        operators: pymoo_arrays.Operators, n_samples: int, random_states: list[np.random.Generator]
    ) -> np.ndarray:
        sampling, problem = operators.sampling, operators.problem
        return np.stack([sampling.do(problem, n_samples, random_state=rs).get("X") for rs in random_states])

    def with_population() -> None:
        pymoo_arrays.sample = public_sample
        try:
            planner.plan(obs, model.planning_model, rng)
        finally:
            pymoo_arrays.sample = private

    with th.no_grad():
        arrays, populations = paired_medians(
            lambda: planner.plan(obs, model.planning_model, rng), with_population, repeats
        )
    print(
        f"pymoo NSGA-II plan: initial population by Sampling._do {1e3 * arrays:.2f} ms, by Sampling.do "
        f"{1e3 * populations:.2f} ms; saving {100 * (populations - arrays) / populations:.1f} % of a plan"
    )


if __name__ == "__main__":
    main()
