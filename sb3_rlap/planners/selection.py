"""Rules that pick the executed action from a planner's final population (paper Fig. 6).

All rules are batched over states: inputs have a leading batch dimension ``B`` and a population
dimension ``P``. Only the first non-dominated front (``rank == 0``) is eligible, except for
``q_then_primary``, which takes the ``n`` best-Q members "non-dominated set first" (sorted by rank,
then by Q) so that it still has ``n`` candidates when the front is smaller than ``n``.
"""

from __future__ import annotations

import torch as th

SELECTION_RULES = ("q_then_primary", "q", "aggregate", "primary", "knee")


def validate_selection(selection: str) -> str:
    if selection not in SELECTION_RULES:
        raise ValueError(f"selection must be one of {SELECTION_RULES}, got {selection!r}")
    return selection


def _masked_argmax(values: th.Tensor, mask: th.Tensor) -> th.Tensor:
    return th.where(mask, values, th.full_like(values, -th.inf)).argmax(dim=1)


def select_candidates(
    selection: str,
    rewards: th.Tensor,
    q_values: th.Tensor,
    rank: th.Tensor,
    primary_objective: int,
    planning_objectives: list[int],
    objective_weights: th.Tensor,
    n_candidates: int,
) -> th.Tensor:
    """Index, per state, of the population member to execute.

    :param selection: one of ``SELECTION_RULES``:
        ``"q_then_primary"`` (paper default: the ``n_candidates`` highest-Q members, front first,
        then the one with the highest primary reward), ``"q"`` (highest Q on the front),
        ``"aggregate"`` (highest weighted reward sum on the front), ``"primary"`` (highest primary
        reward on the front), ``"knee"`` (the front's knee: the largest sum of planning objectives
        normalised to [0, 1] over the front, i.e. the point farthest beyond the hyperplane through
        the front's extreme points)
    :param rewards: predicted rewards of every objective, reward space, shape ``(B, P, m)``
    :param q_values: critic values, shape ``(B, P)``
    :param rank: non-domination rank on the planning objectives (0 = first front), shape ``(B, P)``
    :param primary_objective: index of the primary objective in ``m``
    :param planning_objectives: indices of the objectives the planner optimised
    :param objective_weights: weights of the ``aggregate`` rule, shape ``(m,)``
    :param n_candidates: the paper's ``n``
    :return: indices of shape ``(B,)``
    """
    front = rank == 0
    if selection == "q_then_primary":
        # Sort by Q descending, then (stably) by rank: the front first, best Q first within a front.
        by_q = th.argsort(q_values, dim=1, descending=True, stable=True)
        order = th.gather(by_q, 1, th.argsort(th.gather(rank, 1, by_q), dim=1, stable=True))
        top = order[:, :n_candidates]
        primary = th.gather(rewards[..., primary_objective], 1, top)
        return th.gather(top, 1, primary.argmax(dim=1, keepdim=True)).squeeze(1)
    if selection == "q":
        return _masked_argmax(q_values, front)
    if selection == "primary":
        return _masked_argmax(rewards[..., primary_objective], front)
    if selection == "aggregate":
        return _masked_argmax((rewards * objective_weights).sum(dim=-1), front)
    if selection == "knee":
        objectives = rewards[..., planning_objectives]
        inf = th.tensor(th.inf, dtype=objectives.dtype, device=objectives.device)
        low = th.where(front.unsqueeze(-1), objectives, inf).amin(dim=1, keepdim=True)
        high = th.where(front.unsqueeze(-1), objectives, -inf).amax(dim=1, keepdim=True)
        normalised = (objectives - low) / (high - low).clamp_min(1e-12)
        return _masked_argmax(normalised.sum(dim=-1), front)
    raise ValueError(f"selection must be one of {SELECTION_RULES}, got {selection!r}")
