"""torch backend: NSGA-II (RLAP-MOP) and a GA (RLAP-SOP) on tensors, for a batch of states per search.

A search evolves a population tensor of shape ``(B, P, d)`` for ``B`` states at once, on the device
of the observations (CPU or CUDA), with the operators and settings of pymoo's defaults:

- simulated binary crossover ``SBX(eta=15, prob=0.9)`` (pymoo's per-variable probability 0.5 and
  random exchange of the two children), polynomial mutation ``PM(eta=20)`` (each individual with
  probability 0.9, each of its variables with ``min(0.5, 1/d)``), clamping to ``[-1, 1]``;
- binary tournaments; NSGA-II's on ``(rank, crowding distance)`` (Deb's crowded comparison; pymoo
  compares the pair by domination first), the GA's on fitness;
- elitist ``(mu + lambda)`` survival: NSGA-II's non-dominated sorting and crowding distance per
  front (normalised per front as in pymoo), the GA's best-``P`` fitness;
- ``n_generations`` counted as pymoo counts them: the initial population is the first generation,
  so a search makes ``n_generations`` forward passes of the reward model, one per generation for
  the whole batch of ``B * P`` (state, action) pairs; the critic is evaluated once, at the final
  selection (:meth:`MultiObjectivePlanner.choose`);
- a resumed search (:meth:`~sb3_rlap.planners.base.Planner.resume`, RLAP's ``warm_generations``) takes
  given populations as its first generation, evaluated at the new states, and runs the given number
  of generations after it, its random numbers drawn as a fresh search's but for the initial population.

Why it is fast at these sizes: the cost is the number of tensor operations per generation, not
arithmetic, so each generation is a fixed, short sequence of batched operations (no Python loop
over states or individuals, no host synchronisation), the reward model's own kernels aside. A search writes each
generation into the same tensors (kept between plans of the same batch size), so the views and
scratch tensors of a generation are made once, not per generation. Survivors are kept sorted
by ``(rank, -crowding)``: a tournament between two positions is then won by the smaller position,
so all tournaments of a search are drawn before it starts. Non-dominated ranks come from one
domination matrix per generation, peeled front by front with one batched matrix-vector product
per front: ``max_fronts`` of them, exact ranks for the first ``max_fronts`` fronts; beyond them
individuals are ordered by their number of remaining dominators (exact for chains). That only
matters where fewer than ``P`` of the ``2 P`` parents and offspring lie in those fronts, a few
percent of the generations of the tests' problems; pymoo, too, stops ranking once the survivors
are known.

Random numbers: every state has its own stream, a ``torch.Generator`` on the observations' device
seeded from ``rng`` (one seed per state, drawn in state order), and a search draws all its random
numbers from it before the first generation. So a state gets the same random numbers whether it
is planned alone or in a batch (with the same ``rng``): a one-generation search is identical, and
longer ones are statistically equal but not bitwise -- CPU kernels round the tail of a tensor
differently from its vectorised body (``pow`` on a batch of 6 states vs 1), and such last-bit
differences can change later choices. CPU and CUDA generators differ too, so a search on CUDA is
statistically, not bitwise, equal to one on the CPU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th

from sb3_rlap.planners.base import (
    MultiObjectivePlanner,
    PlanningModel,
    PlanResult,
    SingleObjectivePlanner,
)

# pymoo's defaults for NSGA2 and GA: SBX(eta=15, prob=0.9, prob_var=0.5), PM(eta=20, prob=0.9).
SBX_ETA = 15.0
SBX_PROB = 0.9
SBX_PROB_VAR = 0.5
PM_ETA = 20.0
PM_PROB = 0.9
#: Fronts ranked exactly per generation (see the module docstring).
MAX_FRONTS = 6


def _offspring(n_generations: int) -> int:
    """``n_generations`` of :meth:`~sb3_rlap.planners.base.Planner.resume`, checked."""
    if n_generations < 0:
        raise ValueError(f"a resumed search runs n_generations >= 0 generations, got {n_generations}")
    return int(n_generations)


@dataclass
class _Generation:
    """Random inputs of one generation for ``B`` states (``M = ceil(P / 2)`` matings), all derived
    from uniform draws before the search; shapes are ready to broadcast in :func:`_offspring`."""

    parents: th.Tensor  # (B, 2M, d) long: population positions of the parents (tournament winners)
    sbx_u: th.Tensor  # (B, 1, M, d): SBX's uniform, shared by both children as in pymoo
    sbx_2u_1: th.Tensor  # (B, 1, M, d): 2 sbx_u - 1
    sbx_sign: th.Tensor  # (B, 2, M, d): s = +1 where the slot gets the lower child, else -1
    sbx_cross: th.Tensor  # (B, 1, M, d) bool: crossover of the mating and of the variable
    pm_sign: th.Tensor  # (B, P, d): the direction of the mutation
    pm_a: th.Tensor  # (B, P, d): |2 r - 1| where mutated, 0 elsewhere (0 leaves a variable as is)
    pm_1_a: th.Tensor  # (B, P, d): 1 - pm_a


class _TorchEvolution:
    """What the torch NSGA-II and GA share: per-state random streams and variation operators.

    Mixed into a :class:`~sb3_rlap.planners.base.Planner`, whose ``population_size``,
    ``n_generations`` and ``action_dim`` it uses.
    """

    batched = True
    population_size: int
    n_generations: int
    action_dim: int

    def _generators(self, device: th.device, count: int) -> list[th.Generator]:
        # Kept between plans: creating a generator costs more than re-seeding it.
        cache: dict[th.device, list[th.Generator]] = self.__dict__.setdefault("_generator_cache", {})
        generators = cache.setdefault(device, [])
        while len(generators) < count:
            generators.append(th.Generator(device=device))
        return generators[:count]

    def _draw(
        self,
        obs: th.Tensor,
        rng: np.random.Generator,
        initial: th.Tensor | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, list[_Generation]]:
        """The initial population ``(B, P, d)`` and every generation's random inputs, from one
        stream per state (seeds drawn in state order, so a batch plans as its states one by one).

        :param initial: populations ``(B, P, d)`` to resume from instead of drawing one, followed by ``n_offspring``
            generations; ``None``: a fresh search of
            ``n_generations``, its initial population counted as the first
        """
        batch, pop, dim = obs.shape[0], self.population_size, self.action_dim
        n_gen, matings = self.n_generations - 1 if initial is None else n_offspring, math.ceil(pop / 2)
        device, dtype = obs.device, th.float32
        # Per generation: tournaments, SBX (u, v per variable, w per mating), PM (v per variable, w).
        sizes = [2 * matings, matings * dim, matings * dim, matings, pop * dim, pop]
        per_gen = sum(sizes)
        if initial is not None and initial.shape != (batch, pop, dim):
            raise ValueError(f"populations to resume must have shape {(batch, pop, dim)}, got {tuple(initial.shape)}")
        n_drawn = pop * dim if initial is None else 0  # uniforms of the initial population
        uniform = th.empty(batch, n_drawn + n_gen * per_gen, device=device, dtype=dtype)
        seeds = rng.integers(0, 2**63 - 1, size=batch, dtype=np.int64)
        for row, (generator, seed) in enumerate(zip(self._generators(device, batch), seeds)):
            generator.manual_seed(int(seed))
            uniform[row].uniform_(generator=generator)

        if initial is None:
            population = uniform[:, : pop * dim].reshape(batch, pop, dim) * 2.0 - 1.0
        else:
            population = initial.to(device=device, dtype=dtype)
        if n_gen == 0:
            return population, []

        fields = uniform[:, n_drawn:].reshape(batch, n_gen, per_gen).split(sizes, dim=-1)
        tour, sbx_u, sbx_v, sbx_w, pm_v, pm_w = fields
        # Everything below is computed for all generations at once; a generation gets views.
        # Binary tournament on positions sorted best first: the smaller of two uniform positions
        # floor(P u1), floor(P u2) wins, i.e. floor(P min(u1, u2)), and min(u1, u2) ~ 1 - sqrt(u).
        positions = th.sqrt(tour).mul_(-pop).add_(pop).long().clamp_max_(pop - 1)
        parents = positions.unsqueeze(-1).expand(batch, n_gen, 2 * matings, dim)
        sbx_u = sbx_u.reshape(batch, n_gen, 1, matings, dim)
        sbx_v = sbx_v.reshape(batch, n_gen, 1, matings, dim)
        # Crossover of a variable: the mating crosses (prob 0.9) and the variable does (prob 0.5); its
        # children are exchanged with probability 0.5, decided by the same uniform given crossover.
        cross = (sbx_v < SBX_PROB_VAR) & (sbx_w.reshape(batch, n_gen, 1, matings, 1) < SBX_PROB)
        exchange = (sbx_v < SBX_PROB_VAR / 2).to(dtype).mul_(-2.0).add_(1.0)
        slot_sign = th.tensor([1.0, -1.0], device=device, dtype=dtype).view(1, 1, 2, 1, 1) * exchange
        # Mutation of a variable: the individual mutates (prob 0.9) and the variable does (prob
        # min(0.5, 1 / d)); given the latter, v / prob is a fresh uniform, pymoo's r: t = 2 r - 1.
        prob_var = min(0.5, 1.0 / dim)
        pm_v = pm_v.reshape(batch, n_gen, pop, dim)
        mutate = (pm_v < prob_var) & (pm_w.unsqueeze(-1) <= PM_PROB)
        pm_t = pm_v.mul(2.0 / prob_var).sub_(1.0)
        pm_sign = th.sign(pm_t)
        pm_a = pm_t.abs_().mul_(mutate)
        per_gen_inputs = (parents, sbx_u, 2.0 * sbx_u - 1.0, slot_sign, cross, pm_sign, pm_a, 1.0 - pm_a)
        return population, [_Generation(*views) for views in zip(*(t.unbind(1) for t in per_gen_inputs))]

    def _offspring(
        self, population: th.Tensor, gen: _Generation, half: th.Tensor, one: th.Tensor, two: th.Tensor
    ) -> th.Tensor:
        """SBX then PM on tournament winners: ``(B, P, d)`` sorted best first -> ``(B, P, d)``.

        Both operators are pymoo's formulas rewritten for the box ``[-1, 1]`` so that they need few
        operations (15 for SBX, 7 for PM, see the comments).
        """
        batch, pop, dim = population.shape
        parents = th.gather(population, 1, gen.parents).view(batch, 2, -1, dim)
        # SBX. With mid = (y1 + y2) / 2 and delta = y2 - y1, pymoo's spread factors are
        # beta = 1 + 2 (y1 + 1) / delta = 2 (1 + mid) / delta (lower child) and 2 (1 - mid) / delta
        # (upper), i.e. 2 (1 + s mid) / delta, and its children mid -+ betaq delta / 2.
        low, high = th.aminmax(parents, dim=1, keepdim=True)
        delta = high - low
        mid = th.add(low, delta, alpha=0.5)
        # beta >= 1 in exact arithmetic; fmax also turns 0 / 0 (equal parents on a bound) into 1.
        # Equal (or closer than float rounding) parents then get children mid -+ 0: pymoo leaves
        # parents closer than 1e-14 uncrossed.
        beta = th.fmax(th.addcmul(two, gen.sbx_sign, mid, value=2.0).div_(delta), one)
        # pymoo's betaq is (u alpha)^e where u alpha <= 1, else (1 / (2 - u alpha))^e, with
        # alpha = 2 - beta^-(eta + 1) and e = 1 / (eta + 1); with v = u alpha - 1 both branches are
        # (1 + v / (1 - max(v, 0)))^e.
        v = th.addcmul(gen.sbx_2u_1, gen.sbx_u, beta.pow_(-(SBX_ETA + 1.0)), value=-1.0)
        betaq = th.addcdiv(one, v, th.sub(one, v.clamp(min=0.0))).pow_(1.0 / (SBX_ETA + 1.0))
        children = th.addcmul(mid, gen.sbx_sign, betaq.mul_(delta), value=-0.5)
        crossed = th.where(gen.sbx_cross, children, parents).view(batch, -1, dim)[:, :pop]
        # PM. With t = 2 r - 1, pymoo's two branches are one: with a = |t| and s = sign(t),
        # y = x + 2 s (1 - (1 - a + a ((1 + s x) / 2)^(eta + 1))^(1 / (eta + 1))), and a = 0 leaves x as is.
        base = th.addcmul(half, gen.pm_sign, crossed, value=0.5).pow_(PM_ETA + 1.0)
        q = th.addcmul(gen.pm_1_a, gen.pm_a, base).pow_(1.0 / (PM_ETA + 1.0))
        return th.addcmul(crossed, gen.pm_sign, th.sub(one, q), value=2.0).clamp_(-1.0, 1.0)


def _views(values: th.Tensor, max_fronts: int, buffers: dict[str, th.Tensor]) -> dict[str, th.Tensor]:
    """The scratch tensors of :func:`_rank_and_crowding` for objectives ``values`` ``(B, k, N)``, and
    every view of them and of ``values`` that a call takes, made once: a caller that passes the same
    ``values`` tensor each generation (overwritten in place) then pays for no view or allocation."""
    if buffers.get("values") is values:
        return buffers
    batch, n_obj, size = values.shape
    n_sort = 1 if n_obj == 2 else n_obj
    new = values.new_empty
    if "domination" not in buffers:
        # Scalar operands as tensors: a Python number is wrapped and cast at every call.
        buffers["zero"], buffers["one"] = values.new_tensor(0.0), values.new_tensor(1.0)
        buffers["max_fronts"] = values.new_tensor(float(max_fronts))
        buffers["domination"] = new(batch, size, size)
        if n_obj > 1:
            buffers["high"] = new(batch, size, size)
        if n_obj > 2:
            buffers["scratch"] = new(batch, size, size)
        buffers["front"] = new(batch, 1, size)
        buffers["count"] = new(batch, 1, size)
        padded = values.new_full((batch, n_obj, size + 1), th.inf)
        # Views of it: inf, the inner gaps, and each point's left and right gap.
        buffers["inf"], buffers["inner"] = padded[..., :1], padded[..., 1:-1]
        buffers["left"], buffers["right"] = padded[..., :-1], padded[..., 1:]
        buffers["width"] = new(batch, n_obj, max_fronts + size)
        buffers["crowding"] = new(batch, n_sort if n_sort > 1 else 1, size)
        buffers["rank_float"] = new(batch, size)
        buffers["rank_index"] = values.new_empty(batch, size, dtype=th.long)
        buffers["low_high"] = new(2, batch, n_sort, 1)
        buffers["stride"] = new(batch, n_sort, 1)
        buffers["sort_key"] = new(batch, n_sort, size)
        buffers["sorted_key"] = new(batch, n_sort, size)
        buffers["order"] = values.new_empty(batch, n_sort, size, dtype=th.long)
        buffers["sorted_values"] = new(batch, n_obj, size)
        buffers["sorted_rank"] = values.new_empty(batch, n_sort, size, dtype=th.long)
        buffers["gap"] = new(batch, n_obj, size - 1)
        buffers["same_front"] = values.new_empty(batch, n_sort, size - 1, dtype=th.bool)
        buffers["inner_gap"] = new(batch, n_obj, size - 1)
        buffers["neighbours"] = new(batch, n_obj, size)
        buffers["front_width"] = new(batch, n_obj, size)
        buffers["distance_sum"] = new(batch, 1, size)
    buffers["values"] = values
    objectives = values.unbind(1)
    for i, objective in enumerate(objectives):
        buffers[f"rows{i}"], buffers[f"cols{i}"] = objective.unsqueeze(2), objective.unsqueeze(1)
    buffers["sort_values"] = values[:, :n_sort]
    buffers["rank_key"] = buffers["count"].squeeze(1)
    buffers["order_all"] = buffers["order"].expand(batch, n_obj, size)
    buffers["rank_rows"] = buffers["rank_index"].unsqueeze(1).expand(batch, n_sort, size)
    sorted_values, sorted_rank = buffers["sorted_values"], buffers["sorted_rank"]
    buffers["values_hi"], buffers["values_lo"] = sorted_values[..., 1:], sorted_values[..., :-1]
    buffers["rank_hi"], buffers["rank_lo"] = sorted_rank[..., 1:], sorted_rank[..., :-1]
    buffers["inner_rank"] = sorted_rank[..., :-1].expand(batch, n_obj, size - 1)
    buffers["rank_all"] = sorted_rank.expand(batch, n_obj, size)
    return buffers


def _rank_and_crowding(
    values: th.Tensor, max_fronts: int, buffers: dict[str, th.Tensor]
) -> tuple[th.Tensor, th.Tensor]:
    """Non-domination rank key and crowding distance for maximised objectives ``(B, k, N)``.

    :param buffers: scratch tensors reused between generations (allocated on first use, see
        :func:`_views`): the ``(B, N, N)`` ones are the largest of a generation, and fresh ones would
        cost page faults
    :return: the rank key ``rank - max_fronts`` as floats ``(B, N)`` (for ranks below
        ``max_fronts``; larger keys, ordered by remaining dominators, for the rest) and the
        crowding distance summed over objectives ``(B, N)`` (pymoo divides it by ``k``, which
        orders them the same); both are views of ``buffers``, overwritten by the next call
    """
    n_obj = values.shape[1]
    # Two objectives: a front sorted by the first is sorted by the second in reverse, one sort does.
    n_sort = 1 if n_obj == 2 else n_obj
    b = _views(values, max_fronts, buffers)
    # domination[b, i, j] = 1 where i dominates j: no objective worse, one better. With lo and hi
    # the smallest and largest of the k differences, that is sign(lo) + sign(hi) >= 1 (for k = 2,
    # sign(d1) + sign(d2) >= 1), computed in place in preallocated buffers.
    low = th.sub(b["rows0"], b["cols0"], out=b["domination"])
    if n_obj == 1:
        high = low
    elif n_obj == 2:
        high = th.sub(b["rows1"], b["cols1"], out=b["high"])
    else:
        high = b["high"].copy_(low)
        for i in range(1, n_obj):
            diff = th.sub(b[f"rows{i}"], b[f"cols{i}"], out=b["scratch"])
            th.minimum(low, diff, out=low)
            th.maximum(high, diff, out=high)
    domination = low.sign_().add_(high.sign_()).clamp_(0.0, 1.0)
    # Peel fronts: count[i] = dominators not yet peeled; a front is where it is 0. Members of the
    # k-th front are set to k - K < 0, which no later front changes (none dominates them), so that
    # count ends as a rank key: fronts 0..K-1 first, then the rest by their remaining dominators.
    count = th.sum(domination, dim=1, keepdim=True, out=b["count"])
    front = b["front"]
    for k in range(max_fronts):
        th.logical_not(count, out=front)  # count == 0, written as floats (eq would cast them)
        count.add_(front, alpha=k - max_fronts).baddbmm_(front, domination, alpha=-1.0)
    rank_key = b["rank_key"]
    # rank_key + max_fronts >= 0, as integers, to index per-front widths (read through b["rank_rows"])
    b["rank_index"].copy_(th.add(rank_key, b["max_fronts"], out=b["rank_float"]))

    # Crowding per front and objective: sort by (rank, value) -- fronts become contiguous runs --
    # and take the neighbours' gap over the front's width; a front's extremes get inf.
    low, high = b["low_high"].unbind(0)
    th.aminmax(b["sort_values"], dim=-1, keepdim=True, out=(low, high))
    stride = th.sub(high, low, out=b["stride"]).add_(b["one"])
    sort_key = th.addcmul(b["sort_values"], count, stride, out=b["sort_key"])
    th.sort(sort_key, dim=-1, out=(b["sorted_key"], b["order"]))
    th.gather(values, -1, b["order_all"], out=b["sorted_values"])
    th.gather(b["rank_rows"], -1, b["order"], out=b["sorted_rank"])
    gap = th.sub(b["values_hi"], b["values_lo"], out=b["gap"]).abs_()
    same_front = th.eq(b["rank_hi"], b["rank_lo"], out=b["same_front"])
    th.where(same_front, gap, b["inf"], out=b["inner"])
    neighbours = th.add(b["left"], b["right"], out=b["neighbours"])
    # A front's width is the sum of its inner gaps; starting at tiny avoids 0/0 for one-point fronts.
    inner_gap = th.where(same_front, gap, b["zero"], out=b["inner_gap"])
    width = b["width"].fill_(1e-30).scatter_add_(-1, b["inner_rank"], inner_gap)
    distance = neighbours.div_(th.gather(width, -1, b["rank_all"], out=b["front_width"]))
    if n_sort == 1:
        summed = th.sum(distance, dim=1, keepdim=True, out=b["distance_sum"])
        crowding = b["crowding"].scatter_(-1, b["order"], summed).squeeze(1)
    else:
        crowding = b["crowding"].scatter_(-1, b["order"], distance).sum(dim=1)
    return rank_key, crowding


class TorchNSGA2Planner(_TorchEvolution, MultiObjectivePlanner):
    """RLAP-MOP's planner as batched NSGA-II on torch tensors (see the module docstring).

    :param max_fronts: fronts ranked exactly per generation, one matrix-vector product each
        (other parameters: :class:`MultiObjectivePlanner`)
    """

    def __init__(self, *args: Any, max_fronts: int = MAX_FRONTS, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if max_fronts < 1:
            raise ValueError(f"max_fronts must be >= 1, got {max_fronts}")
        self.max_fronts = max_fronts

    def _workspace(self, values: th.Tensor, dim: int) -> dict:
        """Tensors a search of ``B`` states writes into, kept between plans (a few batch sizes)."""
        batch, n_obj, pop = values.shape
        cache: dict[tuple, dict] = self.__dict__.setdefault("_workspace_cache", {})
        cache_key = (values.device, batch, n_obj, pop, dim)
        if cache_key not in cache:
            if len(cache) >= 8:
                del cache[next(iter(cache))]
            device, f32 = values.device, th.float32  # the population's dtype
            w: dict = {
                c: th.tensor(v, device=device, dtype=f32) for c, v in (("half", 0.5), ("one", 1.0), ("two", 2.0))
            }
            w["initial"], w["merged_buffers"] = {}, {}
            w["merged"] = th.empty(batch, 2 * pop, dim, device=device, dtype=f32)
            w["merged_values"] = values.new_empty(batch, n_obj, 2 * pop)
            w["keys"] = values.new_empty(batch, 2 * pop)
            w["key"] = values.new_empty(batch, pop)
            w["index"] = index = values.new_empty(batch, pop, dtype=th.long)
            w["population_index"] = index.unsqueeze(-1).expand(batch, pop, dim)
            w["values_index"] = index.unsqueeze(1).expand(batch, n_obj, pop)
            w["population"] = th.empty(batch, pop, dim, device=device, dtype=f32)
            w["values"] = values.new_empty(batch, n_obj, pop)
            cache[cache_key] = w
        return cache[cache_key]

    def search(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: th.Tensor | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Run NSGA-II for every state of ``obs`` ``(B, obs_dim)``.

        :param initial: populations ``(B, P, d)`` to resume from, then ``n_offspring`` generations
            (:meth:`~sb3_rlap.planners.base.Planner.resume`); ``None``: a fresh search
        :return: the final populations ``(B, P, d)``, sorted by rank then crowding, and their
            non-domination ranks ``(B, P)`` (long) on the planning objectives
        """
        with th.inference_mode():
            population, gens = self._draw(obs, rng, initial, n_offspring)
            batch, pop, dim = population.shape
            predict = model.at_states(obs.repeat_interleave(pop, dim=0))
            objectives = self.planning_objectives
            select: th.Tensor | None = None

            def evaluate(actions: th.Tensor) -> th.Tensor:
                # (B, P, d) -> planning objectives (B, k, P), one forward pass for the whole batch
                out = predict(actions.reshape(batch * pop, dim))
                if select is not None:
                    out = out.index_select(1, select)
                return out.reshape(batch, pop, -1).transpose(1, 2)

            raw = predict(population.reshape(batch * pop, dim))
            if objectives != list(range(raw.shape[1])):
                select = th.as_tensor(objectives, device=raw.device)
                raw = raw.index_select(1, select)
            values = raw.reshape(batch, pop, -1).transpose(1, 2).contiguous()
            n_obj = values.shape[1]
            w = self._workspace(values, dim)
            half, one, two = w["half"], w["one"], w["two"]

            rank_key, crowding = _rank_and_crowding(values, self.max_fronts, w["initial"])
            # Survivors sorted by rank_key + 1 / (crowding + 2): by rank, then by larger crowding.
            key, index = th.addcdiv(rank_key, one, crowding.add_(two)).sort(dim=1)
            population = th.gather(population, 1, index.unsqueeze(-1).expand(batch, pop, dim))
            values = th.gather(values, 2, index.unsqueeze(1).expand(batch, n_obj, pop))
            # Each generation writes into the same tensors, so that the views of them are made once.
            merged, merged_values = w["merged"], w["merged_values"]
            for gen in gens:
                offspring = self._offspring(population, gen, half, one, two)
                th.cat((population, offspring), dim=1, out=merged)
                th.cat((values, evaluate(offspring)), dim=2, out=merged_values)
                rank_key, crowding = _rank_and_crowding(merged_values, self.max_fronts, w["merged_buffers"])
                keys = th.addcdiv(rank_key, one, crowding.add_(two), out=w["keys"])
                key = th.topk(keys, pop, dim=1, largest=False, out=(w["key"], w["index"]))[0]
                population = th.gather(merged, 1, w["population_index"], out=w["population"])
                values = th.gather(merged_values, 2, w["values_index"], out=w["values"])
            rank = key.floor().long() + self.max_fronts  # key = rank - max_fronts + a fraction
        # Normal tensors (not inference tensors), so that callers may use them with autograd on.
        return population.clone(), rank.clone()

    def plan(self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator) -> PlanResult:
        return self._result(obs, model, *self.search(obs, model, rng))

    def resume(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, population: th.Tensor, n_generations: int
    ) -> PlanResult:
        return self._result(obs, model, *self.search(obs, model, rng, population, _offspring(n_generations)))

    def _result(self, obs: th.Tensor, model: PlanningModel, population: th.Tensor, rank: th.Tensor) -> PlanResult:
        with th.no_grad():
            chosen, front_size, spread = self.choose(obs, population, rank, model)
        return PlanResult(
            chosen.cpu().numpy().astype(np.float32), front_size.cpu().numpy(), population, spread.cpu().numpy()
        )


