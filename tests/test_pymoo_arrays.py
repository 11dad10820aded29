"""The pymoo planners run pymoo's NSGA-II and GA over arrays: bit for bit what ``pymoo.optimize.minimize`` gives.

The reference below is one ``minimize`` run per state, seeded from the planner's stream as the planners draw it, on
a one-state pymoo problem: the pymoo planners' path before they ran over arrays. The plans are compared on states of
briefly trained models of the three tasks (cart-pole v1 at both critic learning rates, Palpation-v2 planning on
objectives 0, 1, 2), one state and a batch of them, fresh, warm-started and resumed searches; the algorithms
themselves on problems with many ties (every tie-break draw of pymoo's tournaments and survival).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.individual import Individual
from pymoo.core.problem import Problem
from pymoo.optimize import minimize
from stable_baselines3.common.env_util import make_vec_env

from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs
from sb3_rlap.planners import MOP_PLANNERS, SOP_PLANNERS, PlanningModel, PlanResult
from sb3_rlap.planners.base import MultiObjectivePlanner, Planner, SingleObjectivePlanner
from sb3_rlap.planners.pymoo_arrays import Operators, best, crossover, crowding_distances, ga, mutate, nsga2, sample

th.set_num_threads(1)

POP, GENS = 50, 20


# --------------------------------------------------------------------------------------- the minimize reference
class OneState(Problem):
    """``-objectives(state, x)`` over ``[-1, 1]^d`` at one state ``obs`` ``(1, obs_dim)``."""

    def __init__(self, obs: th.Tensor, objectives, action_dim: int, n_obj: int) -> None:
        super().__init__(n_var=action_dim, n_obj=n_obj, xl=-1.0, xu=1.0, vtype=float)
        self.obs, self.objectives = obs, objectives

    def _evaluate(self, x, out, *args, **kwargs):
        actions = th.as_tensor(x, dtype=th.float32)
        with th.no_grad():
            values = self.objectives(self.obs.expand(len(actions), -1), actions)
        out["F"] = -values.reshape(len(actions), -1).double().numpy()


def minimize_plan(
    planner: Planner,
    obs: th.Tensor,
    model: PlanningModel,
    rng: np.random.Generator,
    initial: th.Tensor | None = None,
    n_offspring: int = 0,
) -> PlanResult:
    """The plan of one ``minimize`` run per state (``initial``: resumed from it for ``n_offspring`` generations)."""
    if isinstance(planner, MultiObjectivePlanner):
        objectives = planner.planning_objectives

        def values(states: th.Tensor, actions: th.Tensor) -> th.Tensor:
            return model.predict_rewards(states, actions)[:, objectives]

        n_obj, algorithm_class = len(objectives), NSGA2
    else:
        assert isinstance(planner, SingleObjectivePlanner)

        def values(states: th.Tensor, actions: th.Tensor) -> th.Tensor:
            return planner.fitness(states, actions, model)

        n_obj, algorithm_class = 1, GA
    actions, sizes, spreads, populations = [], [], [], []
    for i, state in enumerate(obs):
        problem = OneState(state[None], values, planner.action_dim, n_obj)
        if initial is not None:
            settings, n_gen = {"sampling": initial[i].double().numpy()}, n_offspring + 1
        else:
            settings, n_gen = {}, planner.n_generations  # pymoo's own sampling
        algorithm = algorithm_class(pop_size=planner.population_size, eliminate_duplicates=False, **settings)
        result = minimize(problem, algorithm, ("n_gen", n_gen), seed=int(rng.integers(2**31 - 1)))
        population = th.as_tensor(result.pop.get("X"), dtype=th.float32)[None]
        populations.append(population)
        if isinstance(planner, MultiObjectivePlanner):
            rank = th.as_tensor(result.pop.get("rank").astype(np.int64))[None]
            chosen, front_size, spread = planner.choose(state[None], population, rank, model)
            actions.append(chosen[0].numpy())
            sizes.append(int(front_size[0]))
            spreads.append(float(spread[0]))
        else:
            actions.append(np.asarray(result.X, dtype=np.float32).reshape(planner.action_dim))
            sizes.append(1)
    front_spreads = np.asarray(spreads) if spreads else None
    return PlanResult(np.asarray(actions, dtype=np.float32), np.asarray(sizes), th.cat(populations), front_spreads)


def assert_same_plan(ours: PlanResult, reference: PlanResult) -> None:
    assert ours.population is not None and reference.population is not None
    assert th.equal(ours.population, reference.population)
    np.testing.assert_array_equal(ours.actions, reference.actions)
    np.testing.assert_array_equal(ours.pareto_sizes, reference.pareto_sizes)
    if reference.front_spreads is None:
        assert ours.front_spreads is None
    else:
        assert ours.front_spreads is not None and ours.front_spreads.dtype == reference.front_spreads.dtype
        np.testing.assert_array_equal(ours.front_spreads, reference.front_spreads)


# ------------------------------------------------------------------------------------- briefly trained models
TASKS = {
    "cartpole-v1, critic lr 1e-3": ("sb3_rlap/MOCartPole-v1", {"learning_rate": 1e-3}),
    "cartpole-v1, critic lr 2.5e-5": ("sb3_rlap/MOCartPole-v1", {"learning_rate": 2.5e-5}),
    "palpation-v2": ("sb3_rlap/Palpation-v2", {}),
}


@pytest.fixture(scope="module", params=list(TASKS))
def task(request) -> tuple[RLAP_MOP, th.Tensor]:
    """RLAP-MOP with the package's settings for the task, 300 steps (100 of them trained; torch planner, to be
    quick), and 8 states it met, in its dangerous region first."""
    env_id, overrides = TASKS[request.param]
    action_dim = int(np.prod(gym.make(env_id).action_space.shape or ()))
    kwargs, extra = model_kwargs(load_hyperparams("rlap_mop", env_id), action_dim)
    kwargs.update(overrides, planner="torch", seed=0, device="cpu")
    env = make_vec_env(env_id, n_envs=1, seed=0, wrapper_class=extra.get("env_wrapper"))
    model = RLAP_MOP(extra["policy"], env, **kwargs)
    model.learn(300)
    seen = model.replay_buffer.observations[: model.replay_buffer.pos, 0]
    order = np.argsort(~model.danger_region(seen), kind="stable")
    return model, th.as_tensor(seen[order[:8]], dtype=th.float32)


def planner_of(model: RLAP_MOP, kind: str) -> Planner:
    """The task's planner settings (the trained model's torch planner), on the pymoo planner of ``kind``."""
    settings = model.planner
    assert isinstance(settings, MultiObjectivePlanner)
    if kind == "mop":
        return MOP_PLANNERS["pymoo"](
            action_dim=settings.action_dim,
            population_size=POP,
            n_generations=GENS,
            planning_objectives=settings.planning_objectives,
            primary_objective=settings.primary_objective,
            n_candidates=settings.n_candidates,
            selection=settings.selection,
            objective_weights=settings.objective_weights,
        )
    return SOP_PLANNERS["pymoo"](settings.action_dim, POP, GENS, settings.objective_weights)


@pytest.mark.parametrize("kind", ["mop", "sop"])
@pytest.mark.parametrize("batch", [1, 8])
def test_fresh_plans_are_minimizes(task, kind, batch):
    model, states = task
    planner, obs = planner_of(model, kind), states[:batch]
    ours = planner.plan(obs, model.planning_model, np.random.default_rng(11))
    assert_same_plan(ours, minimize_plan(planner, obs, model.planning_model, np.random.default_rng(11)))


@pytest.mark.parametrize("kind", ["mop", "sop"])
@pytest.mark.parametrize("n_generations", [0, 1, 5])
def test_resumed_plans_are_minimizes(task, kind, n_generations):
    model, states = task
    planner, states = planner_of(model, kind), states[:3]
    previous = planner.plan(states, model.planning_model, np.random.default_rng(5)).population
    assert previous is not None
    moved = states + 0.01  # the next step's states
    ours = planner.resume(moved, model.planning_model, np.random.default_rng(6), previous, n_generations)
    reference = minimize_plan(planner, moved, model.planning_model, np.random.default_rng(6), previous, n_generations)
    assert_same_plan(ours, reference)


# ------------------------------------------------------------------------------------------ the algorithms
class Quantised(Problem):
    """Objectives on a coarse grid of the decisions: many equal objective values, so many tied tournaments,
    duplicate crowding distances and split fronts with ties (all of pymoo's tie-break draws)."""

    def __init__(self, n_obj: int, n_var: int = 2) -> None:
        super().__init__(n_var=n_var, n_obj=n_obj, xl=-1.0, xu=1.0)

    def values(self, x: np.ndarray) -> np.ndarray:
        grid = np.round(4 * x) / 4
        columns = [grid[:, 0] ** 2 + grid[:, 1], (grid[:, 0] - 0.5) ** 2 - grid[:, 1], np.abs(grid).sum(axis=1)]
        return np.stack(columns[: self.n_obj], axis=1)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = self.values(x)


@pytest.mark.parametrize("algorithm_class, n_obj", [(NSGA2, 2), (NSGA2, 3), (GA, 1)])
@pytest.mark.parametrize("pop_size, n_gen", [(12, 15), (7, 6), (50, 1), (4, 40)])
def test_the_array_algorithms_are_pymoos(algorithm_class, n_obj, pop_size, n_gen):
    """Final decisions and objectives in float64, equal to ``minimize``'s: with ties, an odd population, one
    generation, and (population 4, two matings) generations in which no mating crosses."""
    problem = Quantised(n_obj)
    seeds = [1, 2, 3]
    operators = Operators.of(algorithm_class(pop_size=pop_size, eliminate_duplicates=False), problem)
    random_states = [np.random.default_rng(seed) for seed in seeds]
    start = sample(operators, pop_size, random_states)
    run = nsga2 if algorithm_class is NSGA2 else ga
    front = run(
        operators, lambda X: problem.values(X.reshape(-1, 2)).reshape(*X.shape[:2], -1), start, n_gen, random_states
    )
    for i, seed in enumerate(seeds):
        result = minimize(
            problem, algorithm_class(pop_size=pop_size, eliminate_duplicates=False), ("n_gen", n_gen), seed=seed
        )
        np.testing.assert_array_equal(front.X[i], result.pop.get("X"))
        np.testing.assert_array_equal(front.F[i], result.pop.get("F"))
        if algorithm_class is NSGA2:
            np.testing.assert_array_equal(front.rank[i], result.pop.get("rank"))
            np.testing.assert_array_equal(front.crowding[i], result.pop.get("crowding"))
        else:
            np.testing.assert_array_equal(best(front)[i], result.X)


@pytest.mark.parametrize("n_obj", [1, 2, 3])
def test_crowding_distances_of_many_fronts_are_pymoos_front_by_front(n_obj):
    """Fronts of one to twelve individuals, ties, duplicates and constant objectives: each front's distances are
    pymoo's ``"cd"`` crowding function's, bit for bit."""
    crowding = NSGA2().survival.crowding_func
    rng = np.random.default_rng(n_obj)
    sizes = np.array([1, 2, 3, 12, 5, 2, 7, 4])
    values = np.round(4 * rng.standard_normal((sizes.sum(), n_obj))) / 4
    values[sizes[:3].sum() : sizes[:4].sum(), 0] = 0.5  # one front with a constant objective
    starts = np.cumsum(sizes) - sizes
    expected = np.concatenate([crowding.do(values[s : s + n], n_remove=0) for s, n in zip(starts, sizes)])
    np.testing.assert_array_equal(crowding_distances(values, sizes), expected)


def test_crossover_and_mutation_are_pymoos_do():
    """SBX and PM over a batch of three searches, each with its generator: pymoo's ``Crossover.do`` and
    ``Mutation.do`` on ``Population`` objects, search after search, with parents equal in some variables (which do
    not cross) and matings that do not cross."""
    problem = Quantised(2, n_var=3)
    algorithm = NSGA2(pop_size=10, eliminate_duplicates=False)
    operators = Operators.of(algorithm, problem)
    rng = np.random.default_rng(0)
    parents = rng.uniform(-1, 1, size=(3, 2, 9, 3))
    parents[:, 1, :4, 1] = parents[:, 0, :4, 1]
    offspring = crossover(operators, parents, [np.random.default_rng(seed) for seed in range(3)])
    mutated = mutate(operators, offspring.reshape(3, 18, 3), [np.random.default_rng(seed + 9) for seed in range(3)])
    for i in range(3):
        matings = [[Individual(X=x0), Individual(X=x1)] for x0, x1 in zip(parents[i, 0], parents[i, 1])]
        pop = algorithm.mating.crossover.do(problem, matings, random_state=np.random.default_rng(i))
        np.testing.assert_array_equal(offspring[i].reshape(18, 3), pop.get("X"))
        pop = algorithm.mating.mutation.do(problem, pop, random_state=np.random.default_rng(i + 9))
        np.testing.assert_array_equal(mutated[i], pop.get("X"))
