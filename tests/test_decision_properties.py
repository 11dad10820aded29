"""The decision module under any input: every action RLAP sends to the env or stores is inside the action box.

Property-based (hypothesis): random observations (NaN, +-inf, huge values, values far outside the bounds), random
action boxes (asymmetric, tiny, large) and a ``planner_class`` returning arbitrary arrays (outside [-1, 1], NaN,
inf). Where the planner's action is taken it is the plan clipped to the scaled box, as SB3 clips its own; where it
is not (a state out of danger, a non-finite observation, plan or reward prediction, a plan the guards reject), the
action is the base algorithm's, and every danger state that was not planned is counted in ``planner_fallbacks``.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import torch as th
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_rlap import RLAP_MOP
from sb3_rlap.planners import MultiObjectivePlanner, PlanResult
from tests.conftest import CARTPOLE, tiny_kwargs


class FixedPlanner(MultiObjectivePlanner):
    """Plans ``outputs`` (one row per state planned, in order), whatever the states and the model."""

    outputs: np.ndarray = np.full((1, 1), 5.0, dtype=np.float32)

    def plan(self, obs, model, rng) -> PlanResult:
        rows = np.resize(self.outputs, (len(obs), self.action_dim))
        return PlanResult(rows.astype(np.float32), np.ones(len(obs), dtype=np.int64))


class BoxEnv(gym.Env):
    """An env of the given action box, whose steps do nothing: the test sets the observations itself."""

    def __init__(self, obs_dim: int, low: np.ndarray, high: np.ndarray) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(low, high, dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        obs = np.zeros(self.observation_space.shape, np.float32)
        return obs, 0.0, False, False, {"vector_reward": np.zeros(2, np.float32)}


class Recording(gym.Wrapper):
    """Keeps every action the env is sent."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.sent: list[np.ndarray] = []

    def step(self, action):
        self.sent.append(np.array(action))
        return self.env.step(action)


def test_a_plan_outside_the_box_is_clipped_before_the_env_and_the_buffer() -> None:
    env = Recording(gym.make(CARTPOLE))  # actions in [-1, 1]; the planner says 5.0
    model = RLAP_MOP("MlpPolicy", env, planner=FixedPlanner, **tiny_kwargs())
    model.learn(400)
    assert model.total_planned_steps > 0
    sent, stored = np.array(env.sent), model.replay_buffer.actions[: model.replay_buffer.size()]
    assert np.abs(sent).max() <= 1.0 and np.abs(stored).max() <= 1.0
    # The plans were executed, at the edge of the box: the pairs the actor imitates and the env's actions.
    np.testing.assert_array_equal(model.planned_pairs.pairs()[1], 1.0)
    assert (sent == 1.0).sum() >= model.total_planned_steps


# ----------------------------------------------------------------------------------------------- properties
def f32(values: list[float]) -> list[float]:
    """``values`` as float32 can hold them (hypothesis refuses an element that float32 would round)."""
    return [float(np.float32(value)) for value in values]


#: Any float32, with the awkward ones made likely.
awkward = st.one_of(
    st.sampled_from(f32([np.nan, np.inf, -np.inf, 3e38, -3e38, 5.0, -5.0, 1.0, -1.0, 0.0])),
    st.floats(-1e6, 1e6, width=32),
    st.floats(width=32),
)


@st.composite
def action_boxes(draw) -> tuple[np.ndarray, np.ndarray]:
    """Asymmetric, tiny or large boxes of 1 or 2 dimensions."""
    dim = draw(st.integers(1, 2))
    low = draw(arrays(np.float32, dim, elements=st.floats(-1e3, 1e3, width=32)))
    width = draw(arrays(np.float32, dim, elements=st.sampled_from(f32([1e-3, 0.5, 2.0, 7.3, 1e3]))))
    return low, (low + width).astype(np.float32)


@st.composite
def cases(draw) -> dict:
    n_envs, obs_dim = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    scale = draw(st.sampled_from([1e-3, 1.0, 1e3]))
    low, high = draw(action_boxes())
    edge = f32([1.2 * scale])[0]
    inside = st.floats(-edge, edge, width=32)  # near the bounds, in danger or not
    obs = draw(arrays(np.float32, (n_envs, obs_dim), elements=st.one_of(inside, awkward)))
    return dict(
        n_envs=n_envs,
        bounds=np.array([[-scale] * obs_dim, [scale] * obs_dim]),
        low=low,
        high=high,
        obs=obs,
        plans=draw(arrays(np.float32, (n_envs, len(low)), elements=awkward)),
        planning=draw(st.sampled_from(["paper", "guarded"])),
    )


def _model(case: dict) -> RLAP_MOP:
    envs = DummyVecEnv([lambda: BoxEnv(case["bounds"].shape[1], case["low"], case["high"])] * case["n_envs"])
    model = RLAP_MOP(
        "MlpPolicy",
        envs,
        reward_dim=2,
        state_bounds=case["bounds"],
        planner=FixedPlanner,
        planning=case["planning"],
        learning_starts=0,
        buffer_size=10,
        planner_kwargs=dict(population_size=4, n_generations=1, n_candidates=1),
        policy_kwargs=dict(net_arch=[4]),
        seed=0,
        device="cpu",
    )
    model.planner.outputs = case["plans"]
    return model


