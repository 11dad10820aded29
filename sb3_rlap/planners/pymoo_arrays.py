"""pymoo's NSGA-II and GA over arrays: a batch of searches, one per state, without pymoo's per-generation objects.

pymoo's genetic algorithms hold their populations as ``Population`` / ``Individual`` objects, and most of a plan's
time goes to getting and setting their attributes, the tournament's loop over them and the evaluator. Here the same
algorithms run on plain arrays: the individuals of ``B`` searches are the rows of ``(B, P, d)`` decision arrays and
``(B, P, k)`` objective arrays (to minimise), and every step is pymoo's, in pymoo's order, drawing the same random
numbers from each search's generator: so each search equals ``pymoo.optimize.minimize``'s run of the algorithm
(without duplicate elimination) with that seed, bit for bit (``tests/test_pymoo_arrays.py``).

pymoo's own functions run where they cost no more over arrays: the sampling, the tournaments' random permutations,
the survival's non-dominated sorting and randomized argsort. The rest is pymoo's code written over the batch's
arrays: the tournaments and survivals pymoo runs over ``Individual`` objects; and SBX and PM (``Crossover.do`` /
``SBX._do`` / ``cross_sbx``, ``Mutation.do`` / ``PM._do`` / ``mut_pm``) and the crowding distance
(``calc_crowding_distance``), which pymoo runs one search (or one front) at a time: here their random draws come from
each search's generator in pymoo's order and their arithmetic, pymoo's expressions, runs on every search at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.base.genetic import GeneticAlgorithm
from pymoo.core.problem import Problem
from pymoo.core.sampling import Sampling
from pymoo.core.variable import get
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.util.misc import random_permutations
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from pymoo.util.randomized_argsort import randomized_argsort

#: ``(B, N, d)`` decisions -> ``(B, N, k)`` objectives to minimise.
Evaluate = Callable[[np.ndarray], np.ndarray]

#: ``cross_sbx``'s ``eps``: variables of two parents closer than this do not cross.
SBX_EPS = 1.0e-14


@dataclass(frozen=True)
class Operators:
    """The settings of a pymoo genetic algorithm's operators, read from an instance (e.g. ``NSGA2(pop_size=P)``).

    :param problem: the problem, for the sampling
    :param lower: the problem's lower bound, the same for every variable
    :param upper: its upper bound
    :param sampling: the algorithm's sampling
    :param cross_prob: ``Crossover.prob``, the probability that a mating crosses
    :param sbx: ``SBX``'s ``eta``, ``prob_var``, ``prob_exch``, ``prob_bin``
    :param mutation_prob: ``Mutation.prob``, the probability that an offspring is mutated
    :param pm: ``PM``'s ``eta`` and per-variable probability (``prob_var``, by default ``min(0.5, 1 / d)``)
    :param nds: the survival's non-dominated sorting (NSGA-II; ``None``: the GA's survival)
    """

    problem: Problem
    lower: float
    upper: float
    sampling: Sampling
    cross_prob: float
    sbx: tuple[float, float, float, float]
    mutation_prob: float
    pm: tuple[float, float]
    nds: NonDominatedSorting | None

    @classmethod
    def of(cls, algorithm: GeneticAlgorithm, problem: Problem) -> Operators:
        """The operators of ``algorithm``: SBX with two offspring, PM, and (NSGA-II) rank-and-crowding survival with
        NSGA-II's crowding distance, as ``NSGA2()`` and ``GA()`` build them, on a box with the same bounds for every
        variable.

        :raises ValueError: other operators, or bounds
        """
        crossover, mutation, survival = algorithm.mating.crossover, algorithm.mating.mutation, algorithm.survival
        nds = getattr(survival, "nds", None)
        crowding = getattr(getattr(survival, "crowding_func", None), "function", None)
        if not (isinstance(crossover, SBX) and crossover.n_offsprings == 2 and isinstance(mutation, PM)):
            raise ValueError("pymoo_arrays runs SBX with two offspring and PM")
        if mutation.at_least_once or (nds is not None and crowding is not calc_crowding_distance):
            raise ValueError("pymoo_arrays runs PM without at_least_once and NSGA-II's crowding distance")
        lower, upper = np.unique(problem.xl), np.unique(problem.xu)
        if len(lower) != 1 or len(upper) != 1 or not lower[0] < upper[0]:
            raise ValueError("pymoo_arrays runs on a box with the same lower < upper bound for every variable")
        sbx = tuple(float(get(v)) for v in (crossover.eta, crossover.prob_var, crossover.prob_exch, crossover.prob_bin))
        pm = (float(get(mutation.eta)), float(mutation.get_prob_var(problem)))
        return cls(
            problem,
            float(lower[0]),
            float(upper[0]),
            algorithm.initialization.sampling,
            float(get(crossover.prob)),
            sbx,  # type: ignore[arg-type]
            float(get(mutation.prob)),
            pm,
            nds,
        )


def sample(operators: Operators, n_samples: int, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """Each search's initial population ``(B, n_samples, d)``, drawn by the algorithm's sampling."""
    sampling = operators.sampling
    return np.stack([sampling._do(operators.problem, n_samples, random_state=rs) for rs in random_states])


def _gather(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[i, index[i]]`` for each search ``i``: ``(B, N, ...)`` by ``(B, M)`` -> ``(B, M, ...)``."""
    return values[np.arange(len(values))[:, None], index]


