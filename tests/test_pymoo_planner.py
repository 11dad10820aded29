"""The pymoo planners on problems with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sb3_rlap.planners import MOP_PLANNERS, SOP_PLANNERS, PlanningModel

A, B = -0.3, 0.5


def two_parabolas(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """Objectives -(x-a)^2 and -(x-b)^2: the Pareto set is [a, b]."""
    x = actions[:, 0]
    return th.stack([-((x - A) ** 2), -((x - B) ** 2)], dim=1)


MODEL = PlanningModel(
    predict_rewards=two_parabolas, to_rewards=lambda values: values, q_value=lambda obs, actions: -(actions[:, 0] ** 2)
)


def mop(selection: str = "q_then_primary", **kwargs):
    args = dict(
        action_dim=1,
        population_size=40,
        n_generations=25,
        planning_objectives=[0, 1],
        primary_objective=0,
        n_candidates=5,
        selection=selection,
        objective_weights=np.ones(2),
    )
    args.update(kwargs)
    return MOP_PLANNERS["pymoo"](**args)


def test_nsga2_front_lies_in_the_pareto_set():
    planner = mop()
    population, rank = planner.search(th.zeros(1, 3), MODEL, np.random.default_rng(0))
    front = population[0][rank[0] == 0, 0].numpy()
    assert len(front) >= 20
    assert front.min() >= A - 1e-2 and front.max() <= B + 1e-2
    assert front.max() - front.min() > 0.6 * (B - A)  # spread over the set, not collapsed


@pytest.mark.parametrize(
    ("selection", "expected", "tolerance"),
    [
        ("primary", A, 0.02),  # best first objective on the front
        ("q", 0.0, 0.03),  # Q = -x^2 peaks at 0, inside [a, b]
        # equal weights: the midpoint, or the front's member nearest it (pymoo's random streams differ by version: gaps
        # up to 0.037 at the versions CI tests)
        ("aggregate", (A + B) / 2, 0.05),
        ("q_then_primary", 0.0, 0.1),  # best-Q few, then the one nearest a
    ],
)
def test_mop_selection_rules_pick_the_expected_action(selection, expected, tolerance):
    result = mop(selection).plan(th.zeros(2, 3), MODEL, np.random.default_rng(1))
    assert result.actions.shape == (2, 1)
    np.testing.assert_allclose(result.actions[:, 0], expected, atol=tolerance)
    assert (result.pareto_sizes > 1).all()


def test_q_then_primary_leans_towards_primary_within_the_q_filter():
    result = mop("q_then_primary").plan(th.zeros(1, 3), MODEL, np.random.default_rng(2))
    assert A < result.actions[0, 0] <= 0.0  # never on the far side of the Q optimum from a


def test_sop_finds_the_weighted_optimum():
    weights = np.array([3.0, 1.0])
    planner = SOP_PLANNERS["pymoo"](action_dim=1, population_size=30, n_generations=30, objective_weights=weights)
    result = planner.plan(th.zeros(3, 2), MODEL, np.random.default_rng(0))
    np.testing.assert_allclose(result.actions[:, 0], (3 * A + B) / 4, atol=0.02)


def test_same_rng_seed_same_plan():
    a = mop().plan(th.zeros(2, 3), MODEL, np.random.default_rng(7)).actions
    b = mop().plan(th.zeros(2, 3), MODEL, np.random.default_rng(7)).actions
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"population_size": 3}, "population_size"),
        ({"n_candidates": 41}, "n_candidates"),
        ({"selection": "best"}, "selection"),
    ],
)
def test_bad_planner_arguments_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        mop(**kwargs)
