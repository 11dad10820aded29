"""pymoo backend: NSGA-II (RLAP-MOP) and a single-objective GA (RLAP-SOP), pymoo's algorithms over arrays.

A plan runs pymoo's ``NSGA2`` or ``GA`` (duplicate elimination off: on a continuous box duplicates are rare and
pymoo's check costs a large share of a plan) once per state, all the batch's searches together, on arrays
(:mod:`sb3_rlap.planners.pymoo_arrays`): pymoo's operators and random draws without its per-generation
``Population`` objects. Each state's search draws from its own generator, seeded from the planner's ``rng`` as a
``pymoo.optimize.minimize(problem, algorithm, ("n_gen", n), seed=...)`` run per state would be, and its final
population is that run's bit for bit (``tests/test_pymoo_arrays.py``). Each state's :class:`ActionProblem`
evaluates its population, one forward pass of the reward model per state and generation as in a run per state (a
batch's rows need not come out of a matrix product with the bits they have alone), and the selection rule picks
each state's plan on its own for the same reason.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import torch as th
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.problem import Problem

from sb3_rlap.planners import pymoo_arrays
from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    PairFunction,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
)
from sb3_rlap.planners.pymoo_arrays import Front, Operators


class ActionProblem(Problem):
    """Minimise ``-objectives(state, x)`` over ``x`` in ``[-1, 1]^d`` for one fixed state.

    :param obs: the state, shape ``(1, obs_dim)``
    :param objectives: ``(N, obs_dim), (N, d) -> (N, k)`` values to maximise (or ``(N,)`` for one)
    :param n_obj: ``k``
    """

    def __init__(self, obs: th.Tensor, objectives: PairFunction, action_dim: int, n_obj: int) -> None:
        super().__init__(n_var=action_dim, n_obj=n_obj, xl=-1.0, xu=1.0, vtype=float)
        self.obs = obs
        self.objectives = objectives

    def _evaluate(self, x: np.ndarray, out: dict, *args, **kwargs) -> None:
        actions = th.as_tensor(x, dtype=th.float32, device=self.obs.device)
        with th.no_grad():
            values = self.objectives(self.obs.expand(len(actions), -1), actions)
        out["F"] = np.negative(values.reshape(len(actions), -1).cpu().numpy(), dtype=np.float64)


def _at_rows(
    predict: Callable[[th.Tensor], th.Tensor],
    values: Callable[[th.Tensor], th.Tensor],
    states: th.Tensor,
    actions: th.Tensor,
) -> th.Tensor:
    """An :class:`ActionProblem`'s objectives: ``values`` of ``predict(actions)``, the reward model at the rows of
    the problem's state that ``predict`` was built for (``states``)."""
    return values(predict(actions))


def _evaluator(problems: list[ActionProblem]) -> pymoo_arrays.Evaluate:
    """The searches' evaluation, ``(B, N, d)`` -> ``(B, N, k)``, by each state's problem."""

    def evaluate(X: np.ndarray) -> np.ndarray:
        values = np.empty((*X.shape[:2], problems[0].n_obj))
        for problem, x, row in zip(problems, X, values):
            out: dict = {}
            problem._evaluate(x, out)
            row[:] = out["F"]
        return values

    return evaluate


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(2**31 - 1))


def _resumed(population: th.Tensor, batch: int, population_size: int, action_dim: int) -> np.ndarray:
    """The populations to resume from as the searches' initial ones (evaluated as their first generation)."""
    if population.shape != (batch, population_size, action_dim):
        raise ValueError(
            f"populations to resume must have shape {(batch, population_size, action_dim)}, "
            f"got {tuple(population.shape)}"
        )
    return population.detach().cpu().double().numpy()


def _checked(n_generations: int) -> int:
    if n_generations < 0:
        raise ValueError(f"a resumed search runs n_generations >= 0 generations, got {n_generations}")
    return int(n_generations)


