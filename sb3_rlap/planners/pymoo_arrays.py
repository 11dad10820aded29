"""pymoo's NSGA-II and GA over arrays: a batch of searches, one per state, without pymoo's per-generation objects.

pymoo's genetic algorithms hold their populations as ``Population`` / ``Individual`` objects, and most of a plan's
time goes to getting and setting their attributes, the tournament's loop over them and the evaluator. Here the same
algorithms run on plain arrays: the individuals of ``B`` searches are the rows of ``(B, P, d)`` decision arrays and
``(B, P, k)`` objective arrays (to minimise). Every operator is the algorithm's own where pymoo's takes arrays (its
sampling, SBX and PM operators' ``_do``, the survival's non-dominated sorting, crowding function and randomized
argsort); the loops pymoo runs over ``Individual`` objects (the binary tournaments, ``Crossover.do``'s copy of the
parents that do not cross, ``Mutation.do``'s choice of the mutated offspring, the survivals) are written over arrays
here, and draw the same random numbers from each search's generator in the same order. So each search equals
``pymoo.optimize.minimize``'s run of the algorithm (without duplicate elimination) with that seed, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.base.genetic import GeneticAlgorithm
from pymoo.core.crossover import Crossover
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.core.sampling import Sampling
from pymoo.core.variable import get
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.util.misc import random_permutations
from pymoo.util.randomized_argsort import randomized_argsort

#: ``(B, N, d)`` decisions -> ``(B, N, k)`` objectives to minimise.
Evaluate = Callable[[np.ndarray], np.ndarray]


@dataclass
class Operators:
    """The operators of a pymoo genetic algorithm, as an instance built with the planner's settings holds them.

    :param problem: the problem the operators read the bounds of (``xl``, ``xu``, ``n_var``)
    """

    problem: Problem
    sampling: Sampling
    crossover: Crossover
    mutation: Mutation
    survival: object

    @classmethod
    def of(cls, algorithm: GeneticAlgorithm, problem: Problem) -> Operators:
        """The operators of ``algorithm`` (e.g. ``NSGA2(pop_size=P)``)."""
        mating = algorithm.mating
        return cls(problem, algorithm.initialization.sampling, mating.crossover, mating.mutation, algorithm.survival)


def sample(operators: Operators, n_samples: int, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """Each search's initial population ``(B, n_samples, d)``, drawn by the algorithm's sampling."""
    sampling = operators.sampling
    return np.stack([sampling._do(operators.problem, n_samples, random_state=rs) for rs in random_states])


def _pairs(n_matings: int, n_pop: int, random_states: Sequence[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
    """``TournamentSelection``'s competitors for ``n_matings`` matings of two parents, binary tournaments: each
    search's random permutations of its population, in pairs ``a`` against ``b``, each ``(B, 2 n_matings)``."""
    n_random = n_matings * 2 * 2
    n_perms = math.ceil(n_random / n_pop)
    pairs = np.stack([random_permutations(n_perms, n_pop, random_state=rs)[:n_random] for rs in random_states])
    pairs = pairs.reshape(len(random_states), -1, 2)
    return pairs[..., 0], pairs[..., 1]


def _winners(
    a: np.ndarray,
    b: np.ndarray,
    a_wins: np.ndarray,
    b_wins: np.ndarray,
    random_states: Sequence[np.random.Generator],
) -> np.ndarray:
    """The tournaments' winners, as parents ``(B, n_matings, 2)``: ``a`` or ``b`` where one wins, else pymoo's
    ``compare(..., return_random_if_equal=True)`` draw, tournament after tournament, from the search's generator."""
    winners = np.where(a_wins, a, b)
    for row, column in zip(*np.nonzero(~a_wins & ~b_wins)):
        # compare()'s random_state.choice([a, b]) draws integers(0, 2): the same draw, without building an array.
        if random_states[row].integers(2) == 0:
            winners[row, column] = a[row, column]
    return winners.reshape(len(winners), -1, 2)


