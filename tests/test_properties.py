"""Property-based tests (hypothesis) of the dangerous-region test and the selection rules."""

from __future__ import annotations

import numpy as np
import torch as th
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sb3_rlap.common.danger_region import DangerRegion
from sb3_rlap.planners.selection import SELECTION_RULES, select_candidates

finite = st.floats(-1e3, 1e3, allow_nan=False)


@st.composite
def bounds_and_obs(draw):
    dim = draw(st.integers(1, 6))
    low = draw(arrays(np.float64, dim, elements=finite))
    width = draw(arrays(np.float64, dim, elements=st.floats(1e-3, 1e3)))
    high = low + width
    unbounded = draw(arrays(np.bool_, dim))
    if unbounded.all():
        unbounded[draw(st.integers(0, dim - 1))] = False
    low[unbounded], high[unbounded] = -np.inf, np.inf
    obs = draw(arrays(np.float64, (draw(st.integers(1, 8)), dim), elements=st.floats(-3e3, 3e3)))
    return np.stack([low, high]), obs, unbounded


@settings(max_examples=200, deadline=None)
@given(bounds_and_obs(), st.floats(1e-3, 1.0))
def test_danger_matches_the_definition(case, fraction):
    bounds, obs, unbounded = case
    danger = DangerRegion(bounds, fraction)(obs)
    expected = np.zeros(len(obs), dtype=bool)
    for i in np.flatnonzero(~unbounded):
        centre, half = (bounds[0, i] + bounds[1, i]) / 2, (bounds[1, i] - bounds[0, i]) / 2
        expected |= np.abs(obs[:, i] - centre) > fraction * half
    np.testing.assert_array_equal(danger, expected)
    # Unbounded dimensions never matter: moving them anywhere changes nothing.
    moved = obs.copy()
    moved[:, unbounded] = 1e12
    np.testing.assert_array_equal(DangerRegion(bounds, fraction)(moved), danger)


@settings(max_examples=100, deadline=None)
@given(bounds_and_obs(), st.floats(1e-3, 0.999))
def test_a_larger_fraction_never_plans_more(case, fraction):
    bounds, obs, _ = case
    narrow = DangerRegion(bounds, fraction)(obs)
    wide = DangerRegion(bounds, min(1.0, fraction + 0.001))(obs)
    assert not (wide & ~narrow).any()


@st.composite
def candidate_sets(draw):
    batch, pop, m = draw(st.integers(1, 3)), draw(st.integers(1, 12)), draw(st.integers(1, 4))
    values = st.floats(-10, 10, allow_nan=False, width=32)
    rewards = th.tensor(draw(arrays(np.float32, (batch, pop, m), elements=values)))
    q = th.tensor(draw(arrays(np.float32, (batch, pop), elements=values)))
    rank = th.tensor(draw(arrays(np.int64, (batch, pop), elements=st.integers(0, 3))))
    rank[:, draw(st.integers(0, pop - 1))] = 0  # every population has a first front
    n = draw(st.integers(1, pop))
    primary = draw(st.integers(0, m - 1))
    return rewards, q, rank, n, primary


@settings(max_examples=150, deadline=None)
@given(candidate_sets(), st.sampled_from(SELECTION_RULES))
def test_every_rule_picks_a_valid_member(case, rule):
    rewards, q, rank, n, primary = case
    m = rewards.shape[-1]
    index = select_candidates(rule, rewards, q, rank, primary, list(range(m)), th.ones(m), n)
    assert index.shape == (rewards.shape[0],)
    assert ((index >= 0) & (index < rewards.shape[1])).all()
    chosen_rank = th.gather(rank, 1, index[:, None]).squeeze(1)
    if rule != "q_then_primary":
        assert (chosen_rank == 0).all()  # only the first front is eligible


@settings(max_examples=150, deadline=None)
@given(candidate_sets())
def test_q_then_primary_is_the_best_primary_among_the_front_first_top_n(case):
    rewards, q, rank, n, primary = case
    m = rewards.shape[-1]
    index = select_candidates("q_then_primary", rewards, q, rank, primary, list(range(m)), th.ones(m), n)
    for b in range(rewards.shape[0]):
        order = sorted(range(rewards.shape[1]), key=lambda i: (int(rank[b, i]), -float(q[b, i])))
        top = order[:n]
        best = max(float(rewards[b, i, primary]) for i in top)
        assert int(index[b]) in top
        assert float(rewards[b, index[b], primary]) == best


@settings(max_examples=150, deadline=None)
@given(candidate_sets())
def test_q_and_primary_rules_are_front_argmaxes(case):
    rewards, q, rank, n, primary = case
    m = rewards.shape[-1]
    for rule, values in (("q", q), ("primary", rewards[..., primary])):
        index = select_candidates(rule, rewards, q, rank, primary, list(range(m)), th.ones(m), n)
        for b in range(rewards.shape[0]):
            front = rank[b] == 0
            assert float(values[b, index[b]]) == float(values[b][front].max())
