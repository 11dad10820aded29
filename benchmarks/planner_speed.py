"""Planner speed: the cost of a plan in units of one SB3 DDPG step, and RLAP's training cost over DDPG.

Prints, from one process on one machine (one CPU thread, ``torch.set_num_threads(1)``):

1. end to end, on ``sb3_rlap/MOCartPole-v0`` (same steps, seed 0, ``net_arch=[50]``,
   ``learning_starts=200``, ``NormalActionNoise(0, 0.1)``, every other argument SB3's default):
   the ``learn`` wall time of SB3's own ``DDPG`` and of RLAP-MOP and RLAP-SOP with each planner
   backend, each over DDPG's, the planned fraction of the steps, the time inside the planner and
   the DDPG step time (``learn`` wall time / steps), the unit of the "DDPG steps/plan" column; and each
   algorithm's time with the pymoo planner over its time with the torch planner;
2. milliseconds per plan (population 50, 20 generations) in DDPG steps (SB3 DDPG's step timed again,
   interleaved with the plans, as the unit of this table), per plan and per state: NSGA-II (RLAP-MOP) and the
   GA (RLAP-SOP) of each backend at batch 1 and 8, beside one ``pymoo.optimize.minimize`` run per state (the
   pymoo planner's path before it ran pymoo's algorithms over arrays: the same plans), each pymoo row over the
   torch row of its batch, and torch NSGA-II with SB3's default ``[400, 300]`` reward model and critic at batch 1;
   medians of interleaved repeats;
   the CUDA figures (batch 1, 16 and 256) when CUDA is available; and in the same unit RLAP's gradient
   step over DDPG's and its two additions to it: the reward model's regression step, and the imitation
   term (RLAP's gradient step less one with ``lambda = 0``);
3. the torch backend's tensor operations per generation (kernels and views, the reward model's
   own excluded);
4. each run's floor in DDPG steps per step (1 + RLAP's gradient step over DDPG's + planned fraction x
   plan cost) beside its measured time over DDPG's;
5. the cost against the planned share: on ``sb3_rlap/MOCartPole-v1`` with the package's settings (the paper's,
   ``hyperparams/ddpg.yml`` and ``rlap_mop.yml``) and critic learning rate 2.5e-5, the training wall time of
   RLAP-MOP over the paper's DDPG baseline's at planned shares of about 5, 20 and 40 % (set by ``danger_fraction``),
   with fresh searches and with warm-started ones (``warm_generations=5``), each planner backend, and each
   configuration's line through its three runs read at 40 % planned;
6. when CUDA is available, SB3's DDPG against RLAP-MOP (torch) end to end on the GPU with 16 envs.

The problem is the one RLAP plans on: a reward model (``5 -> net_arch -> 2``) fitted to the log
rewards of random cart-pole transitions, at states of the dangerous region, with a critic of the
same shape for the final selection. Machine speed varies from hour to hour; ratios taken in the
same process do not (much), so the plans are in units of a DDPG step timed in the same process, in turn with them.

Usage::

    python benchmarks/planner_speed.py [--steps 4000] [--seed 0] [--skip-e2e] [--repeats 15] [--profile]
    python benchmarks/planner_speed.py --fused-adam [--seed 0]
    python benchmarks/planner_speed.py --shares [--share-steps 4000] [--seed 0]

``--profile`` instead prints the top cProfile entries (by internal time) of an RLAP-MOP (torch) run;
``--fused-adam`` only runs DDPG and RLAP-MOP (torch) end to end, each also with torch's fused Adam for every
optimizer (``fused=True``: a cheaper step on the CPU, not bitwise SB3's default Adam); ``--shares`` only the cost
against the planned share.
"""

from __future__ import annotations

import argparse
import collections
import functools
import random
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from torch.utils._python_dispatch import TorchDispatchMode

from sb3_rlap.envs.cartpole import MOCartPoleEnv, random_transitions
from sb3_rlap.planners import MOP_PLANNERS, SOP_PLANNERS, Planner, PlanningModel
from sb3_rlap.planners.torch_backend import TorchNSGA2Planner

POPULATION, GENERATIONS = 50, 20
CARTPOLE = "sb3_rlap/MOCartPole-v0"
LEARNING_STARTS = 200
VIEW_OPS = {"alias", "as_strided", "expand", "permute", "reshape", "select", "slice", "split", "squeeze", "t"}
VIEW_OPS |= {"transpose", "unbind", "unsqueeze", "view", "_unsafe_view", "split_with_sizes", "detach"}


