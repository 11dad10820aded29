"""Warm-started searches (``warm_generations``): the planners' ``resume`` and the decision module's memory of the
previous step's final populations, per env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_rlap import RLAP_MOP, RLAP_SOP
from sb3_rlap.planners import MOP_PLANNERS, PLANNER_NAMES, SOP_PLANNERS, PlanningModel, PlanResult
from sb3_rlap.planners.base import MultiObjectivePlanner
from sb3_rlap.rlap.search_memory import SearchMemory, resumable
from tests.conftest import CARTPOLE, tiny_kwargs

th.set_num_threads(1)

POP, GENS = 12, 4


def state_parabolas(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """-(x - obs_0)^2 and -(x - obs_1)^2: a Pareto set [obs_0, obs_1] per state."""
    x = actions[:, 0]
    return th.stack([-((x - obs[:, 0]) ** 2), -((x - obs[:, 1]) ** 2)], dim=1)


class Counted:
    """A planning model on :func:`state_parabolas` that counts the reward model's forward passes."""

    def __init__(self) -> None:
        self.calls = 0
        self.model = PlanningModel(self.predict, lambda values: values, lambda obs, a: -(a**2).sum(dim=1))

    def predict(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        self.calls += 1
        return state_parabolas(obs, actions)


def planner(backend: str, kind: str):
    if kind == "sop":
        return SOP_PLANNERS[backend](1, POP, GENS, np.ones(2))
    return MOP_PLANNERS[backend](
        action_dim=1,
        population_size=POP,
        n_generations=GENS,
        planning_objectives=[0, 1],
        primary_objective=0,
        n_candidates=3,
        selection="q_then_primary",
        objective_weights=np.ones(2),
    )


def passes_of_choice(p) -> int:
    """Forward passes of the final selection: NSGA-II's rule reads the rewards once, the GA takes its best."""
    return 1 if isinstance(p, MultiObjectivePlanner) else 0


STATES = th.tensor([[-0.4, 0.3], [0.1, 0.6], [-0.2, -0.1]])
CASES = [(backend, kind) for backend in PLANNER_NAMES for kind in ("mop", "sop")]


# ------------------------------------------------------------------------------------------------ the planners
@pytest.mark.parametrize("backend, kind", CASES)
def test_plan_returns_its_final_population_and_the_plan_is_one_of_it(backend, kind):
    p = planner(backend, kind)
    result = p.plan(STATES, Counted().model, np.random.default_rng(0))
    assert result.population is not None and tuple(result.population.shape) == (3, POP, 1)
    for row, action in enumerate(result.actions):
        assert th.isclose(result.population[row, :, 0], th.tensor(float(action[0]))).any()


@pytest.mark.parametrize("backend, kind", CASES)
@pytest.mark.parametrize("n_generations", [0, 1, 3])
def test_resume_evaluates_the_population_then_runs_the_stated_generations(backend, kind, n_generations):
    p = planner(backend, kind)
    counted = Counted()
    p.plan(STATES, counted.model, np.random.default_rng(0))
    per_state = 1 if p.batched else len(STATES)  # pymoo runs one state after another
    assert counted.calls == per_state * (GENS + passes_of_choice(p))

    start = th.rand(3, POP, 1, generator=th.Generator().manual_seed(1)) * 2 - 1
    counted.calls = 0
    result = p.resume(STATES, counted.model, np.random.default_rng(0), start, n_generations)
    assert counted.calls == per_state * (1 + n_generations + passes_of_choice(p))
    assert tuple(result.population.shape) == (3, POP, 1) and result.actions.shape == (3, 1)
    if n_generations == 0:
        # No offspring: the plan is chosen from the given population, which survives whole (reordered).
        for row in range(3):
            given = np.sort(start[row, :, 0].numpy())
            np.testing.assert_allclose(np.sort(result.population[row, :, 0].numpy()), given, rtol=0, atol=1e-7)
            assert np.isclose(given, result.actions[row, 0], rtol=0, atol=1e-7).any()


@pytest.mark.parametrize("backend, kind", CASES)
def test_a_resumed_search_is_seeded_and_moves_towards_the_new_states_optimum(backend, kind):
    p = planner(backend, kind)
    model = Counted().model
    start = th.full((3, POP, 1), 0.9)  # a population far from every state's Pareto set
    start += th.linspace(-0.05, 0.05, POP).view(1, POP, 1)
    first = p.resume(STATES, model, np.random.default_rng(5), start, 5)
    again = p.resume(STATES, model, np.random.default_rng(5), start, 5)
    np.testing.assert_array_equal(first.actions, again.actions)
    assert (first.actions[:, 0] < 0.85).all()  # the offspring left the start behind


@pytest.mark.parametrize("backend, kind", CASES)
def test_resume_rejects_a_population_of_the_wrong_shape_and_negative_generations(backend, kind):
    p = planner(backend, kind)
    model = Counted().model
    with pytest.raises(ValueError, match="shape"):
        p.resume(STATES, model, np.random.default_rng(0), th.zeros(3, POP + 1, 1), 2)
    with pytest.raises(ValueError, match="n_generations >= 0"):
        p.resume(STATES, model, np.random.default_rng(0), th.zeros(3, POP, 1), -1)


def test_a_planner_without_resume_is_not_resumable():
    class Centre(MultiObjectivePlanner):
        def plan(self, obs, model, rng):
            return PlanResult(np.zeros((len(obs), 1), dtype=np.float32), np.ones(len(obs), dtype=int))

    centre = Centre(1, POP, GENS, [0, 1], 0, 3, "q_then_primary", np.ones(2))
    assert not resumable(centre) and resumable(planner("torch", "mop")) and resumable(planner("pymoo", "sop"))
    with pytest.raises(NotImplementedError, match="cannot resume"):
        centre.resume(STATES, Counted().model, np.random.default_rng(0), th.zeros(3, POP, 1), 1)
    with pytest.raises(ValueError, match="cannot resume one"):
        RLAP_MOP("MlpPolicy", CARTPOLE, planner=Centre, **tiny_kwargs(warm_generations=2))
    RLAP_MOP("MlpPolicy", CARTPOLE, planner=Centre, **tiny_kwargs())  # fresh searches need no resume


# ------------------------------------------------------------------------------------------ the search memory
def test_the_memory_resumes_only_envs_searched_at_the_previous_step():
    p = planner("torch", "mop")
    memory, model, rng = SearchMemory(), Counted().model, np.random.default_rng(0)
    calls: list[tuple[str, int]] = []
    plan, resume = p.plan, p.resume
    p.plan = lambda obs, *args: calls.append(("plan", len(obs))) or plan(obs, *args)  # type: ignore[method-assign]
    p.resume = lambda obs, *args: calls.append(("resume", len(obs))) or resume(obs, *args)  # type: ignore[method-assign]

    memory.plan(p, STATES[:1], model, rng, np.array([2]), 0)  # step 1: env 2 in danger, fresh
    memory.end_step(np.zeros(3, dtype=bool))
    kept = memory.populations[2].copy()
    result = memory.plan(p, STATES[:2], model, rng, np.array([0, 2]), 0)  # step 2: env 0 fresh, 2 resumed
    assert calls == [("plan", 1), ("plan", 1), ("resume", 1)]
    assert np.isclose(kept[:, 0], result.actions[1, 0], rtol=0, atol=1e-7).any()  # chosen from its population
    memory.end_step(np.array([False, False, True]))  # env 2's episode ended
    assert set(memory.populations) == {0}
    memory.end_step(np.zeros(3, dtype=bool))  # step 3: nothing in danger
    assert memory.populations == {}
    calls.clear()
    memory.plan(p, STATES[:2], model, rng, np.array([0, 2]), 0)  # step 4: both fresh again
    assert calls == [("plan", 2)]


def test_without_warm_generations_the_memory_is_the_planner_itself():
    p = planner("torch", "mop")
    memory = SearchMemory()
    mine = memory.plan(p, STATES, Counted().model, np.random.default_rng(3), np.array([0, 1, 2]), None)
    direct = p.plan(STATES, Counted().model, np.random.default_rng(3))
    np.testing.assert_array_equal(mine.actions, direct.actions)
    memory.end_step(np.zeros(3, dtype=bool))
    assert memory.populations == {}


# ------------------------------------------------------------------------------------------------ the algorithms
@pytest.mark.parametrize("value", [-1, 1.5, True, "5"])
def test_warm_generations_is_checked_before_anything_is_built(value):
    with pytest.raises(ValueError, match=r"planner_kwargs\['warm_generations'\] must be None or an integer >= 0"):
        RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(warm_generations=value))


