"""RLAP-MOP on the palpation task: it learns with the planner called on rF, rn, r_alpha only, and plans at inference."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.noise import NormalActionNoise

import sb3_rlap.planners.pymoo_backend as pymoo_backend
from sb3_rlap import RLAP_MOP
from tests.conftest import tiny_kwargs

PALPATION = "sb3_rlap/Palpation-v0"
PLANNING_OBJECTIVES = [0, 1, 2]  # rF, rn, r_alpha; ra (index 3) only enters the critic's reward


def actor_params(model: RLAP_MOP) -> th.Tensor:
    return th.cat([p.detach().flatten() for p in model.actor.parameters()])


@pytest.fixture(scope="module")
def trained():
    """RLAP-MOP after 300 palpation steps, with every NSGA-II problem the planner built recorded.

    The default danger_fraction (0.8) is kept: early, noisy policies drift sideways and tilt, and cross 80 % of the
    dn / d_alpha bounds (4 mm, 13.8 deg) within a few steps, so the planner runs dozens of times in 300 steps.
    """
    holder: dict = {"problems": []}

    class SpyProblem(pymoo_backend.ActionProblem):
        """Records ``n_obj`` and checks each evaluation against the reward model's own outputs."""

        def __init__(self, obs, objectives, action_dim, n_obj):
            super().__init__(obs, objectives, action_dim, n_obj)
            holder["problems"].append({"n_obj": n_obj, "evaluations": 0, "max_error": 0.0})

        def _evaluate(self, x, out, *args, **kwargs):
            super()._evaluate(x, out, *args, **kwargs)
            with th.no_grad():
                actions = th.as_tensor(x, dtype=th.float32)
                every = holder["model"].reward_model(self.obs.expand(len(actions), -1), actions).double().numpy()
            record = holder["problems"][-1]
            assert out["F"].shape == (len(x), len(PLANNING_OBJECTIVES))
            error = float(np.abs(out["F"] + every[:, PLANNING_OBJECTIVES]).max())  # out["F"] is -objectives
            record["max_error"] = max(record["max_error"], error)
            record["evaluations"] += 1

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pymoo_backend, "ActionProblem", SpyProblem)
        model = RLAP_MOP(
            "MlpPolicy",
            gym.make(PALPATION),
            **tiny_kwargs(
                buffer_size=1000,
                msd_coef_growth=1e-3,
                planning_objectives=PLANNING_OBJECTIVES,
                action_noise=NormalActionNoise(np.zeros(7), 0.1 * np.ones(7)),
            ),
        )
        holder["model"] = model
        holder["initial_actor"] = actor_params(model).clone()
        model.learn(300)
    return model, holder


def test_learns_with_the_planner_on_three_objectives(trained):
    model, holder = trained
    assert model.num_timesteps == 300
    assert model.total_planned_steps > 0
    assert len(model.planned_pairs) > 0
    assert not th.allclose(actor_params(model), holder["initial_actor"])  # the actor was trained
    assert model.current_msd_coef > 1.0  # lambda grew with the finished episodes

    assert model.planner_kwargs["planning_objectives"] == PLANNING_OBJECTIVES
    assert model.planner.planning_objectives == PLANNING_OBJECTIVES
    assert model.reward_dim == 4  # the reward model still fits all four objectives
    problems = holder["problems"]
    assert len(problems) == model.total_planned_steps  # one NSGA-II run per planned step (pymoo backend)
    assert all(p["n_obj"] == 3 for p in problems)
    assert all(p["evaluations"] == model.planner.n_generations for p in problems)
    # NSGA-II compared exactly the reward model's outputs 0, 1, 2 (never ra, index 3).
    assert max(p["max_error"] for p in problems) < 1e-5


def test_predict_plans_only_in_the_dangerous_region(trained):
    model, _ = trained
    env = gym.make(PALPATION)
    safe, _ = env.reset(seed=0)
    danger = safe.copy()
    danger[0] = 4.5  # tip 4.5 mm off the normal: past 0.8 * bound_n = 4 mm
    assert not model.danger_region(safe[None])[0]
    assert model.danger_region(danger[None])[0]
    planned_before = model.total_planned_steps

    for obs, in_danger in ((safe, False), (danger, True)):
        bare, _ = model.predict(obs, deterministic=True)
        planned, _ = model.predict(obs, deterministic=True, plan=True)
        assert planned.shape == bare.shape == (7,)
        assert env.action_space.contains(planned)
        if in_danger:
            assert not np.allclose(planned, bare, atol=1e-3)
        else:
            np.testing.assert_array_equal(planned, bare)
    assert model.total_planned_steps == planned_before  # planning at inference leaves the training counters alone
