"""Shared fixtures: tiny, seeded RLAP configurations that keep every test fast."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.noise import NormalActionNoise

th.set_num_threads(1)

CARTPOLE = "sb3_rlap/MOCartPole-v0"


#: The planner's settings, which tiny_kwargs takes as overrides and passes in planner_kwargs.
PLANNER_KEYS = (
    "population_size",
    "n_generations",
    "n_candidates",
    "selection",
    "planning_objectives",
    "primary_objective",
    "objective_weights",
    "warm_generations",
)


#: Arguments the library no longer takes (the record names them, with the commit that ran them).
REMOVED_ARGUMENTS = (
    "execute_plans",
    "trust_region",
    "plan_acceptance",
    "acceptance_margin",
    "imitation_filter",
    "warm_start",
    "trust_threshold",
    "trust_estimate",
    "trust_unestimated",
    "trust_exit_threshold",
    "trust_window",
    "trust_freq",
    "planner_backend",
    "planner_class",
    "gate_imitation",
)


def tiny_kwargs(**overrides):
    """Constructor arguments for a fast run that still plans often on the cart-pole (the planner's settings among
    ``overrides`` go into ``planner_kwargs``)."""
    planner_kwargs = dict(population_size=8, n_generations=3)
    planner_kwargs.update((key, overrides.pop(key)) for key in PLANNER_KEYS if key in overrides)
    planner_kwargs.update(overrides.pop("planner_kwargs", {}))
    kwargs = dict(
        learning_starts=50,
        batch_size=32,
        buffer_size=2000,
        planner_kwargs=planner_kwargs,
        planned_batch_size=16,
        msd_coef_growth=0.05,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        # The paper's algorithm (the default, named so that these tests of its mechanics, every plan executed and
        # imitated, do not depend on it); planning="guarded" is tested in tests/test_planning_guards.py.
        planning="paper",
    )
    kwargs.update(overrides)
    return kwargs


#: The arguments of tiny_kwargs that only RLAP takes.
RLAP_ONLY = ("planner_kwargs", "planned_batch_size", "msd_coef_growth", "planning")


def tiny_base_kwargs(**overrides):
    """tiny_kwargs for an SB3 base algorithm (no planner arguments)."""
    kwargs = {key: value for key, value in tiny_kwargs().items() if key not in RLAP_ONLY}
    kwargs.update(overrides)
    return kwargs


@pytest.fixture
def tiny():
    return tiny_kwargs