@pytest.mark.parametrize("algo, backend", [(RLAP_MOP, "torch"), (RLAP_MOP, "pymoo"), (RLAP_SOP, "torch")])
def test_training_resumes_exactly_the_envs_planned_at_the_previous_step(algo, backend):
    env = make_vec_env(CARTPOLE, n_envs=2, seed=0)
    model = algo("MlpPolicy", env, **tiny_kwargs(planner=backend, warm_generations=1))
    memory = model.search_memory
    searched: dict[int, set[int]] = {}  # step (num_timesteps as it begins) -> envs searched
    resumed: dict[int, set[int]] = {}
    ended: dict[int, np.ndarray] = {}
    plan, end_step = memory.plan, memory.end_step

    def logged_plan(p, obs, m, rng, envs, warm_generations):
        searched[model.num_timesteps] = {int(e) for e in envs}
        resumed[model.num_timesteps] = {int(e) for e in envs if int(e) in memory.populations}
        return plan(p, obs, m, rng, envs, warm_generations)

    def logged_end_step(dones):
        ended[model.num_timesteps - 2] = np.array(dones)  # SB3 has counted the step's 2 env steps by now
        end_step(dones)

    memory.plan, memory.end_step = logged_plan, logged_end_step  # type: ignore[method-assign]
    model.learn(600)
    for step, envs in searched.items():
        before = step - 2
        expected = {e for e in envs if e in searched.get(before, set()) and not ended[before][e]}
        assert resumed[step] == expected, step
    assert any(resumed.values()) and any(len(envs) > len(resumed[step]) for step, envs in searched.items())
    # Episodes ended at planned steps (their envs then start afresh, as the check above asserts).
    assert any(ended[step][sorted(envs)].any() for step, envs in searched.items())


