"""Planner speed: pymoo vs the torch backend (and EvoX as a peer), per plan and end to end.

Prints, from one run on one machine:

1. milliseconds per plan of NSGA-II (population 50, 20 generations) for batches of 1, 4 and 16
   dangerous cart-pole states, pymoo planning them one after another and torch in one batched
   search, with the speed-ups per state; EvoX 1.x's torch ``NSGA2`` at batch 1 on the same problem
   (skipped when ``evox`` is not installed: it is not a dependency); the CUDA batch-256 figure
   when CUDA is available;
2. the torch backend's tensor operations per generation (kernels and views, the reward model's
   own excluded);
3. the end-to-end wall time of RLAP-MOP training on ``sb3_rlap/MOCartPole-v0`` with each backend
   divided by the DDPG baseline's (``RLAP_MOP(..., planning=False, msd_coef=0.0)``: the same
   networks, no planner, no MSD term), same steps, settings and seed.

The problem is the one RLAP plans on: a reward model with RLAP's default architecture (one hidden
layer of 50 units) fitted to the log rewards of random cart-pole transitions, at states of the
dangerous region, with a critic of the same shape for the final selection. Everything runs on one
thread (``torch.set_num_threads(1)``); times are wall-clock medians of interleaved repeats.

Usage::

    python benchmarks/planner_speed.py [--steps 3000] [--skip-e2e] [--repeats 7]
"""

from __future__ import annotations

import argparse
import collections
import functools
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from torch.utils._python_dispatch import TorchDispatchMode

from sb3_rlap.envs.cartpole import MOCartPoleEnv, random_transitions
from sb3_rlap.planners import PlanningModel, make_mop_planner

POPULATION, GENERATIONS = 50, 20
BATCHES = (1, 4, 16)
CARTPOLE = "sb3_rlap/MOCartPole-v0"
VIEW_OPS = {"alias", "as_strided", "expand", "permute", "reshape", "select", "slice", "split", "squeeze", "t"}
VIEW_OPS |= {"transpose", "unbind", "unsqueeze", "view", "_unsafe_view", "split_with_sizes", "detach"}


