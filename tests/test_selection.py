"""Every selection rule picks what it should on hand-made candidate sets."""

from __future__ import annotations

import pytest
import torch as th

from sb3_rlap.planners.selection import SELECTION_RULES, select_candidates, validate_selection

# Five candidates, two planning objectives (both also the reward), primary = objective 0.
REWARDS = th.tensor([[[0.9, 0.1], [0.7, 0.6], [0.5, 0.8], [0.1, 0.95], [0.2, 0.2]]])
Q = th.tensor([[1.0, 3.0, 5.0, 4.0, 9.0]])
RANK = th.tensor([[0, 0, 0, 0, 1]])  # candidate 4 is dominated
WEIGHTS = th.ones(2)


def pick(rule: str, n: int = 2, weights: th.Tensor = WEIGHTS) -> int:
    return int(select_candidates(rule, REWARDS, Q, RANK, 0, [0, 1], weights, n)[0])


def test_q_then_primary_takes_top_q_on_the_front_then_primary():
    # Front's top-2 by Q: candidates 2 (Q 5) and 3 (Q 4); higher primary is 2. The dominated
    # candidate 4 has the best Q overall but the front comes first.
    assert pick("q_then_primary", n=2) == 2
    # n = 1: just the front's best Q.
    assert pick("q_then_primary", n=1) == 2
    # n larger than the front: the whole front plus the next front, then primary -> candidate 0.
    assert pick("q_then_primary", n=5) == 0


def test_q_rule_ignores_dominated_members():
    assert pick("q") == 2


def test_primary_rule():
    assert pick("primary") == 0


def test_aggregate_rule_uses_weights():
    assert pick("aggregate") == 1  # 1.3 is the largest sum on the front
    assert pick("aggregate", weights=th.tensor([0.0, 1.0])) == 3


def test_knee_rule_prefers_the_balanced_point():
    # Normalised over the front: candidate 1 -> (0.75, 0.59) has the largest sum.
    assert pick("knee") == 1


def test_rules_are_batched_independently():
    rewards = th.cat([REWARDS, REWARDS.flip(-1)])
    q = th.cat([Q, Q])
    rank = th.cat([RANK, RANK])
    index = select_candidates("primary", rewards, q, rank, 0, [0, 1], WEIGHTS, 2)
    assert index.tolist() == [0, 3]


def test_unknown_rule_is_rejected_with_the_choices():
    with pytest.raises(ValueError, match="q_then_primary"):
        validate_selection("best")
    assert set(SELECTION_RULES) == {"q_then_primary", "q", "aggregate", "primary", "knee"}
