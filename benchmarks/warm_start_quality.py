"""Warm-started searches against fresh ones, on planned states recorded from short seeded trainings.

For each task (the paper's settings of ``sb3_rlap/hyperparams/rlap_mop.yml``, RLAP-MOP with the torch planner and
fresh searches, one env, seed 0) the script trains briefly and records every planned state; runs of consecutive
planned states of the env within an episode form chains. With the trained reward model and critic, each chain is
then planned as training with ``planner_kwargs=dict(warm_generations=k)`` plans it: a fresh search at its first
state, then at every next state a search resumed from the previous search's final population for ``k``
generations. At every state but a chain's first, the resumed search's plan and final front are compared with those
of a fresh search of ``n_generations=20`` from the same state:

- regret of the chosen plan's critic value, ``Q(s, a_fresh) - Q(s, a)``, as a fraction of the critic value's spread
  (max - min) over the fresh search's final population (positive: worse than the fresh search);
- regret of its predicted primary objective (the reward model, in reward space), the same way;
- hypervolume of the final first front on the planning objectives (the reward model's fitted outputs, pymoo's
  ``HV``; reference point: per state, the worst value of each objective over every method's final population plus
  5 % of its range) over the fresh search's.

Beside the resumed searches: a second fresh 20-generation search with other seeds (the noise floor: two fresh
searches differ by as much) and fresh searches of the same cost as the resumed ones (a resumed search of ``k``
generations makes ``k + 1`` forward passes of the reward model, a fresh one of ``k + 1`` generations as many).

Usage::

    python benchmarks/warm_start_quality.py [--backend torch] [--max-states 600]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from pymoo.indicators.hv import HV
from stable_baselines3.common.env_util import make_vec_env

from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.planners import MOP_PLANNERS, PlanningModel
from sb3_rlap.planners.base import MultiObjectivePlanner

#: (env id, critic learning rate (None: the file's), training steps)
TASKS: dict[str, tuple[str, float | None, int]] = {
    "cart-pole v1, paper lrs": ("sb3_rlap/MOCartPole-v1", None, 3000),
    "cart-pole v1, critic lr 2.5e-5": ("sb3_rlap/MOCartPole-v1", 2.5e-5, 3000),
    "Palpation-v2": ("sb3_rlap/Palpation-v2", None, 3000),
}
WARM = (2, 5)
FRESH_GENERATIONS = 20
#: Longest chain kept (the states after it are left out; they would be planned as its continuation).
MAX_CHAIN = 40


def make_model(env_id: str, critic_lr: float | None, seed: int, backend: str, **overrides: Any) -> RLAP_MOP:
    """RLAP-MOP with the package's settings for ``env_id`` (the paper's), one env."""
    action_dim = int(np.prod(gym.make(env_id).action_space.shape))
    kwargs, extra = model_kwargs(load_hyperparams("rlap_mop", env_id), action_dim)
    if critic_lr is not None:
        kwargs["learning_rate"] = critic_lr
    kwargs.update(overrides)
    env = make_vec_env(env_id, n_envs=1, seed=seed, wrapper_class=extra.get("env_wrapper"))
    return RLAP_MOP(extra.get("policy", "MlpPolicy"), env, seed=seed, device="cpu", planner=backend, **kwargs)


def record_chains(model: RLAP_MOP, steps: int) -> tuple[list[list[np.ndarray]], int]:
    """Train ``steps`` steps; the runs of consecutive planned states (as the networks see them) within an episode,
    and the number of planned steps."""
    planned: dict[int, np.ndarray] = {}
    ended: dict[int, bool] = {}
    memory = model.search_memory
    plan, end_step = memory.plan, memory.end_step

    def recording_plan(planner, obs, *args):
        planned[model.num_timesteps] = obs[0].detach().cpu().numpy().copy()
        return plan(planner, obs, *args)

    def recording_end_step(dones):
        ended[model.num_timesteps - 1] = bool(dones[0])  # SB3 has counted the step by now
        end_step(dones)

    memory.plan, memory.end_step = recording_plan, recording_end_step  # type: ignore[method-assign]
    model.learn(steps)
    memory.plan, memory.end_step = plan, end_step  # type: ignore[method-assign]
    chains: list[list[np.ndarray]] = []
    previous = None
    for step in sorted(planned):
        if previous is not None and step == previous + 1 and not ended[previous] and len(chains[-1]) < MAX_CHAIN:
            chains[-1].append(planned[step])
        else:
            chains.append([planned[step]])
        previous = step
    return chains, len(planned)


def planner_like(model: RLAP_MOP, backend: str, n_generations: int) -> MultiObjectivePlanner:
    p = model.planner
    assert isinstance(p, MultiObjectivePlanner)
    return MOP_PLANNERS[backend](
        action_dim=p.action_dim,
        population_size=p.population_size,
        n_generations=n_generations,
        planning_objectives=p.planning_objectives,
        primary_objective=p.primary_objective,
        n_candidates=p.n_candidates,
        selection=p.selection,
        objective_weights=p.objective_weights,
    )


@dataclass
class Outcome:
    """One search at a batch of states: final populations ``(B, P, d)``, their ranks, the chosen actions."""

    population: th.Tensor
    rank: th.Tensor
    actions: th.Tensor


def run(planner: Any, obs: th.Tensor, model: PlanningModel, seed: int, initial: th.Tensor | None, k: int) -> Outcome:
    rng = np.random.default_rng(seed)
    if initial is None:
        population, rank = planner.search(obs, model, rng)
    else:
        population, rank = planner.search(obs, model, rng, None, initial, k)
    with th.no_grad():
        actions, _, _ = planner.choose(obs, population, rank, model)
    return Outcome(population, rank, actions)


#: Uniform actions at which each state's critic value and primary objective are read for their spread over the box.
BOX_SAMPLES = 256
METRICS = ("q_box", "q_pop", "r_box", "r_pop", "hv")


def spread(values: th.Tensor) -> th.Tensor:
    """max - min over the last axis (kept away from 0)."""
    return (values.max(dim=-1).values - values.min(dim=-1).values).clamp_min(1e-12)


def score(
    obs: th.Tensor, outcomes: dict[str, Outcome], model: PlanningModel, planner: MultiObjectivePlanner, box: th.Tensor
) -> dict[str, dict[str, np.ndarray]]:
    """Each method's regrets against the fresh search, per state: of the critic value (``q_*``) and of the predicted
    primary objective (``r_*``), as fractions of their spread over the action box (``*_box``, ``box``: uniform
    actions ``(S, d)``) and over the fresh search's final population (``*_pop``), and its hypervolume ratio."""
    batch, _, dim = outcomes["fresh"].population.shape
    objectives, primary = planner.planning_objectives, planner.primary_objective

    def at(actions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        # (B, n, d) -> critic values (B, n), primary objective (B, n), fitted planning objectives (B, n, k)
        n = actions.shape[1]
        flat_obs, flat = obs.repeat_interleave(n, dim=0), actions.reshape(-1, dim)
        fitted = model.predict_rewards(flat_obs, flat).reshape(batch, n, -1)
        q = model.q_value(flat_obs, flat).reshape(batch, n)
        return q, model.to_rewards(fitted)[..., primary], fitted[..., objectives]

    with th.no_grad():
        q_box, r_box, _ = at(box.unsqueeze(0).expand(batch, -1, -1))
        q_pop, r_pop, _ = at(outcomes["fresh"].population)
        chosen = {name: at(o.actions.unsqueeze(1)) for name, o in outcomes.items()}
        fronts = {name: at(o.population)[2] for name, o in outcomes.items()}
    spreads = {"q_box": spread(q_box), "q_pop": spread(q_pop), "r_box": spread(r_box), "r_pop": spread(r_pop)}
    losses = {name: -f.double().numpy() for name, f in fronts.items()}  # HV minimises
    union = np.concatenate(list(losses.values()), axis=1)
    worst, best = union.max(axis=1), union.min(axis=1)
    reference = worst + 0.05 * (worst - best) + 1e-9
    fresh_hv = np.array(
        [HV(ref_point=reference[b])(losses["fresh"][b][(outcomes["fresh"].rank[b] == 0).numpy()]) for b in range(batch)]
    )
    result = {}
    for name, o in outcomes.items():
        q_regret = (chosen["fresh"][0] - chosen[name][0]).squeeze(1)
        r_regret = (chosen["fresh"][1] - chosen[name][1]).squeeze(1)
        hv = np.array([HV(ref_point=reference[b])(losses[name][b][(o.rank[b] == 0).numpy()]) for b in range(batch)])
        result[name] = {
            "q_box": (q_regret / spreads["q_box"]).numpy(),
            "q_pop": (q_regret / spreads["q_pop"]).numpy(),
            "r_box": (r_regret / spreads["r_box"]).numpy(),
            "r_pop": (r_regret / spreads["r_pop"]).numpy(),
            "hv": hv / np.maximum(fresh_hv, 1e-300),
        }
    return result


def evaluate(
    chains: list[list[np.ndarray]], model: RLAP_MOP, backend: str, seed: int, max_states: int
) -> tuple[dict[str, dict[str, list[float]]], int]:
    """Plan every chain as fresh and resumed searches would, in lockstep over the chains (one batch per position)."""
    planning_model = model.planning_model
    fresh = planner_like(model, backend, FRESH_GENERATIONS)
    cheap = {k: planner_like(model, backend, k + 1) for k in WARM}
    chains = [c for c in chains if len(c) > 1]
    # Keep at most max_states compared states, whole chains first come first served.
    kept, total = [], 0
    for chain in chains:
        if total + len(chain) - 1 > max_states:
            break
        kept.append(chain)
        total += len(chain) - 1
    box = th.as_tensor(np.random.default_rng(seed).uniform(-1.0, 1.0, (BOX_SAMPLES, fresh.action_dim)))
    box = box.to(th.float32)
    scores: dict[str, dict[str, list[float]]] = {}
    carried: dict[int, dict[int, th.Tensor]] = {}  # k -> chain -> final population of its last search
    for position in range(max((len(c) for c in kept), default=0)):
        active = [i for i, c in enumerate(kept) if len(c) > position]
        obs = th.as_tensor(np.stack([kept[i][position] for i in active]), dtype=th.float32)
        step_seed = seed + 1000 * position
        outcomes = {"fresh": run(fresh, obs, planning_model, step_seed, None, 0)}
        for k in WARM:
            name = f"resumed, {k} generations"
            if position == 0:
                start = run(fresh, obs, planning_model, step_seed + 7, None, 0)  # training's first search: fresh
            else:
                start = run(fresh, obs, planning_model, step_seed + 7, th.stack([carried[k][i] for i in active]), k)
                outcomes[name] = start
            carried[k] = dict(zip(active, start.population))
        if position == 0:
            continue
        outcomes["fresh, other seeds"] = run(fresh, obs, planning_model, step_seed + 1, None, 0)
        for k in WARM:
            outcomes[f"fresh, {k + 1} generations"] = run(cheap[k], obs, planning_model, step_seed + 2, None, 0)
        for name, metrics in score(obs, outcomes, planning_model, fresh, box).items():
            if name != "fresh":
                entry = scores.setdefault(name, {metric: [] for metric in METRICS})
                for metric, values in metrics.items():
                    entry[metric].extend(values.tolist())
    return scores, total


ORDER = ["fresh, other seeds", "resumed, 2 generations", "fresh, 3 generations", "resumed, 5 generations"]
ORDER += ["fresh, 6 generations"]


def print_table(
    task: str, scores: dict[str, dict[str, list[float]]], n_states: int, planned: int, steps: int, seconds: float
) -> None:
    print(f"\n{task}: {planned} of {steps} steps planned, {n_states} states compared (consecutive planned states,")
    print(f"each chain's first left out), training {seconds:.0f} s. Regrets against the fresh 20-generation search")
    print("(positive: worse), in % of the spread (max - min) over the action box (256 uniform actions) or,")
    print("'/pop', over the fresh search's final population; Q: the critic value, r: the predicted primary")
    print("objective; p50/p90: percentiles; '>1%': states with a Q regret above 1 % of the box spread; HV: the final")
    print("front's hypervolume over the fresh search's")
    header = f"{'search':<26}{'Q p50':>7}{'p90':>7}{'mean':>7}{'>1%':>6}{'/pop p50':>9}"
    header += f"{'r p50':>7}{'p90':>7}{'mean':>7}{'/pop p50':>9}{'HV p10':>8}{'p50':>7}"
    print(header)
    print("-" * len(header))
    for name in ORDER:
        if name not in scores:
            continue
        m = {metric: 100 * np.asarray(values) for metric, values in scores[name].items()}
        hv = m["hv"] / 100
        row = f"{name:<26}{np.median(m['q_box']):>7.2f}{np.percentile(m['q_box'], 90):>7.2f}{m['q_box'].mean():>7.2f}"
        row += f"{(m['q_box'] > 1).mean():>6.0%}{np.median(m['q_pop']):>9.2f}"
        row += f"{np.median(m['r_box']):>7.2f}{np.percentile(m['r_box'], 90):>7.2f}{m['r_box'].mean():>7.2f}"
        row += f"{np.median(m['r_pop']):>9.2f}{np.percentile(hv, 10):>8.4f}{np.median(hv):>7.4f}"
        print(row)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--backend", default="torch", choices=("torch", "pymoo"), help="planner of the comparison")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-states", type=int, default=600, help="compared states per task, at most")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--steps", type=int, default=None, help="training steps (default: the task's)")
    args = parser.parse_args()
    th.set_num_threads(1)
    print(f"Warm-started (resumed) against fresh searches, RLAP-MOP, {args.backend} planner, population 50, seed")
    print(f"{args.seed}; planned states from a training with fresh searches (torch planner), the final reward model")
    print("and critic for every search; one CPU thread")
    for task in args.tasks:
        env_id, critic_lr, steps = TASKS[task]
        steps = args.steps or steps
        start = time.perf_counter()
        model = make_model(env_id, critic_lr, args.seed, "torch")
        chains, planned = record_chains(model, steps)
        seconds = time.perf_counter() - start
        scores, n_states = evaluate(chains, model, args.backend, args.seed, args.max_states)
        print_table(task, scores, n_states, planned, steps, seconds)


if __name__ == "__main__":
    main()
