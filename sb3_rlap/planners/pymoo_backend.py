"""pymoo backend: NSGA-II (RLAP-MOP) and a single-objective GA (RLAP-SOP), one state at a time.

Each plan is one ``pymoo.optimize.minimize`` run on a vectorised :class:`ActionProblem` that
evaluates the whole population with one forward pass of the reward model. Duplicate elimination
is off: on a continuous box duplicates are rare and pymoo's check costs a large share of a plan.

Per-call set-up kept small, without changing a single random draw or result: ``minimize`` runs
the freshly built algorithm itself (``copy_algorithm=False``: its default deep copy of a fresh
object costs time and changes nothing), without the progress output that pymoo deep-copies at every run and
prints only with ``verbose=True`` (``output=None``), and the "optimum" pymoo recomputes after every generation
(a non-dominated filter of the population, used only by ``result()`` under an ``n_gen``
termination) is computed once, after the last generation, and only where it is used (the GA's).
"""

from __future__ import annotations

import numpy as np
import torch as th
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.problem import Problem
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.optimize import minimize

from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    PairFunction,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
    initial_population,
)


class _NSGA2(NSGA2):
    """pymoo's ``NSGA2`` without the per-generation optimum (a non-dominated sort per generation, 6.7 % of a plan:
    ``benchmarks/private_api_speed.py``; pymoo has no public switch for it): the planner reads the final
    population."""

    def _set_optimum(self, **kwargs) -> None:
        pass


class _GA(GA):
    """pymoo's ``GA`` whose optimum is set once, by :func:`_best`, after the run."""

    def _set_optimum(self, **kwargs) -> None:
        pass


def _best(algorithm: _GA) -> np.ndarray:
    """The GA's result ``X`` as pymoo's ``minimize`` returns it, from the final population."""
    GA._set_optimum(algorithm)
    return algorithm.result().X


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
        out["F"] = -values.reshape(len(actions), -1).double().cpu().numpy()


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(2**31 - 1))


def _sampling(
    warm_start: th.Tensor | None, index: int, population_size: int, action_dim: int, rng: np.random.Generator
) -> np.ndarray | FloatRandomSampling:
    """pymoo's own uniform sampling, or an explicit warm-started initial population."""
    if warm_start is None:
        return FloatRandomSampling()
    return initial_population(warm_start[index].cpu().numpy(), population_size, action_dim, rng)


def _resumed(population: th.Tensor, batch: int, population_size: int, action_dim: int) -> np.ndarray:
    """The populations to resume from as pymoo's initial ones (it evaluates them as its first generation)."""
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


class _OneRunPerState:
    """``plan`` and ``resume`` of a planner that runs pymoo once per state: a resumed run starts from the given
    population (pymoo's sampling) and runs ``n_generations`` generations; ``_plan`` runs them."""

    population_size: int
    action_dim: int

    def plan(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, warm_start: th.Tensor | None = None
    ) -> PlanResult:
        return self._plan(obs, model, rng, warm_start)

    def resume(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, population: th.Tensor, n_generations: int
    ) -> PlanResult:
        initial = _resumed(population, len(obs), self.population_size, self.action_dim)
        return self._plan(obs, model, rng, None, initial, _checked(n_generations))

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        warm_start: th.Tensor | None,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        raise NotImplementedError