def _in_box(actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Rows inside ``[low, high]``, exactly (SB3's ``unscale_action`` maps the scaled edges onto the box's)."""
    return ((actions >= low) & (actions <= high)).all(axis=1)


def _plannable(
    model: RLAP_MOP, obs: np.ndarray, plans: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rows in danger; the planner's plan for each row it is given (those in danger with a finite observation),
    clipped to ``[-1, 1]``; and the rows that can be planned: ``strict``, with a finite plan and reward prediction,
    and ``loose``, also those whose infinite plan clips to a number (this module does not fix which of the two an
    infinite plan gets: the box's edge or the fallback)."""
    danger = model.danger_region(obs)
    given_rows = np.flatnonzero(danger & np.isfinite(obs).all(axis=1))
    raw = np.full((len(obs), plans.shape[1]), np.nan, dtype=np.float32)
    raw[given_rows] = np.resize(plans, (len(given_rows), plans.shape[1]))
    clipped = np.clip(raw, -1.0, 1.0)
    predicted_finite = np.zeros(len(obs), dtype=bool)
    if len(given_rows):
        with th.no_grad():
            predicted = model.reward_model(th.as_tensor(obs[given_rows]), th.as_tensor(clipped[given_rows]))
        predicted_finite[given_rows] = th.isfinite(predicted).all(dim=1).numpy()
    strict = predicted_finite & np.isfinite(raw).all(axis=1)
    loose = predicted_finite & np.isfinite(clipped).all(axis=1)
    return danger, clipped, strict, loose


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows equal, NaN included."""
    return ((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=1)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_training_actions_are_in_the_box_or_the_base_algorithm_s(case: dict) -> None:
    model = _model(case)
    obs = case["obs"]
    model._last_obs = obs.copy()
    base_action, base_buffer = OffPolicyAlgorithm._sample_action(model, 0, None, case["n_envs"])  # SB3's own
    danger, clipped, strict, loose = _plannable(model, obs, case["plans"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the fallback's warning, and NaN in the networks
        action, buffer_action = model._sample_action(0, None, case["n_envs"])

    planned = ~_same(buffer_action, base_buffer)
    assert not (planned & ~loose).any()  # only a state that can be planned is given the planner's action
    np.testing.assert_array_equal(buffer_action[planned], clipped[planned])  # the plan, clipped
    assert (np.abs(buffer_action[planned]) <= 1.0).all()
    assert _same(action[~planned], base_action[~planned]).all()  # elsewhere SB3's action, untouched
    assert _in_box(action[planned], case["low"], case["high"]).all()  # the env gets the box
    finite = np.isfinite(base_buffer).all(axis=1)  # where SB3's own action is a number, RLAP's is in the box
    assert _in_box(action[finite], case["low"], case["high"]).all() and (np.abs(buffer_action[finite]) <= 1).all()
    # Every state in danger that could not be planned is a fallback, counted.
    assert (danger & ~loose).sum() <= model.planner_fallbacks <= (danger & ~strict).sum()
    if case["planning"] == "paper":  # every other plan is executed
        assert model.planner_fallbacks + model.total_planned_steps == danger.sum()
        assert not (strict & ~planned & ~_same(clipped, base_buffer)).any()
    assert model.total_planned_steps == len(model.planned_pairs) <= loose.sum()
    stored_obs, stored_actions = model.planned_pairs.pairs()
    assert (np.abs(stored_actions) <= 1.0).all() and np.isfinite(stored_obs).all()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_predict_with_planning_gives_actions_in_the_box_or_the_policy_s(case: dict) -> None:
    model = _model(case)
    obs = case["obs"]
    own, _ = model.predict(obs, deterministic=True)
    _, _, _, loose = _plannable(model, obs, case["plans"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        action, _ = model.predict(obs, deterministic=True, plan=True)
    planned = ~_same(action, own)
    assert not (planned & ~loose).any()
    assert _in_box(action[planned], case["low"], case["high"]).all()
    finite = np.isfinite(own).all(axis=1)
    assert _in_box(action[finite], case["low"], case["high"]).all()
    assert model.total_planned_steps == 0  # inference counts nothing


def test_a_nan_plan_falls_back_to_the_policy_and_is_counted() -> None:
    case = dict(
        n_envs=2,
        bounds=np.array([[-1.0], [1.0]]),
        low=np.array([-3.0], np.float32),
        high=np.array([0.5], np.float32),
        obs=np.array([[0.95], [0.0]], np.float32),  # the first in danger
        plans=np.array([[np.nan], [np.nan]], np.float32),
        planning="paper",
    )
    model = _model(case)
    model._last_obs = case["obs"].copy()
    base_action, _ = OffPolicyAlgorithm._sample_action(model, 0, None, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        action, _ = model._sample_action(0, None, 2)
    np.testing.assert_array_equal(action, base_action)
    assert model.planner_fallbacks == 1 and model.total_planned_steps == 0