class TorchGAPlanner(_TorchEvolution, SingleObjectivePlanner):
    """RLAP-SOP's planner as a batched GA on torch tensors: pymoo's GA operators, fitness
    :meth:`SingleObjectivePlanner.fitness`, elitist best-``P`` survival (see the module docstring)."""

    def search(
        self,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        initial: th.Tensor | None = None,
        n_offspring: int = 0,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Run the GA for every state of ``obs`` ``(B, obs_dim)``.

        :param initial: populations ``(B, P, d)`` to resume from, then ``n_offspring`` generations
            (:meth:`~sb3_rlap.planners.base.Planner.resume`); ``None``: a fresh search
        :return: the final populations ``(B, P, d)``, best first, and their fitness ``(B, P)``
        """
        with th.inference_mode():
            population, gens = self._draw(obs, rng, initial, n_offspring)
            batch, pop, dim = population.shape
            predict = model.at_states(obs.repeat_interleave(pop, dim=0))
            half, one, two = (obs.new_tensor(c, dtype=th.float32) for c in (0.5, 1.0, 2.0))

            def evaluate(actions: th.Tensor) -> th.Tensor:
                return self.weighted_sum(predict(actions.reshape(batch * pop, dim)), model).reshape(batch, pop)

            fitness, index = evaluate(population).sort(dim=1, descending=True)
            population = th.gather(population, 1, index.unsqueeze(-1).expand(batch, pop, dim))
            for gen in gens:
                offspring = self._offspring(population, gen, half, one, two)
                merged = th.cat((population, offspring), dim=1)
                fitness, index = th.cat((fitness, evaluate(offspring)), dim=1).topk(pop, dim=1)
                population = th.gather(merged, 1, index.unsqueeze(-1).expand(batch, pop, dim))
        return population.clone(), fitness.clone()

    def plan(self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator) -> PlanResult:
        return self._result(self.search(obs, model, rng)[0])

    def resume(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, population: th.Tensor, n_generations: int
    ) -> PlanResult:
        return self._result(self.search(obs, model, rng, population, _offspring(n_generations))[0])

    @staticmethod
    def _result(population: th.Tensor) -> PlanResult:
        actions = population[:, 0].cpu().numpy().astype(np.float32)
        return PlanResult(actions, np.ones(len(population), dtype=np.int64), population)