class _ArraySearches:
    """``plan`` and ``resume`` of a planner that runs a pymoo algorithm per state over arrays: a resumed search
    starts from the given populations and runs ``n_generations`` generations of offspring; ``_plan`` runs them."""

    population_size: int
    action_dim: int
    n_generations: int

    def plan(self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator) -> PlanResult:
        return self._plan(obs, model, rng)

    def resume(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, population: th.Tensor, n_generations: int
    ) -> PlanResult:
        initial = _resumed(population, len(obs), self.population_size, self.action_dim)
        return self._plan(obs, model, rng, initial, _checked(n_generations))

    def _search(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        values: Callable[[th.Tensor], th.Tensor],
        n_obj: int,
        algorithm: NSGA2 | GA,
        rng: np.random.Generator,
        initial: np.ndarray | None,
        n_offspring: int,
    ) -> Front:
        """The final populations of ``algorithm``'s run per state, maximising ``values`` ``(P, m) -> (P, n_obj)`` of
        the reward model's outputs, fresh (``initial`` ``None``: ``n_generations``) or resumed from ``initial``
        ``(B, P, d)`` for ``n_offspring`` generations of offspring."""
        problems = []
        for state in obs:
            # The state's features extracted once per search (PlanningModel.at_states: the same outputs).
            predict = model.at_states(state[None].expand(self.population_size, -1))
            objectives = functools.partial(_at_rows, predict, values)
            problems.append(ActionProblem(state[None], objectives, self.action_dim, n_obj))
        operators = Operators.of(algorithm, problems[0])
        # Each state's generator, seeded from rng state after state as one run per state seeds it.
        random_states = [np.random.default_rng(_seed(rng)) for _ in range(len(obs))]
        start = initial
        if start is None:
            start = pymoo_arrays.sample(operators, self.population_size, random_states)
        # pymoo counts the evaluated initial population as the first generation.
        n_gen = self.n_generations if initial is None else n_offspring + 1
        run = pymoo_arrays.nsga2 if isinstance(algorithm, NSGA2) else pymoo_arrays.ga
        return run(operators, _evaluator(problems), start, n_gen, random_states)

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        raise NotImplementedError


class PymooNSGA2Planner(_ArraySearches, MultiObjectivePlanner):
    """RLAP-MOP's planner on pymoo's ``NSGA2`` (see :class:`MultiObjectivePlanner`)."""

    def _front(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: np.ndarray | None,
        n_offspring: int,
    ) -> tuple[th.Tensor, th.Tensor]:
        objectives = self.planning_objectives
        every = objectives == list(range(len(self.objective_weights)))
        index = th.as_tensor(objectives, device=obs.device)

        def planning_values(outputs: th.Tensor) -> th.Tensor:
            return outputs if every else outputs.index_select(1, index)

        algorithm = NSGA2(pop_size=self.population_size, eliminate_duplicates=False, output=None)
        n_obj = len(self.planning_objectives)
        front = self._search(obs, model, planning_values, n_obj, algorithm, rng, initial, n_offspring)
        population = th.as_tensor(front.X, dtype=th.float32, device=obs.device)
        assert front.rank is not None
        return population, th.as_tensor(front.rank, device=obs.device)

    def search(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: th.Tensor | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Final populations ``(B, P, d)`` and their ranks ``(B, P)``, one NSGA-II run per state
        (as :meth:`plan` runs them, without the final selection; with ``initial`` as :meth:`resume` does)."""
        start = None if initial is None else _resumed(initial, len(obs), self.population_size, self.action_dim)
        return self._front(obs, model, rng, start, _checked(n_offspring))

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        population, rank = self._front(obs, model, rng, initial, n_offspring)
        actions, sizes, spreads = [], [], []
        # State by state (see the module's docstring): the critic's values of a batch's rows may differ in the last bit.
        for i in range(len(obs)):
            with th.no_grad():
                chosen, front_size, spread = self.choose(obs[i : i + 1], population[i : i + 1], rank[i : i + 1], model)
            actions.append(chosen[0].cpu().numpy())
            sizes.append(int(front_size[0]))
            spreads.append(float(spread[0]))
        return PlanResult(np.asarray(actions, dtype=np.float32), np.asarray(sizes), population, np.asarray(spreads))


class PymooGAPlanner(_ArraySearches, SingleObjectivePlanner):
    """RLAP-SOP's planner on pymoo's single-objective ``GA`` (see :class:`SingleObjectivePlanner`)."""

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        """One GA run per state, fresh or (``initial``: ``(B, P, d)``) resumed for ``n_offspring`` generations."""

        def weighted_sum(outputs: th.Tensor) -> th.Tensor:
            return self.weighted_sum(outputs, model)

        algorithm = GA(pop_size=self.population_size, eliminate_duplicates=False, output=None)
        front = self._search(obs, model, weighted_sum, 1, algorithm, rng, initial, n_offspring)
        # The GA's survivors, its best P (after a generation of offspring; else the resumed population).
        population = th.as_tensor(front.X, dtype=th.float32, device=obs.device)
        actions = pymoo_arrays.best(front).astype(np.float32)
        return PlanResult(actions, np.ones(len(obs), dtype=np.int64), population)