def test_the_populations_are_saved_and_loaded_with_the_model(tmp_path):
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planner="torch", warm_generations=2))
    model.learn(200)
    for _ in range(300):  # train on until the last step was planned (and went on), so that a population is kept
        if model.search_memory.populations:
            break
        model.learn(1, reset_num_timesteps=False)
    assert model.search_memory.populations
    model.save(tmp_path / "model.zip")
    loaded = RLAP_MOP.load(tmp_path / "model.zip", env=gym.make(CARTPOLE))
    assert loaded.planner_kwargs["warm_generations"] == 2
    assert loaded.search_memory.populations.keys() == model.search_memory.populations.keys()
    for env, population in model.search_memory.populations.items():
        np.testing.assert_array_equal(loaded.search_memory.populations[env], population)

    # Both resume env 0's search the same way at the next step.
    obs = np.array([[0.29, 0.0, 0.0, 0.0]], dtype=np.float32)
    scaled = np.zeros((1, 1), dtype=np.float32)
    plans = [m._plan(obs, scaled, np.random.default_rng(0), envs=np.array([0]))[0] for m in (model, loaded)]
    np.testing.assert_array_equal(plans[0], plans[1])
    # A new learn() resets the envs: nothing to resume.
    loaded._setup_learn(10)
    assert loaded.search_memory.populations == {}


def test_without_warm_generations_training_is_todays(monkeypatch):
    """``warm_generations=None``: the planner is called as before the memory existed, nothing is kept."""

    def train(bypass: bool) -> tuple[th.Tensor, int]:
        model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planner="torch"))
        if bypass:
            # The call the decision module made before warm-started searches: straight to the planner.
            model.search_memory.plan = lambda p, obs, m, rng, envs, generations: p.plan(obs, m, rng)
        resumed = []
        model.planner.resume = lambda *args: resumed.append(1)  # type: ignore[method-assign]
        model.learn(300)
        assert not resumed and model.search_memory.populations == {}
        return th.cat([q.detach().flatten() for q in model.policy.parameters()]), model.total_planned_steps

    (params, planned), (params_before, planned_before) = train(False), train(True)
    assert planned == planned_before > 0
    assert th.equal(params, params_before)