class PymooNSGA2Planner(_OneRunPerState, MultiObjectivePlanner):
    """RLAP-MOP's planner on pymoo's ``NSGA2`` (see :class:`MultiObjectivePlanner`)."""

    def _search_one(
        self,
        index: int,
        state: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        warm_start: th.Tensor | None,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, th.Tensor]:
        """One NSGA-II run for ``state`` ``(obs_dim,)``: final population ``(1, P, d)`` and ranks ``(1, P)``.

        :param initial: populations ``(B, P, d)`` to resume from (row ``index`` is this state's), then
            ``n_offspring`` generations; ``None``: a fresh search of ``n_generations``
        """
        objectives = self.planning_objectives

        def planning_values(states: th.Tensor, actions: th.Tensor) -> th.Tensor:
            return model.predict_rewards(states, actions)[:, objectives]

        problem = ActionProblem(state.unsqueeze(0), planning_values, self.action_dim, len(objectives))
        if initial is None:
            sampling = _sampling(warm_start, index, self.population_size, self.action_dim, rng)
            n_gen = self.n_generations
        else:
            # pymoo counts the evaluated initial population as the first generation.
            sampling, n_gen = initial[index], n_offspring + 1
        algorithm = _NSGA2(pop_size=self.population_size, sampling=sampling, eliminate_duplicates=False, output=None)
        termination = ("n_gen", n_gen)
        result = minimize(problem, algorithm, termination, copy_algorithm=False, seed=_seed(rng), verbose=False)
        population = th.as_tensor(result.pop.get("X"), dtype=th.float32, device=state.device).unsqueeze(0)
        rank = th.as_tensor(result.pop.get("rank").astype(np.int64), device=state.device).unsqueeze(0)
        return population, rank

    def search(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        warm_start: th.Tensor | None = None,
        initial: th.Tensor | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Final populations ``(B, P, d)`` and their ranks ``(B, P)``, one NSGA-II run per state
        (as :meth:`plan` runs them, without the final selection; with ``initial`` as :meth:`resume` does)."""
        start = None if initial is None else _resumed(initial, len(obs), self.population_size, self.action_dim)
        n_offspring = _checked(n_offspring)
        runs = [self._search_one(i, state, model, rng, warm_start, start, n_offspring) for i, state in enumerate(obs)]
        return th.cat([population for population, _ in runs]), th.cat([rank for _, rank in runs])

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        warm_start: th.Tensor | None,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        actions, sizes, spreads, populations = [], [], [], []
        for i, state in enumerate(obs):
            population, rank = self._search_one(i, state, model, rng, warm_start, initial, n_offspring)
            with th.no_grad():
                chosen, front_size, spread = self.choose(state.unsqueeze(0), population, rank, model)
            actions.append(chosen[0].cpu().numpy())
            sizes.append(int(front_size[0]))
            spreads.append(float(spread[0]))
            populations.append(population)
        return PlanResult(
            np.asarray(actions, dtype=np.float32), np.asarray(sizes), th.cat(populations), np.asarray(spreads)
        )


class PymooGAPlanner(_OneRunPerState, SingleObjectivePlanner):
    """RLAP-SOP's planner on pymoo's single-objective ``GA`` (see :class:`SingleObjectivePlanner`)."""

    def _plan(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        warm_start: th.Tensor | None,
        initial: np.ndarray | None = None,
        n_offspring: int = 0,
    ) -> PlanResult:
        """One GA run per state, fresh or (``initial``: ``(B, P, d)``) resumed for ``n_offspring`` generations."""

        def weighted_sum(states: th.Tensor, actions: th.Tensor) -> th.Tensor:
            return self.fitness(states, actions, model)

        actions, populations = [], []
        for i, state in enumerate(obs):
            problem = ActionProblem(state.unsqueeze(0), weighted_sum, self.action_dim, 1)
            if initial is None:
                sampling = _sampling(warm_start, i, self.population_size, self.action_dim, rng)
                n_gen = self.n_generations
            else:
                sampling, n_gen = initial[i], n_offspring + 1  # the evaluated initial population is pymoo's first
            algorithm = _GA(pop_size=self.population_size, sampling=sampling, eliminate_duplicates=False, output=None)
            minimize(problem, algorithm, ("n_gen", n_gen), copy_algorithm=False, seed=_seed(rng), verbose=False)
            actions.append(np.asarray(_best(algorithm), dtype=np.float32).reshape(self.action_dim))
            # The GA's survivors, its best P (after a generation of offspring; else the resumed population).
            populations.append(algorithm.pop.get("X"))
        population = th.as_tensor(np.asarray(populations), dtype=th.float32, device=obs.device)
        return PlanResult(np.asarray(actions, dtype=np.float32), np.ones(len(obs), dtype=np.int64), population)