def cartpole_problem(n_states: int = 256, seed: int = 0, device: str = "cpu") -> tuple[PlanningModel, th.Tensor]:
    """A fitted cart-pole reward model (5 -> 50 -> 2, log rewards) and dangerous states to plan at,
    on ``device``."""
    env = MOCartPoleEnv()
    states, actions, rewards = random_transitions(3000, seed=seed)
    obs = th.as_tensor(states, dtype=th.float32)
    inputs = th.cat([obs, th.as_tensor(actions)], dim=1)
    targets = th.log(th.as_tensor(rewards).clamp_min(1e-8))
    th.manual_seed(seed)
    reward_net = th.nn.Sequential(th.nn.Linear(5, 50), th.nn.ReLU(), th.nn.Linear(50, 2))
    critic = th.nn.Sequential(th.nn.Linear(5, 50), th.nn.ReLU(), th.nn.Linear(50, 1))
    optimizer = th.optim.Adam(reward_net.parameters(), lr=1e-2)
    for _ in range(300):
        loss = ((reward_net(inputs) - targets) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    reward_net, critic = reward_net.to(device), critic.to(device)

    def predict_rewards(o: th.Tensor, a: th.Tensor) -> th.Tensor:
        with th.no_grad():
            return reward_net(th.cat([o, a], dim=1))

    def q_value(o: th.Tensor, a: th.Tensor) -> th.Tensor:
        with th.no_grad():
            return critic(th.cat([o, a], dim=1)).squeeze(-1)

    dangerous = obs[(obs[:, 0].abs() > 0.8 * env.bound_theta) | (obs[:, 2].abs() > 0.8 * env.bound_x)]
    return PlanningModel(predict_rewards, th.exp, q_value), dangerous[:n_states].to(device)


def planner(backend: str, n_generations: int = GENERATIONS):
    return make_mop_planner(
        backend,
        action_dim=1,
        population_size=POPULATION,
        n_generations=n_generations,
        planning_objectives=[0, 1],
        primary_objective=0,
        n_candidates=5,
        selection="q_then_primary",
        objective_weights=np.ones(2),
    )


def timings(runs: dict[str, Callable[[], object]], repeats: dict[str, int]) -> dict[str, dict[str, float]]:
    """Milliseconds per call of each run, interleaved so that changes in the machine's load hit all
    runs alike: median and best process CPU time (on one thread, the work done, whoever else takes
    the CPU meanwhile) and median wall-clock time."""
    for run in runs.values():
        run()  # warm-up
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    wall: dict[str, list[float]] = {name: [] for name in runs}
    for i in range(max(repeats.values())):
        for name, run in runs.items():
            if i < repeats[name]:
                start_cpu, start_wall = time.process_time(), time.perf_counter()
                run()
                cpu[name].append((time.process_time() - start_cpu) * 1e3)
                wall[name].append((time.perf_counter() - start_wall) * 1e3)
    return {
        name: {"cpu": statistics.median(cpu[name]), "best": min(cpu[name]), "wall": statistics.median(wall[name])}
        for name in runs
    }


def evox_plan(model: PlanningModel, obs: th.Tensor) -> Callable[[], object] | None:
    """One EvoX NSGA2 search (initial population + 19 generations) at one state, or None."""
    try:
        from evox.algorithms import NSGA2
        from evox.core import Problem
        from evox.workflows import StdWorkflow
    except ImportError:
        return None

    class ActionProblem(Problem):
        def evaluate(self, pop: th.Tensor) -> th.Tensor:
            return -model.predict_rewards(obs.expand(len(pop), -1), pop)

    def run() -> object:
        algorithm = NSGA2(pop_size=POPULATION, n_objs=2, lb=-th.ones(1), ub=th.ones(1))
        workflow = StdWorkflow(algorithm, ActionProblem())
        workflow.init_step()
        for _ in range(GENERATIONS - 1):
            workflow.step()
        return algorithm.pop

    return run


class _OpCounter(TorchDispatchMode):
    def __init__(self) -> None:
        super().__init__()
        self.counts: collections.Counter[str] = collections.Counter()
        self.paused = False

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if not self.paused:
            self.counts[func.overloadpacket.__name__] += 1
        return func(*args, **(kwargs or {}))


def ops_per_generation(model: PlanningModel, obs: th.Tensor) -> tuple[int, int, collections.Counter[str]]:
    """Tensor operations of one torch NSGA-II generation (difference of 4- and 3-generation
    searches), the reward model's excluded: (kernels, views, kernels by name)."""
    counter = _OpCounter()

    def predict(o: th.Tensor, a: th.Tensor) -> th.Tensor:
        counter.paused = True
        try:
            return model.predict_rewards(o, a)
        finally:
            counter.paused = False

    quiet = PlanningModel(predict, model.to_rewards, model.q_value)
    counts = []
    for n_gen in (3, 4):
        search = planner("torch", n_gen)
        counter.counts.clear()
        with counter:
            search.search(obs, quiet, np.random.default_rng(0))
        counts.append(collections.Counter(counter.counts))
    per_gen = counts[1] - counts[0]
    kernels = collections.Counter({k: v for k, v in per_gen.items() if k not in VIEW_OPS})
    return sum(kernels.values()), sum(v for k, v in per_gen.items() if k in VIEW_OPS), kernels


def planner_table(repeats: int) -> None:
    model, states = cartpole_problem()
    pymoo, torch_planner = planner("pymoo"), planner("torch")
    rng = np.random.default_rng(0)
    print(f"Planner speed: NSGA-II, population {POPULATION} x {GENERATIONS} generations, cart-pole reward model")
    print("(5 -> 50 -> 2, log rewards) at dangerous states; one CPU thread; interleaved repeats.")
    print("CPU = process CPU time (median, and best of the repeats), wall = wall-clock median; speed-ups")
    print("per state from the CPU medians (best-of in brackets)\n")
    header = f"{'planner':<34}{'batch':>6}{'CPU ms/plan':>13}{'best':>9}{'wall':>9}{'ms/state':>10}"
    header += f"{'torch speed-up':>22}"
    print(header)
    print("-" * len(header))
    labels = {"pymoo": "pymoo NSGA2 (states one by one)", "torch": "torch NSGA-II (batched)", "evox": "EvoX NSGA2"}
    results: dict[int, dict[str, dict[str, float]]] = {}
    for batch in BATCHES:
        obs = states[:batch]
        runs: dict[str, Callable[[], object]] = {
            "pymoo": functools.partial(pymoo.plan, obs, model, rng),
            "torch": functools.partial(torch_planner.plan, obs, model, rng),
        }
        reps = {"pymoo": max(3, repeats // batch), "torch": 4 * repeats}
        if batch == 1:
            evox = evox_plan(model, obs)
            if evox is not None:
                runs["evox"] = evox
                reps["evox"] = repeats
        results[batch] = timings(runs, reps)
        ours = results[batch]["torch"]
        for name, t in results[batch].items():
            speed_up = "" if name == "torch" else f"{t['cpu'] / ours['cpu']:.1f}x ({t['best'] / ours['best']:.1f}x)"
            row = f"{labels[name]:<34}{batch:>6}{t['cpu']:>13.2f}{t['best']:>9.2f}{t['wall']:>9.2f}"
            print(f"{row}{t['cpu'] / batch:>10.3f}{speed_up:>22}")
    if "evox" not in results[1]:
        print("EvoX: not installed (pip install evox), skipped")

    print("\nTargets: torch >= 4x pymoo and EvoX at batch 1, >= 40x pymoo at batch 16 (per state). Measured:")
    for batch in BATCHES:
        r = results[batch]
        line = f"  batch {batch:>2}: {r['pymoo']['cpu'] / r['torch']['cpu']:5.1f}x pymoo"
        if "evox" in r:
            line += f", {r['evox']['cpu'] / r['torch']['cpu']:.1f}x EvoX"
        print(line)

    if th.cuda.is_available():
        cuda_model, cuda_states = cartpole_problem(device="cuda")
        print(f"\nCUDA ({th.cuda.get_device_name()}), reward model and critic on the GPU:")
        for batch in (1, 16, 256):
            obs = cuda_states.repeat(-(-batch // len(cuda_states)), 1)[:batch]
            plan = functools.partial(torch_planner.plan, obs, cuda_model, rng)
            run: dict[str, Callable[[], object]] = {"torch": plan}
            # wall time: the GPU works asynchronously (plan ends with a copy to the host)
            ms = timings(run, {"torch": repeats})["torch"]["wall"]
            print(f"  torch on CUDA, batch {batch:>3}: {ms:8.2f} ms / plan (wall), {ms / batch:7.3f} ms / state")
    else:
        print("\nCUDA: not available here, batch-256 figure not measured")

    kernels, views, by_name = ops_per_generation(model, states[:1])
    print(f"\nTorch NSGA-II tensor operations per generation, reward model excluded: {kernels} kernels + {views} views")
    print("  " + ", ".join(f"{name} {count}" for name, count in sorted(by_name.items())))


def _time_planner(model) -> list[float]:
    """Wrap ``model.planner.plan`` (if any) to add its wall time, in seconds, to the returned cell."""
    total = [0.0]
    if getattr(model, "planner", None) is None:
        return total
    plan = model.planner.plan

    def timed_plan(*args, **kwargs):
        start = time.perf_counter()
        try:
            return plan(*args, **kwargs)
        finally:
            total[0] += time.perf_counter() - start

    model.planner.plan = timed_plan
    return total


def end_to_end(steps: int, seed: int = 0) -> None:
    """Training wall time of RLAP-MOP (each backend) over that of the DDPG baseline, same settings."""
    from stable_baselines3.common.noise import NormalActionNoise

    from sb3_rlap import RLAP_MOP

    # The cart-pole settings of the package's hyperparameter files (the paper's where it gives them).
    settings: dict[str, Any] = dict(
        policy_kwargs=dict(net_arch=[50], optimizer_class=th.optim.RMSprop),
        learning_rate=1e-3,
        actor_learning_rate=2.5e-5,
        gamma=0.99,
        buffer_size=6000,
        batch_size=64,
        learning_starts=200,
        tau=0.01,
        seed=seed,
        device="cpu",
    )
    runs: dict[str, dict[str, Any]] = {
        "DDPG baseline (planning off)": dict(planning=False, msd_coef=0.0),
        "RLAP-MOP, pymoo planner": dict(planner_backend="pymoo"),
        "RLAP-MOP, torch planner": dict(planner_backend="torch"),
    }
    print(f"\nEnd to end: {steps} training steps on {CARTPOLE}, seed {seed}, one CPU thread")
    print(f"{'run':<32}{'wall s':>9}{'x DDPG':>9}{'planner s':>11}{'planned steps':>17}")
    baseline = None
    for name, extra in runs.items():
        noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
        model = RLAP_MOP("MlpPolicy", CARTPOLE, action_noise=noise, **settings, **extra)
        planner_time = _time_planner(model)
        start = time.perf_counter()
        model.learn(steps)
        wall = time.perf_counter() - start
        baseline = baseline or wall
        planned = getattr(model, "total_planned_steps", 0)
        row = f"{name:<32}{wall:>9.1f}{wall / baseline:>9.2f}{planner_time[0]:>11.1f}"
        print(f"{row}{planned:>10} ({planned / steps:.0%})")
    print("(target: RLAP-MOP with the torch planner <= 1.5x the DDPG baseline; 'planner s' is the time")
    print(" inside planner.plan, the rest of RLAP's extra time is its other work: reward model, MSD term)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=3000, help="training steps of the end-to-end comparison")
    parser.add_argument("--skip-e2e", action="store_true", help="only the planner timings")
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats per configuration")
    args = parser.parse_args()
    th.set_num_threads(1)
    planner_table(args.repeats)
    if not args.skip_e2e:
        end_to_end(args.steps)


if __name__ == "__main__":
    main()