def _mlp(sizes: list[int]) -> th.nn.Sequential:
    layers: list[th.nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(th.nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(th.nn.ReLU())
    return th.nn.Sequential(*layers)


def cartpole_problem(
    n_states: int = 256, seed: int = 0, device: str = "cpu", net_arch: tuple[int, ...] = (50,)
) -> tuple[PlanningModel, th.Tensor]:
    """A fitted cart-pole reward model (``5 -> net_arch -> 2``, log rewards), a critic of the same
    shape and dangerous states to plan at, on ``device``."""
    env = MOCartPoleEnv()
    states, actions, rewards = random_transitions(3000, seed=seed)
    obs = th.as_tensor(states, dtype=th.float32)
    inputs = th.cat([obs, th.as_tensor(actions)], dim=1)
    targets = th.log(th.as_tensor(rewards).clamp_min(1e-8))
    th.manual_seed(seed)
    reward_net = _mlp([5, *net_arch, 2])
    critic = _mlp([5, *net_arch, 1])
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


def planner(backend: str, n_generations: int = GENERATIONS, kind: str = "mop") -> Planner:
    if kind == "sop":
        return SOP_PLANNERS[backend](1, POPULATION, n_generations, np.ones(2))
    return MOP_PLANNERS[backend](
        action_dim=1,
        population_size=POPULATION,
        n_generations=n_generations,
        planning_objectives=[0, 1],
        primary_objective=0,
        n_candidates=5,
        selection="q_then_primary",
        objective_weights=np.ones(2),
    )


def timings(runs: dict[str, Callable[[], object]], repeats: dict[str, int]) -> dict[str, dict[str, Any]]:
    """Milliseconds per call of each run, interleaved (in a rotating order) so that changes in the
    machine's load hit all runs alike: median and best process CPU time (on one thread, the work
    done, whoever else takes the CPU meanwhile), median wall-clock time, and every repeat's wall time in order
    (repeat ``i`` of two runs were timed one after the other: their difference is a paired one)."""
    for run in runs.values():
        run()  # warm-up
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    wall: dict[str, list[float]] = {name: [] for name in runs}
    names = list(runs)
    for i in range(max(repeats.values())):
        for name in names[i % len(names) :] + names[: i % len(names)]:  # rotating, as in end_to_end
            run = runs[name]
            if i < repeats[name]:
                start_cpu, start_wall = time.process_time(), time.perf_counter()
                run()
                cpu[name].append((time.process_time() - start_cpu) * 1e3)
                wall[name].append((time.perf_counter() - start_wall) * 1e3)
    return {
        name: {
            "cpu": statistics.median(cpu[name]),
            "best": min(cpu[name]),
            "wall": statistics.median(wall[name]),
            "walls": wall[name],
        }
        for name in runs
    }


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
        assert isinstance(search, TorchNSGA2Planner)
        counter.counts.clear()
        with counter:
            search.search(obs, quiet, np.random.default_rng(0))
        counts.append(collections.Counter(counter.counts))
    per_gen = counts[1] - counts[0]
    kernels = collections.Counter({k: v for k, v in per_gen.items() if k not in VIEW_OPS})
    return sum(kernels.values()), sum(v for k, v in per_gen.items() if k in VIEW_OPS), kernels


#: SB3 DDPG steps per timed ``learn`` call of the plan table's unit, interleaved with the plans.
UNIT_STEPS = 100
#: The plan table's batches: one state, and the states of 8 envs in danger at once.
PLAN_BATCHES = (1, 8)


def _minimize_plan() -> Callable[..., object]:
    """``minimize_plan(planner, obs, model, rng)``: the plan of one ``pymoo.optimize.minimize`` run per state, the
    reference the tests hold the pymoo planners to (the repository's ``tests`` package, importable from its root)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from tests.test_pymoo_arrays import minimize_plan

    return minimize_plan


GRADIENT_STEP = "RLAP gradient steps"
REWARD_STEP = "reward-model step"
IMITATION = "imitation term"
#: The plan-table row of each end-to-end run's planner (population 50 x 20 generations, batch 1, [50]).
PLAN_ROWS = {
    "RLAP-MOP, torch": "torch NSGA-II, [50]",
    "RLAP-MOP, pymoo": "pymoo NSGA-II, [50]",
    "RLAP-SOP, torch": "torch GA, [50]",
    "RLAP-SOP, pymoo": "pymoo GA, [50]",
}


def _train_without_imitation(model: Any, gradient_steps: int) -> None:
    """``model.train`` with ``lambda = 0``: no MSD term (and no planned states) in the actor's loss."""
    msd_coef, model.current_msd_coef = model.current_msd_coef, 0.0
    try:
        model.train(gradient_steps, model.batch_size)
    finally:
        model.current_msd_coef = msd_coef


def _reward_step(model: Any, data: Any) -> None:
    """The reward model's regression step alone (in training it shares the critic's backward pass)."""
    loss = model._reward_model_loss(data)
    model.reward_model.optimizer.zero_grad()
    loss.backward()
    model.reward_model.optimizer.step()


def plan_table(repeats: int) -> dict[str, float]:
    """Milliseconds per plan and plan cost in DDPG steps, the DDPG step timed between the plans (the machine's
    speed drifts within minutes, so a unit measured before the plans would not be the plans' unit), and RLAP's
    additions to a gradient step in the same unit; returns each row's cost in DDPG steps."""
    small, states = cartpole_problem(net_arch=(50,))
    large, _ = cartpole_problem(net_arch=(400, 300))
    rng = np.random.default_rng(0)
    planners = {
        (backend, kind): planner(backend, kind=kind) for backend in ("torch", "pymoo") for kind in ("mop", "sop")
    }
    minimize_plan = _minimize_plan()
    rows: dict[str, tuple[Callable[..., object], PlanningModel, int]] = {
        "torch NSGA-II, [400, 300]": (planners["torch", "mop"].plan, large, 1)
    }
    for batch in PLAN_BATCHES:
        suffix = "" if batch == 1 else f", batch {batch}"
        for kind, algorithm in (("mop", "NSGA-II"), ("sop", "GA")):
            rows[f"torch {algorithm}, [50]{suffix}"] = (planners["torch", kind].plan, small, batch)
            rows[f"pymoo {algorithm}, [50]{suffix}"] = (planners["pymoo", kind].plan, small, batch)
            minimize = functools.partial(minimize_plan, planners["pymoo", kind])
            rows[f"pymoo minimize {algorithm}, [50]{suffix}"] = (minimize, small, batch)
    runs: dict[str, Callable[[], object]] = {
        name: functools.partial(plan, states[:batch], model, rng) for name, (plan, model, batch) in rows.items()
    }
    reps = {name: max(3, repeats // batch) for name, (_, _, batch) in rows.items()}
    ddpg = _make("DDPG", 0)
    ddpg.learn(400)  # past learning_starts: every timed step trains
    runs["DDPG"] = functools.partial(ddpg.learn, UNIT_STEPS, reset_num_timesteps=False)
    reps["DDPG"] = repeats
    # RLAP's gradient step against DDPG's, and its two additions to it: the reward model's regression step on the
    # critic's minibatch, and the imitation term on the actor (RLAP's gradient step less one with lambda = 0).
    runs["DDPG gradient steps"] = functools.partial(ddpg.train, UNIT_STEPS, ddpg.batch_size)
    rlap = _make("RLAP-MOP, torch", 0)
    rlap.learn(3000)  # by then it holds H = 64 planned pairs
    rlap.policy.set_training_mode(True)
    minibatch = rlap.replay_buffer.sample(rlap.batch_size)
    runs[REWARD_STEP] = lambda: [_reward_step(rlap, minibatch) for _ in range(UNIT_STEPS)]
    runs[GRADIENT_STEP] = functools.partial(rlap.train, UNIT_STEPS, rlap.batch_size)
    runs["no imitation"] = functools.partial(_train_without_imitation, rlap, UNIT_STEPS)
    for name in ("DDPG gradient steps", REWARD_STEP, GRADIENT_STEP, "no imitation"):
        reps[name] = repeats
    result = timings(runs, reps)
    ddpg_step_ms = result.pop("DDPG")["wall"] / UNIT_STEPS

    def paired_ms(a: str, b: str) -> float:
        # median over repeats of the difference between runs a and b, timed one after the other
        return statistics.median(x - y for x, y in zip(result[a]["walls"], result[b]["walls"])) / UNIT_STEPS

    added_ms = {
        GRADIENT_STEP: paired_ms(GRADIENT_STEP, "DDPG gradient steps"),
        REWARD_STEP: result[REWARD_STEP]["wall"] / UNIT_STEPS,
        IMITATION: paired_ms(GRADIENT_STEP, "no imitation"),
    }
    print(f"\nPlan time: population {POPULATION} x {GENERATIONS} generations, cart-pole reward model and critic")
    print("(5 -> net_arch -> 2 / 1, log rewards) at dangerous states; one CPU thread; medians of interleaved repeats")
    print(f"(wall); DDPG step = {ddpg_step_ms:.2f} ms: SB3 DDPG's learn() wall time per step, timed in calls of")
    print(f"{UNIT_STEPS} steps interleaved with the plans\n")
    header = f"{'planner, reward model and critic':<34}{'batch':>6}{'ms/plan':>10}{'CPU ms':>9}{'DDPG steps':>12}"
    header += f"{'per state':>11}{'x torch':>9}{'target':>10}"
    print(header)
    print("-" * len(header))
    targets = {"torch NSGA-II, [50]": "1.5", "torch NSGA-II, [400, 300]": "3", "pymoo NSGA-II, [50]": "2x torch"}
    units = {}
    for name, (_, _, batch) in rows.items():
        t = result[name]
        units[name] = t["wall"] / ddpg_step_ms
        label = name.split(", batch")[0]
        # the same search with the torch backend, at the same batch
        torch_row = name.replace("pymoo minimize ", "torch ").replace("pymoo ", "torch ")
        versus = f"{t['wall'] / result[torch_row]['wall']:>9.2f}" if name.startswith("pymoo") else " " * 9
        row = f"{label:<34}{batch:>6}{t['wall']:>10.2f}{t['cpu']:>9.2f}{units[name]:>12.2f}{units[name] / batch:>11.2f}"
        print(row + f"{versus}{targets.get(name, ''):>10}")
    print(
        "'per state': DDPG steps per plan / batch; 'x torch': ms per plan over the torch backend's at the same batch;"
    )
    print("'pymoo minimize': one pymoo.optimize.minimize per state (the pymoo planner before it ran over arrays, in")
    print("tests/test_pymoo_arrays.py), the same plans bit for bit")
    for name, ms in added_ms.items():
        units[name] = ms / ddpg_step_ms
    pairs = len(rlap.planned_pairs)
    print(f"\nRLAP's gradient step over SB3 DDPG's (batch {rlap.batch_size}, [50], {pairs} planned pairs; medians of")
    print(f"paired differences): {added_ms[GRADIENT_STEP]:+.3f} ms = {units[GRADIENT_STEP]:+.2f} DDPG steps, of which")
    rest = added_ms[GRADIENT_STEP] - added_ms[REWARD_STEP] - added_ms[IMITATION]
    for name, ms in ((REWARD_STEP, added_ms[REWARD_STEP]), (IMITATION, added_ms[IMITATION]), ("the rest", rest)):
        print(f"  {name}: {ms:+.3f} ms = {ms / ddpg_step_ms:+.2f} DDPG steps")
    print("  (the rest: the reward fit's bookkeeping and logging, less what RLAP's fused Polyak update saves)")

    if th.cuda.is_available():
        cuda_model, cuda_states = cartpole_problem(device="cuda")
        torch_planner = planners["torch", "mop"]
        print(f"\nCUDA ({th.cuda.get_device_name()}), reward model and critic ([50]) on the GPU:")
        for batch in (1, 16, 256):
            obs = cuda_states.repeat(-(-batch // len(cuda_states)), 1)[:batch]
            plan = functools.partial(torch_planner.plan, obs, cuda_model, rng)
            run: dict[str, Callable[[], object]] = {"torch": plan}
            # wall time: the GPU works asynchronously (plan ends with a copy to the host)
            ms = timings(run, {"torch": repeats})["torch"]["wall"]
            print(f"  torch on CUDA, batch {batch:>3}: {ms:8.2f} ms / plan (wall), {ms / batch:7.3f} ms / state")
    else:
        print("\nCUDA: not available here, GPU figures (batch 1, 16, 256) not measured")

    kernels, views, by_name = ops_per_generation(small, states[:1])
    print(f"\nTorch NSGA-II tensor operations per generation, reward model excluded: {kernels} kernels + {views} views")
    print("  " + ", ".join(f"{name} {count}" for name, count in sorted(by_name.items())))
    return units


class GlobalRandomState:
    """The global random generators SB3 draws from (NumPy's, for the action noise and replay sampling; torch's;
    Python's), kept per run: swapped in around each of its chunks, so that interleaved runs train exactly as
    each would alone."""

    def __init__(self) -> None:
        self.save()

    def save(self) -> None:
        self.states = (np.random.get_state(), th.get_rng_state(), random.getstate())
        self.cuda = th.cuda.get_rng_state_all() if th.cuda.is_available() else None

    def restore(self) -> None:
        np.random.set_state(self.states[0])
        th.set_rng_state(self.states[1])
        random.setstate(self.states[2])
        if self.cuda is not None:
            th.cuda.set_rng_state_all(self.cuda)


def _time_planner(model) -> list[float]:
    """Wrap ``model.planner.plan`` and ``resume`` (if any) to add their wall time, in seconds, and their call count
    to the returned cell ``[seconds, calls]``."""
    total = [0.0, 0.0]
    if getattr(model, "planner", None) is None:
        return total

    def timed(search: Callable[..., Any]) -> Callable[..., Any]:
        def timed_search(*args, **kwargs):
            start = time.perf_counter()
            try:
                return search(*args, **kwargs)
            finally:
                total[0] += time.perf_counter() - start
                total[1] += 1

        return timed_search

    model.planner.plan = timed(model.planner.plan)
    model.planner.resume = timed(model.planner.resume)
    return total


def _make(name: str, seed: int, n_envs: int = 1, device: str = "cpu") -> Any:
    """The model of one end-to-end run: SB3 defaults but for the settings of the comparison."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    from sb3_rlap import RLAP_MOP, RLAP_SOP

    noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))  # SB3 vectorises it for n_envs > 1
    settings: dict[str, Any] = dict(
        policy_kwargs=dict(net_arch=[50]), learning_starts=LEARNING_STARTS, action_noise=noise, seed=seed, device=device
    )
    env = make_vec_env(CARTPOLE, n_envs=n_envs, seed=seed)
    if name.endswith(FUSED):
        name = name.removesuffix(FUSED)
        settings["policy_kwargs"]["optimizer_kwargs"] = dict(fused=True)
        if name != "DDPG":
            settings["policy_kwargs"]["reward_optimizer_kwargs"] = dict(fused=True)
    if name == "DDPG":
        return DDPG("MlpPolicy", env, **settings)
    algorithm, backend = name.split(", ")
    cls = RLAP_MOP if algorithm == "RLAP-MOP" else RLAP_SOP
    return cls("MlpPolicy", env, planner=backend, **settings)


E2E_RUNS = ("DDPG", "RLAP-MOP, torch", "RLAP-MOP, pymoo", "RLAP-SOP, torch", "RLAP-SOP, pymoo")
#: A run's name with this suffix uses torch's fused Adam for every optimizer (not bitwise SB3's default Adam).
FUSED = " + fused Adam"
FUSED_RUNS = ("DDPG", "DDPG" + FUSED, "RLAP-MOP, torch", "RLAP-MOP, torch" + FUSED)
#: Issue 14's targets: training time over SB3 DDPG's.
E2E_TARGETS = {"RLAP-MOP, torch": "1.3", "RLAP-MOP, pymoo": "2.5", "RLAP-SOP, torch": "1.3", "RLAP-SOP, pymoo": "2.5"}


#: RLAP-MOP with the pymoo planner end to end: at most this over its training time with the torch planner.
PYMOO_OVER_TORCH_TARGET = 1.3


def backend_ratios(e2e: dict[str, tuple[float, float]]) -> None:
    """Each algorithm's training time with the pymoo planner over its time with the torch planner (the two runs of
    :func:`end_to_end`, each over DDPG's), and their planned shares."""
    print("RLAP with the pymoo planner over the same with the torch planner, training time (planned shares):")
    for algorithm in ("RLAP-MOP", "RLAP-SOP"):
        (pymoo, pymoo_share), (torch_ratio, torch_share) = e2e[f"{algorithm}, pymoo"], e2e[f"{algorithm}, torch"]
        target = f", target at most {PYMOO_OVER_TORCH_TARGET}" if algorithm == "RLAP-MOP" else ""
        print(f"  {algorithm}: {pymoo / torch_ratio:.2f}{target} ({pymoo_share:.1%} and {torch_share:.1%} planned)")


#: The end-to-end runs advance in chunks of this many steps, round robin, so that the machine's load
#: changes (it varies threefold from hour to hour here) fall on every run alike.
E2E_CHUNK = 250


def interleaved(
    makers: dict[str, Callable[[], Any]], steps: int
) -> tuple[dict[str, Any], dict[str, list[float]], dict[str, float]]:
    """Build every model and train it ``steps`` steps, ``E2E_CHUNK`` at a time in turn, each with its own global
    random state (as its constructor seeded it); returns the models, each one's ``[planner seconds, planner calls]``
    and its ``learn`` wall time."""
    models, randoms = {}, {}
    for name, make in makers.items():
        models[name] = make()
        randoms[name] = GlobalRandomState()  # as seeded by the constructor
    planner_times = {name: _time_planner(model) for name, model in models.items()}
    walls = dict.fromkeys(models, 0.0)
    names = list(models)
    for round_, done in enumerate(range(0, steps, E2E_CHUNK)):
        # The order rotates each round: a run's place in the round changes its time by a few percent here.
        for name in names[round_ % len(names) :] + names[: round_ % len(names)]:
            model = models[name]
            randoms[name].restore()
            start = time.perf_counter()
            model.learn(min(E2E_CHUNK, steps - done), reset_num_timesteps=done == 0)
            walls[name] += time.perf_counter() - start
            randoms[name].save()
    return models, planner_times, walls


def end_to_end(
    steps: int, seed: int = 0, runs: tuple[str, ...] = E2E_RUNS, n_envs: int = 1, device: str = "cpu"
) -> dict[str, tuple[float, float]]:
    """Training wall time of each run over SB3 DDPG's; returns each run's ``(time over DDPG's, planned fraction)``.

    All runs live in one process and train ``E2E_CHUNK`` steps at a time in turn (``learn(...,
    reset_num_timesteps=False)`` with the run's own global random state swapped in: the same training as
    one ``learn`` call), each chunk timed, in an order that rotates from round to round. With ``n_envs``
    envs a step is one step of every env (SB3's ``num_timesteps`` counts them all).
    """
    where = "one CPU thread" if device == "cpu" else f"{th.cuda.get_device_name()} (CUDA)"
    print(f"End to end: {steps} training steps on {CARTPOLE} x {n_envs} env(s), seed {seed}, {where}; SB3 defaults")
    print(
        f"but net_arch=[50], learning_starts=200, NormalActionNoise(0, 0.1); runs interleaved in chunks of {E2E_CHUNK}"
    )
    width = max(20, *(len(name) + 1 for name in runs))
    header = f"{'run':<{width}}{'wall s':>8}{'x DDPG':>8}{'target':>8}{'planned':>9}{'planner s':>11}"
    header += f"{'ms/plan':>9}{'DDPG steps/plan':>17}"
    print(header)
    print("-" * len(header))
    makers = {name: functools.partial(_make, name, seed, n_envs, device) for name in runs}
    models, planner_times, walls = interleaved(makers, steps)
    ddpg_wall = walls["DDPG"]
    step_ms = 1e3 * ddpg_wall / steps
    for name, model in models.items():
        wall, planner_time = walls[name], planner_times[name]
        planned = getattr(model, "total_planned_steps", 0)
        row = f"{name:<{width}}{wall:>8.1f}{wall / ddpg_wall:>8.2f}{E2E_TARGETS.get(name, ''):>8}"
        row += f"{planned / steps:>9.1%}{planner_time[0]:>11.2f}"
        if planner_time[1]:
            per_plan = 1e3 * planner_time[0] / planner_time[1]
            row += f"{per_plan:>9.2f}{per_plan / step_ms:>17.2f}"
        print(row)
    print(f"DDPG step: {step_ms:.3f} ms ({steps} steps in {ddpg_wall:.1f} s). 'planner s': time inside planner.plan;")
    print("the rest of RLAP's extra time is its other work (reward-model fit, imitation term, danger test).")
    planned_share = {name: getattr(model, "total_planned_steps", 0) / steps for name, model in models.items()}
    return {name: (walls[name] / ddpg_wall, planned_share[name]) for name in models}


#: The cost against the planned share: cart-pole v1 with the package's settings and critic learning rate 2.5e-5.
SHARE_ENV = "sb3_rlap/MOCartPole-v1"
SHARE_CRITIC_LR = 2.5e-5
#: danger_fraction of the three planned shares: about 5, 20 and 40 % of RLAP-MOP's (torch, fresh searches)
#: 4000 steps at seed 0 (0.97 plans on 1 %, 0.9 and 0.7 on 15 %, 0.6 on 27 %, 0.4 on 42 %).
SHARE_FRACTIONS = (0.95, 0.65, 0.4)
SHARE_WARM = 5
#: The targets at the largest share: torch with warm_generations=5 at most this over DDPG's time, and pymoo with
#: warm_generations=5 at most this share of its ratio with fresh searches.
SHARE_TORCH_TARGET, SHARE_PYMOO_TARGET = 2.0, 0.5
#: pymoo with fresh searches at most this over DDPG's time at the largest share.
SHARE_PYMOO_FRESH_TARGET = 4.0
SHARE_AT = 0.4


def _make_share(name: str, seed: int) -> Any:
    """A model of the planned-share runs: ``"DDPG"`` (the paper's DDPG baseline) or ``"<backend>, <search>,
    <danger_fraction>"`` (RLAP-MOP; ``search`` ``"fresh"`` or ``"warm"``), with the package's settings for
    :data:`SHARE_ENV` and critic learning rate :data:`SHARE_CRITIC_LR`."""
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_rlap import RLAP_MOP, DDPGBaseline
    from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs

    algo = "ddpg" if name == "DDPG" else "rlap_mop"
    kwargs, extra = model_kwargs(load_hyperparams(algo, SHARE_ENV), 1)
    kwargs.update(learning_rate=SHARE_CRITIC_LR, seed=seed, device="cpu")
    env = make_vec_env(SHARE_ENV, n_envs=1, seed=seed, wrapper_class=extra.get("env_wrapper"))
    if name == "DDPG":
        return DDPGBaseline(extra["policy"], env, **kwargs)
    backend, search, fraction = name.split(", ")
    warm = SHARE_WARM if search == "warm" else None
    kwargs.update(
        danger_fraction=float(fraction), planner_kwargs={**kwargs["planner_kwargs"], "warm_generations": warm}
    )
    return RLAP_MOP(extra["policy"], env, planner=backend, **kwargs)


def share_table(steps: int, seed: int = 0) -> None:
    """RLAP-MOP's training time over the DDPG baseline's against the planned share, fresh and warm-started searches,
    each backend: all runs in one process, interleaved as :func:`end_to_end`'s."""
    names = ["DDPG"] + [
        f"{backend}, {search}, {fraction}"
        for fraction in SHARE_FRACTIONS
        for backend in ("torch", "pymoo")
        for search in ("fresh", "warm")
    ]
    print(f"\nCost against the planned share: {steps} training steps on {SHARE_ENV}, the package's settings (the")
    print(f"paper's: net_arch=[50], RMSprop, batch 64) with critic lr {SHARE_CRITIC_LR}, seed {seed}, one CPU thread;")
    print(f"RLAP-MOP over the DDPG baseline (ddpg.yml); 'warm': warm_generations={SHARE_WARM} (a fresh search runs 20")
    print(f"generations); the share set by danger_fraction; runs interleaved in chunks of {E2E_CHUNK}")
    header = f"{'danger_fraction':>15}{'planner':>9}{'search':>8}{'planned':>9}{'wall s':>8}{'x DDPG':>8}"
    header += f"{'planner s':>11}{'ms/plan':>9}{'resumed':>9}"
    print(header)
    print("-" * len(header))
    makers = {name: functools.partial(_make_share, name, seed) for name in names}
    resumed_counts: dict[str, list[int]] = {}

    def counting(model: Any, cell: list[int]) -> None:
        # Count the states planned by resumed searches (their share of the planned states).
        resume = model.planner.resume

        def counted(obs, *args, **kwargs):
            cell[0] += len(obs)
            return resume(obs, *args, **kwargs)

        model.planner.resume = counted

    def make_counted(name: str) -> Any:
        model = makers[name]()
        if name != "DDPG":
            resumed_counts[name] = [0]
            counting(model, resumed_counts[name])
        return model

    models, planner_times, walls = interleaved({name: functools.partial(make_counted, name) for name in names}, steps)
    ddpg_wall = walls["DDPG"]
    ratios: dict[str, float] = {}
    for name in names[1:]:
        backend, search, fraction = name.split(", ")
        model, (planner_s, calls) = models[name], planner_times[name]
        planned = model.total_planned_steps
        ratios[name] = walls[name] / ddpg_wall
        per_plan = 1e3 * planner_s / calls if calls else float("nan")
        share_resumed = resumed_counts[name][0] / planned if planned else 0.0
        row = f"{fraction:>15}{backend:>9}{search:>8}{planned / steps:>9.1%}{walls[name]:>8.1f}{ratios[name]:>8.2f}"
        print(row + f"{planner_s:>11.2f}{per_plan:>9.2f}{share_resumed:>9.0%}")
    print(f"DDPG: {ddpg_wall:.1f} s ({1e3 * ddpg_wall / steps:.3f} ms per step). 'ms/plan': per planner call (a step's")
    print("states in danger, fresh or resumed); 'resumed': the planned states whose search was resumed")
    # A run's planned share follows its own training, so runs of one danger_fraction plan on different shares: a
    # line through each configuration's three runs reads them all at the same share.
    print(f"Least-squares line per configuration, x DDPG = a + b x planned share, read at {SHARE_AT:.0%} planned:")
    at: dict[tuple[str, str], float] = {}
    for backend in ("torch", "pymoo"):
        for search in ("fresh", "warm"):
            runs = [f"{backend}, {search}, {fraction}" for fraction in SHARE_FRACTIONS]
            shares = [models[name].total_planned_steps / steps for name in runs]
            b, a = np.polyfit(shares, [ratios[name] for name in runs], 1)
            at[backend, search] = a + b * SHARE_AT
            print(f"  {backend}, {search}: a = {a:.2f}, b = {b:.2f}; at {SHARE_AT:.0%}: {at[backend, search]:.2f}x")
    top = SHARE_FRACTIONS[-1]
    torch_warm = ratios[f"torch, warm, {top}"]
    pymoo_fresh, pymoo_warm = ratios[f"pymoo, fresh, {top}"], ratios[f"pymoo, warm, {top}"]
    torch_at = at["torch", "warm"]
    print(f"Targets: torch, warm at most {SHARE_TORCH_TARGET}x DDPG at {SHARE_AT:.0%} planned: {torch_at:.2f}x")
    print(f"(measured at danger_fraction {top}: {torch_warm:.2f}x); pymoo, warm at most {SHARE_PYMOO_TARGET} of pymoo")
    print(
        f"fresh's ratio: {at['pymoo', 'warm'] / at['pymoo', 'fresh']:.2f} at {SHARE_AT:.0%} planned (measured at "
        f"danger_fraction {top}: {pymoo_warm:.2f}x / {pymoo_fresh:.2f}x = {pymoo_warm / pymoo_fresh:.2f}); pymoo, fresh"
    )
    print(
        f"at most {SHARE_PYMOO_FRESH_TARGET}x DDPG at {SHARE_AT:.0%} planned: {at['pymoo', 'fresh']:.2f}x (measured at "
        f"danger_fraction {top}: {pymoo_fresh:.2f}x)"
    )


def profile(steps: int, top: int, seed: int = 0) -> None:
    """Top cProfile entries (internal time) of an RLAP-MOP (torch) run."""
    import cProfile
    import pstats

    model = _make("RLAP-MOP, torch", seed)
    profiler = cProfile.Profile()
    profiler.enable()
    model.learn(steps)
    profiler.disable()
    print(f"cProfile of RLAP-MOP (torch), {steps} steps on {CARTPOLE}, top {top} by internal time:")
    pstats.Stats(profiler).sort_stats("tottime").print_stats(top)
    print(f"... and top {top} by cumulative time:")
    pstats.Stats(profiler).sort_stats("cumulative").print_stats(top)


def floor_table(e2e: dict[str, tuple[float, float]], units: dict[str, float], steps: int) -> None:
    """Each run's floor, in SB3 DDPG steps per step: DDPG's own step, plus RLAP's gradient step over DDPG's on the
    steps that train, plus the planned fraction times the cost of a plan, against its measured time over DDPG's."""
    trains = (steps - LEARNING_STARTS) / steps
    print(f"\nFloor per step, in DDPG steps: 1 (DDPG's step) + {trains:.2f} (the share of steps that train) x RLAP's")
    print("gradient step over DDPG's + planned share x plan: RLAP's mathematics as they are; not counted: the danger")
    print("test, and what RLAP's predict() saves on SB3's mode switch at every step (so 'measured' may be lower)")
    header = f"{'run':<20}{'planned':>9}{'plan':>8}{'gradient':>10}{'floor':>8}{'measured':>10}{'target':>8}"
    print(header)
    print("-" * len(header))
    gradient = units[GRADIENT_STEP]
    for name, row in PLAN_ROWS.items():
        ratio, planned = e2e[name]
        floor = 1.0 + trains * gradient + planned * units[row]
        line = f"{name:<20}{planned:>9.1%}{units[row]:>8.2f}{gradient:>+10.2f}{floor:>8.2f}"
        print(line + f"{ratio:>10.2f}{E2E_TARGETS[name]:>8}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=4000, help="training steps of the end-to-end runs")
    parser.add_argument("--seed", type=int, default=0, help="seed of the end-to-end runs (default 0)")
    parser.add_argument("--skip-e2e", action="store_true", help="no end-to-end runs, only the plan table")
    parser.add_argument("--repeats", type=int, default=15, help="timed repeats per configuration at batch 1")
    parser.add_argument("--profile", action="store_true", help="only a cProfile of an RLAP-MOP (torch) run")
    parser.add_argument("--top", type=int, default=25, help="cProfile entries printed with --profile")
    parser.add_argument(
        "--fused-adam", action="store_true", help="only DDPG and RLAP-MOP (torch) end to end, each also with fused Adam"
    )
    parser.add_argument("--shares", action="store_true", help="only the cost against the planned share")
    parser.add_argument("--share-steps", type=int, default=4000, help="training steps of the planned-share runs")
    args = parser.parse_args()
    th.set_num_threads(1)
    if args.profile:
        profile(args.steps, args.top)
        return
    if args.fused_adam:
        end_to_end(args.steps, args.seed, runs=FUSED_RUNS)
        return
    if args.shares:
        share_table(args.share_steps, args.seed)
        return
    e2e = None if args.skip_e2e else end_to_end(args.steps, args.seed)
    if e2e is not None:
        backend_ratios(e2e)
    units = plan_table(args.repeats)
    if e2e is not None:
        floor_table(e2e, units, args.steps)
        share_table(args.share_steps, args.seed)
    if th.cuda.is_available() and not args.skip_e2e:
        print()
        end_to_end(args.steps, args.seed, runs=("DDPG", "RLAP-MOP, torch"), n_envs=16, device="cuda")


if __name__ == "__main__":
    main()