def _gather(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[i, index[i]]`` for each search ``i``: ``(B, N, ...)`` by ``(B, M)`` -> ``(B, M, ...)``."""
    return values[np.arange(len(values))[:, None], index]


def dominance_and_crowding_tournament(
    F: np.ndarray, crowding: np.ndarray, n_matings: int, random_states: Sequence[np.random.Generator]
) -> np.ndarray:
    """NSGA-II's parents ``(B, n_matings, 2)``: ``nsga2.binary_tournament`` with its ``comp_by_dom_and_crowding``
    (no constraints): the dominating individual wins, else the one of larger crowding distance, else a draw."""
    a, b = _pairs(n_matings, F.shape[1], random_states)
    f_a, f_b = _gather(F, a), _gather(F, b)
    # Dominator.get_relation: better in one objective and worse in none.
    a_better, b_better = (f_a < f_b).any(axis=-1), (f_b < f_a).any(axis=-1)
    a_dominates, b_dominates = a_better & ~b_better, b_better & ~a_better
    undecided = ~a_dominates & ~b_dominates
    cd_a, cd_b = _gather(crowding, a), _gather(crowding, b)
    a_wins = a_dominates | (undecided & (cd_a > cd_b))
    b_wins = b_dominates | (undecided & (cd_a < cd_b))
    return _winners(a, b, a_wins, b_wins, random_states)


def fitness_tournament(F: np.ndarray, n_matings: int, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """The GA's parents ``(B, n_matings, 2)``: ``ga.comp_by_cv_and_fitness`` (no constraints): the smaller objective
    wins, else a draw."""
    a, b = _pairs(n_matings, F.shape[1], random_states)
    f_a, f_b = _gather(F[..., 0], a), _gather(F[..., 0], b)
    return _winners(a, b, f_a < f_b, f_a > f_b, random_states)


def _cross(operators: Operators, parents: np.ndarray, rs: np.random.Generator) -> np.ndarray:
    """``Crossover.do`` for one search: parents ``(2, n_matings, d)`` -> offspring ``(2 n_matings, d)``."""
    crossover = operators.crossover
    n_matings = parents.shape[1]
    cross = rs.random(n_matings) < get(crossover.prob, size=n_matings)
    offspring = np.empty_like(parents)
    if np.any(cross):
        crossed = crossover._do(operators.problem, parents, random_state=rs)
        offspring[:, cross] = crossed[:, cross]
    # Two offspring of two parents: a mating that does not cross passes its parents on as they are (no draw).
    offspring[:, ~cross] = parents[:, ~cross]
    return offspring.reshape(-1, parents.shape[-1])


def _mutate(operators: Operators, offspring: np.ndarray, rs: np.random.Generator) -> np.ndarray:
    """``Mutation.do`` for one search's offspring ``(N, d)``: the mutated rows replace those it picks."""
    mutation = operators.mutation
    mutated = mutation._do(operators.problem, offspring, random_state=rs)
    picked = rs.random(size=len(offspring)) <= get(mutation.prob, size=len(offspring))
    offspring[picked] = mutated[picked]
    return offspring


def mate(
    operators: Operators,
    X: np.ndarray,
    parents: np.ndarray,
    n_offspring: int,
    random_states: Sequence[np.random.Generator],
) -> np.ndarray:
    """``Mating``'s offspring ``(B, n_offspring, d)`` of the populations ``X`` ``(B, P, d)`` and the selected parents
    ``(B, n_matings, 2)``: crossover, then mutation, of each search in turn (its draws in pymoo's order)."""
    offspring = []
    for population, pairs, rs in zip(X, parents, random_states):
        crossed = _cross(operators, np.swapaxes(population[pairs], 0, 1), rs)
        # Mating mutates every offspring of the matings; InfillCriterion then keeps the first n_offspring.
        offspring.append(_mutate(operators, crossed, rs)[:n_offspring])
    return np.stack(offspring)


def crowding_distances(values: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """pymoo's crowding distance (``calc_crowding_distance``, NSGA-II's ``"cd"`` crowding function) of many fronts at
    once, bit for bit: ``values`` ``(n, k)`` holds the fronts' objectives, front after front, each in the order the
    non-dominated sorting gave it, ``sizes`` the fronts' lengths; returns each individual's distance ``(n,)``.

    pymoo computes it front by front; here every front's objectives are sorted in one stable sort (by front, then by
    value: each front's members in pymoo's merge-sort order) and the same arithmetic runs on all of them.
    """
    n_obj = values.shape[1]
    columns = np.arange(n_obj)
    segment = np.repeat(np.arange(len(sizes)), sizes)
    by_value = np.argsort(values, axis=0, kind="stable")
    order = by_value[np.argsort(segment[by_value], axis=0, kind="stable"), columns]
    ordered = values[order, columns]
    ends = np.cumsum(sizes) - 1
    starts = ends - sizes + 1
    # Within each front, pymoo's vstack([F, inf]) - vstack([-inf, F]), divided by the front's range (NaN if 0).
    below, above = np.roll(ordered, 1, axis=0), np.roll(ordered, -1, axis=0)
    below[starts], above[ends] = -np.inf, np.inf
    norm = (ordered[ends] - ordered[starts])[segment]
    norm[norm == 0] = np.nan
    to_last, to_next = (ordered - below) / norm, (above - ordered) / norm
    to_last[np.isnan(to_last)] = 0.0
    to_next[np.isnan(to_next)] = 0.0
    both = np.empty_like(ordered)
    both[order, columns] = to_last + to_next
    distance = np.sum(both, axis=1) / n_obj
    distance[(sizes <= 2)[segment]] = np.inf  # FunctionalDiversity: fronts of one or two individuals
    return distance


@dataclass
class Front:
    """The populations of ``B`` searches after a survival: decisions ``(B, P, d)``, objectives ``(B, P, k)``, and
    (NSGA-II) the non-domination rank and crowding distance of each individual ``(B, P)``."""

    X: np.ndarray
    F: np.ndarray
    rank: np.ndarray | None = None
    crowding: np.ndarray | None = None


def rank_and_crowding(
    survival: RankAndCrowding,
    X: np.ndarray,
    F: np.ndarray,
    n_survive: int,
    random_states: Sequence[np.random.Generator],
) -> Front:
    """``RankAndCrowding._do`` (no constraints) of each search's individuals ``X`` ``(B, N, d)``, ``F`` ``(B, N, k)``:
    the fronts of the survival's non-dominated sorting, whole, until the one that does not fit, whose most crowded
    individuals survive (ties broken by the survival's randomized argsort: a permutation of the front drawn from
    the search's generator); the survivors in pymoo's order, with their ranks and crowding distances."""
    n_survive = min(n_survive, F.shape[1])
    fronts = [survival.nds.do(values.astype(float, copy=False), n_stop_if_ranked=n_survive) for values in F]
    members = [np.concatenate(search) for search in fronts]
    sizes = np.array([len(front) for search in fronts for front in search])
    distances = crowding_distances(np.concatenate([values[m] for values, m in zip(F, members)]), sizes)
    picks, ranks, crowdings = [], [], []
    start = 0
    for search, ranked, rs in zip(fronts, members, random_states):
        crowding = distances[start : start + len(ranked)]
        start += len(ranked)
        rank = np.repeat(np.arange(len(search)), [len(front) for front in search])
        kept = np.arange(len(ranked))
        if len(ranked) > n_survive:
            last = len(ranked) - len(search[-1])
            order = randomized_argsort(crowding[last:], order="descending", method="numpy", random_state=rs)
            kept = np.concatenate((kept[:last], last + order[: n_survive - last]))
        picks.append(ranked[kept])
        ranks.append(rank[kept])
        crowdings.append(crowding[kept])
    index = np.stack(picks)
    return Front(_gather(X, index), _gather(F, index), np.stack(ranks), np.stack(crowdings))


def nsga2(
    operators: Operators,
    evaluate: Evaluate,
    X: np.ndarray,
    n_gen: int,
    random_states: Sequence[np.random.Generator],
) -> Front:
    """pymoo's ``NSGA2`` run of ``n_gen`` generations (pymoo's count: the initial population ``X`` ``(B, P, d)``,
    evaluated and ranked, is the first) for each search, with its generator; returns the final populations."""
    pop_size = X.shape[1]
    n_matings = math.ceil(pop_size / 2)
    # NSGA2 ranks the initial population (advance_after_initial_infill): one front after another, no draw.
    front = rank_and_crowding(operators.survival, X, evaluate(X), pop_size, random_states)  # type: ignore[arg-type]
    for _ in range(n_gen - 1):
        assert front.crowding is not None
        parents = dominance_and_crowding_tournament(front.F, front.crowding, n_matings, random_states)
        offspring = mate(operators, front.X, parents, pop_size, random_states)
        merged_X = np.concatenate((front.X, offspring), axis=1)
        merged_F = np.concatenate((front.F, evaluate(offspring)), axis=1)
        front = rank_and_crowding(operators.survival, merged_X, merged_F, pop_size, random_states)  # type: ignore[arg-type]
    return front


def ga(
    operators: Operators,
    evaluate: Evaluate,
    X: np.ndarray,
    n_gen: int,
    random_states: Sequence[np.random.Generator],
) -> Front:
    """pymoo's single-objective ``GA`` run of ``n_gen`` generations (the evaluated initial population ``X``
    ``(B, P, d)`` the first, kept in its order) for each search, with its generator; returns the final populations.

    The GA's survival (``FitnessSurvival``, no constraints) keeps the ``P`` best of parents and offspring, sorted by
    the objective, ties in their merged order (a stable sort)."""
    pop_size = X.shape[1]
    n_matings = math.ceil(pop_size / 2)
    front = Front(X, evaluate(X))
    for _ in range(n_gen - 1):
        parents = fitness_tournament(front.F, n_matings, random_states)
        offspring = mate(operators, front.X, parents, pop_size, random_states)
        merged_X = np.concatenate((front.X, offspring), axis=1)
        merged_F = np.concatenate((front.F, evaluate(offspring)), axis=1)
        index = np.argsort(merged_F[..., 0], axis=1, kind="stable")[:, :pop_size]
        front = Front(_gather(merged_X, index), _gather(merged_F, index))
    return front


def best(front: Front) -> np.ndarray:
    """The GA's result ``X`` per search ``(B, d)``: pymoo's optimum, the first individual of least objective."""
    return _gather(front.X, np.argmin(front.F[..., 0], axis=1)[:, None])[:, 0]