def _pairs(n_matings: int, n_pop: int, random_states: Sequence[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
    """``TournamentSelection``'s competitors for ``n_matings`` matings of two parents, binary tournaments: each
    search's random permutations of its population, in pairs ``a`` against ``b``, each ``(B, 2 n_matings)``."""
    n_random = n_matings * 2 * 2
    n_perms = math.ceil(n_random / n_pop)
    competitors = np.empty((len(random_states), n_random), dtype=np.int64)
    for row, rs in zip(competitors, random_states):
        row[:] = random_permutations(n_perms, n_pop, random_state=rs)[:n_random]
    pairs = competitors.reshape(len(random_states), -1, 2)
    return pairs[..., 0], pairs[..., 1]


def _winners(
    a: np.ndarray, b: np.ndarray, a_wins: np.ndarray, b_wins: np.ndarray, random_states: Sequence[np.random.Generator]
) -> np.ndarray:
    """The tournaments' winners, as parents ``(B, n_matings, 2)``: ``a`` or ``b`` where one wins, else pymoo's
    ``compare(..., return_random_if_equal=True)`` draw, tournament after tournament, from the search's generator."""
    winners = np.where(a_wins, a, b)
    ties = ~(a_wins | b_wins)
    for i, (count, rs) in enumerate(zip(ties.sum(axis=1), random_states)):
        if count:
            # compare()'s random_state.choice([a, b]) draws integers(0, 2), tie after tie: the same draws as
            # integers(0, 2, size=count).
            tied = ties[i]
            winners[i, tied] = np.where(rs.integers(2, size=count) == 0, a[i, tied], b[i, tied])
    return winners.reshape(len(winners), -1, 2)


def dominance_and_crowding_tournament(
    F: np.ndarray, crowding: np.ndarray, n_matings: int, random_states: Sequence[np.random.Generator]
) -> np.ndarray:
    """NSGA-II's parents ``(B, n_matings, 2)``: ``nsga2.binary_tournament`` with its ``comp_by_dom_and_crowding``
    (no constraints): the dominating individual wins, else the one of larger crowding distance, else a draw."""
    a, b = _pairs(n_matings, F.shape[1], random_states)
    rows = np.arange(len(F))[:, None]
    f_a, f_b = F[rows, a], F[rows, b]
    a_better, b_better = (f_a < f_b).any(axis=-1), (f_b < f_a).any(axis=-1)
    # Dominator.get_relation: one dominates where it is better in some objective and the other in none.
    decided = a_better != b_better
    cd_a, cd_b = crowding[rows, a], crowding[rows, b]
    a_wins = np.where(decided, a_better, cd_a > cd_b)
    b_wins = np.where(decided, b_better, cd_a < cd_b)
    return _winners(a, b, a_wins, b_wins, random_states)


def fitness_tournament(F: np.ndarray, n_matings: int, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """The GA's parents ``(B, n_matings, 2)``: ``ga.comp_by_cv_and_fitness`` (no constraints): the smaller objective
    wins, else a draw."""
    a, b = _pairs(n_matings, F.shape[1], random_states)
    f_a, f_b = _gather(F[..., 0], a), _gather(F[..., 0], b)
    return _winners(a, b, f_a < f_b, f_a > f_b, random_states)


def _clip(values: np.ndarray, lower: float, upper: float) -> None:
    """Values below ``lower`` set to it, above ``upper`` to it, in place (NaN kept): pymoo's bound repairs."""
    np.minimum(np.maximum(values, lower, out=values), upper, out=values)


def _betaq(beta: np.ndarray, exponent: np.ndarray, root: np.ndarray, rand: np.ndarray) -> np.ndarray:
    """``cross_sbx``'s ``calc_betaq`` for both children at once (``beta`` ``(2, n)``; ``exponent``: ``-(eta + 1)``,
    ``root``: ``1 / (eta + 1)``, ``rand`` ``(n,)``): the spread factor of each crossed variable, by pymoo's
    expressions on the same values (``1 / alpha`` and ``rand * alpha`` taken once)."""
    alpha = 2.0 - np.power(beta, exponent)
    inverse, scaled = 1.0 / alpha, rand * alpha
    below = np.where(rand > inverse, np.power((1.0 / (2.0 - scaled)), root), 0.0)  # 0 where neither holds (NaN)
    return np.where(rand <= inverse, np.power(scaled, root), below)


def crossover(operators: Operators, parents: np.ndarray, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """``Crossover.do`` with SBX (``SBX._do``, ``cross_sbx``) of each search's matings: parents ``(B, 2, M, d)`` ->
    offspring ``(B, 2, M, d)`` (pymoo's ``(2, M, d)`` per search: the first children, then the second)."""
    eta_value, prob_var, prob_exch, prob_bin_value = operators.sbx
    lower, upper = operators.lower, operators.upper
    batch, _, n_matings, n_var = parents.shape
    first, second = parents[:, 0], parents[:, 1]
    mating_draws = np.empty((batch, n_matings))
    prob_bin = np.full((batch, n_matings, 1), prob_bin_value)
    cross = np.ones((batch, n_matings, n_var))
    for i, rs in enumerate(random_states):
        rs.random(out=mating_draws[i])
        if (mating_draws[i] < operators.cross_prob).any():  # else Crossover.do runs no SBX, and draws nothing more
            prob_bin[i][rs.random((n_matings, 1)) > prob_exch] = 0.0
            rs.random(out=cross[i])
    mates = mating_draws < operators.cross_prob
    # A variable crosses with probability prob_var, unless its parents' values are too close.
    crossing = (cross < prob_var) & ~(np.abs(first - second) <= SBX_EPS)
    counts = crossing.reshape(batch, -1).sum(axis=1)
    draws = [(rs.random(count), rs.random(count)) for count, rs in zip(counts, random_states)]
    # cross_sbx's arithmetic, on the crossed variables of every search.
    p1, p2 = first[crossing], second[crossing]
    sm = p1 < p2
    y1, y2 = np.where(sm, p1, p2), np.where(sm, p2, p1)
    eta = np.full(len(p1), eta_value)
    exponent, root = -(eta + 1.0), (1.0 / (eta + 1.0))
    rand = np.concatenate([u for u, _ in draws])
    delta = y2 - y1
    beta = np.empty((2, len(delta)))
    beta[0], beta[1] = 1.0 + (2.0 * (y1 - lower) / delta), 1.0 + (2.0 * (upper - y2) / delta)
    betaq = _betaq(beta, exponent, root, rand)
    c1 = 0.5 * ((y1 + y2) - betaq[0] * delta)
    c2 = 0.5 * ((y1 + y2) + betaq[1] * delta)
    child1, child2 = np.where(sm, c1, c2), np.where(sm, c2, c1)
    exchange = np.concatenate([v for _, v in draws]) < prob_bin.repeat(n_var, axis=2)[crossing]
    swap = np.bitwise_xor(exchange, p1 > p2)
    crossed = parents.copy()
    crossed[:, 0][crossing] = np.where(swap, child2, child1)
    crossed[:, 1][crossing] = np.where(swap, child1, child2)
    _clip(crossed, lower, upper)  # repair_clamp
    # A mating that does not cross passes its parents on as they are.
    return np.where(mates[:, None, :, None], crossed, parents)


def mutate(operators: Operators, X: np.ndarray, random_states: Sequence[np.random.Generator]) -> np.ndarray:
    """``Mutation.do`` with PM (``PM._do``, ``mut_pm``) of each search's offspring ``X`` ``(B, N, d)``."""
    eta_value, prob_var = operators.pm
    lower, upper = operators.lower, operators.upper
    batch, n, _ = X.shape
    variable_draws, picked = np.empty(X.shape), np.empty((batch, n))
    for i, rs in enumerate(random_states):
        rs.random(out=variable_draws[i])  # mut_binomial
    mut = variable_draws < prob_var
    counts = mut.reshape(batch, -1).sum(axis=1)
    rand = np.concatenate([rs.random(count) for count, rs in zip(counts, random_states)])
    for i, rs in enumerate(random_states):
        rs.random(out=picked[i])  # Mutation.do: which offspring take their mutated values
    # mut_pm's arithmetic, on the mutated variables of every search.
    values = X[mut]
    eta = np.full(len(values), eta_value)
    delta1 = (values - lower) / (upper - lower)
    delta2 = (upper - values) / (upper - lower)
    power = eta + 1.0
    mut_pow = 1.0 / power
    with np.errstate(invalid="ignore"):
        xy = 1.0 - delta1
        val = 2.0 * rand + (1.0 - 2.0 * rand) * (np.power(xy, power))
        d_below = np.power(val, mut_pow) - 1.0
        xy = 1.0 - delta2
        val = 2.0 * (1.0 - rand) + 2.0 * (rand - 0.5) * (np.power(xy, power))
        d_above = 1.0 - (np.power(val, mut_pow))
    deltaq = np.where(rand <= 0.5, d_below, d_above)
    mutated = X.copy()
    mutated[mut] = values + deltaq * (upper - lower)
    _clip(mutated, lower, upper)  # mut_pm's bounds, then set_to_bounds_if_outside
    return np.where((picked <= operators.mutation_prob)[..., None], mutated, X)


def mate(
    operators: Operators,
    X: np.ndarray,
    parents: np.ndarray,
    n_offspring: int,
    random_states: Sequence[np.random.Generator],
) -> np.ndarray:
    """``Mating``'s offspring ``(B, n_offspring, d)`` of the populations ``X`` ``(B, P, d)`` and the selected parents
    ``(B, M, 2)``: crossover, then mutation of all ``2 M`` offspring; ``InfillCriterion`` keeps the first
    ``n_offspring``."""
    batch, n_matings, _ = parents.shape
    pairs = _gather(X, parents.reshape(batch, -1)).reshape(batch, n_matings, 2, -1).swapaxes(1, 2)
    offspring = crossover(operators, pairs, random_states).reshape(batch, 2 * n_matings, -1)
    return mutate(operators, offspring, random_states)[:, :n_offspring]


def crowding_distances(values: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """pymoo's crowding distance (``calc_crowding_distance``, NSGA-II's ``"cd"`` crowding function) of many fronts at
    once, bit for bit: ``values`` ``(n, k)`` holds the fronts' objectives, front after front, each in the order the
    non-dominated sorting gave it, ``sizes`` the fronts' lengths; returns each individual's distance ``(n,)``.

    pymoo computes it front by front; here every front's objectives are sorted in one stable sort (by front, then by
    value: each front's members in pymoo's merge-sort order) and the same arithmetic runs on all of them.
    """
    n_obj = values.shape[1]
    columns = np.arange(n_obj)
    segment = np.arange(len(sizes)).repeat(sizes)
    by_value = values.argsort(axis=0, kind="stable")
    order = by_value[segment[by_value].argsort(axis=0, kind="stable"), columns]
    ordered = values[order, columns]
    bounds = sizes.cumsum()
    starts, ends = bounds - sizes, bounds - 1
    # Within each front, pymoo's vstack([F, inf]) - vstack([-inf, F]), divided by the front's range (NaN if 0).
    below, above = np.empty_like(ordered), np.empty_like(ordered)
    below[1:], above[:-1] = ordered[:-1], ordered[1:]
    below[starts], above[ends] = -np.inf, np.inf
    norm = (ordered[ends] - ordered[starts])[segment]
    norm[norm == 0] = np.nan
    # pymoo sets the NaN quotients to 0; the others are >= 0, so fmax(q, 0) does the same.
    both = np.empty_like(ordered)
    both[order, columns] = np.fmax((ordered - below) / norm, 0.0) + np.fmax((above - ordered) / norm, 0.0)
    distance = both.sum(axis=1) / n_obj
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
    nds: NonDominatedSorting,
    X: np.ndarray,
    F: np.ndarray,
    n_survive: int,
    random_states: Sequence[np.random.Generator],
) -> Front:
    """``RankAndCrowding._do`` (no constraints) of each search's individuals ``X`` ``(B, N, d)``, ``F`` ``(B, N, k)``:
    the fronts of the survival's non-dominated sorting, whole, until the one that does not fit, whose most crowded
    individuals survive (ties broken by the survival's randomized argsort: a permutation of the front drawn from
    the search's generator); the survivors in pymoo's order, with their ranks and crowding distances."""
    batch, n, _ = F.shape
    n_survive = min(n_survive, n)
    fronts = [nds.do(values, n_stop_if_ranked=n_survive) for values in F]
    members = [np.concatenate(search) for search in fronts]
    sizes = np.array([len(front) for search in fronts for front in search])
    distances = crowding_distances(np.concatenate([values[m] for values, m in zip(F, members)]), sizes)
    index = np.empty((batch, n_survive), dtype=np.int64)
    rank = np.empty((batch, n_survive), dtype=np.int64)
    crowding = np.empty((batch, n_survive))
    start, first = 0, 0
    for i, (ranked, rs) in enumerate(zip(members, random_states)):
        front_sizes = sizes[first : first + len(fronts[i])]
        first += len(front_sizes)
        ranks = np.arange(len(front_sizes)).repeat(front_sizes)
        distance = distances[start : start + len(ranked)]
        start += len(ranked)
        kept = slice(n_survive)
        if len(ranked) > n_survive:
            last = len(ranked) - front_sizes[-1]
            order = randomized_argsort(distance[last:], order="descending", method="numpy", random_state=rs)
            kept = np.concatenate((np.arange(last), last + order[: n_survive - last]))  # type: ignore[assignment]
        index[i], rank[i], crowding[i] = ranked[kept], ranks[kept], distance[kept]
    return Front(_gather(X, index), _gather(F, index), rank, crowding)


def nsga2(
    operators: Operators,
    evaluate: Evaluate,
    X: np.ndarray,
    n_gen: int,
    random_states: Sequence[np.random.Generator],
) -> Front:
    """pymoo's ``NSGA2`` run of ``n_gen`` generations (pymoo's count: the initial population ``X`` ``(B, P, d)``,
    evaluated and ranked, is the first) for each search, with its generator; returns the final populations."""
    nds = operators.nds
    if nds is None:
        raise ValueError("NSGA-II needs the operators of an algorithm with rank-and-crowding survival")
    pop_size = X.shape[1]
    n_matings = math.ceil(pop_size / 2)
    # NSGA2 ranks the initial population (advance_after_initial_infill): one front after another, no draw.
    front = rank_and_crowding(nds, X, evaluate(X), pop_size, random_states)
    for _ in range(n_gen - 1):
        assert front.crowding is not None
        parents = dominance_and_crowding_tournament(front.F, front.crowding, n_matings, random_states)
        offspring = mate(operators, front.X, parents, pop_size, random_states)
        merged_X = np.concatenate((front.X, offspring), axis=1)
        merged_F = np.concatenate((front.F, evaluate(offspring)), axis=1)
        front = rank_and_crowding(nds, merged_X, merged_F, pop_size, random_states)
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
