"""The alarms on a new task: the unfitted-objective warning (robust, waiting, primary-aware, at the user's line),
the planned-share warning, and the objective-conflict scalar that tells a saturated front from a collapsed one."""

from __future__ import annotations

import inspect
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import KVWriter, Logger

from sb3_rlap import RLAP_MOP, RLAP_SOP
from sb3_rlap.rlap import decision, reward_learning
from sb3_rlap.rlap.reward_learning import FIT_WINDOW, UNFITTED_UPDATES
from tests.conftest import CARTPOLE, tiny_kwargs

UNFITTED = "has not fitted objective"
PLANNED_SHARE = "RLAP searched a plan at"


def fill_window(model, fitted: list[bool], n_rows: int = FIT_WINDOW, outlier: bool = False, seed: int = 0) -> None:
    """``n_rows`` held-back scores: objective ``j`` predicted up to a little noise where ``fitted[j]``, else noise.

    :param outlier: one row whose prediction of objective 0 is 1000 standard deviations off (a fall's reward)
    """
    rng = np.random.default_rng(seed)
    model._fit_window.clear()
    for i in range(n_rows):
        truth = rng.normal(size=(1, len(fitted)))
        predicted = np.where(fitted, truth + 0.1 * rng.normal(size=truth.shape), rng.normal(size=truth.shape))
        if outlier and i == n_rows // 2:
            predicted[0, 0] = 1e3
        model._fit_window.append((predicted, truth))


def judge(model) -> list[str]:
    """The unfitted-objective warnings a log dump gives on the model's current window."""
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model._warn_unfitted(model.fit_quality(), *model._optimised_objectives(), *model._primary_objectives())
    return [str(w.message) for w in record if UNFITTED in str(w.message)]


def test_the_fit_verdict_waits_for_the_stated_updates_and_a_full_window() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    fill_window(model, [True, False])
    model._n_updates = UNFITTED_UPDATES - 1
    assert judge(model) == []  # too few updates: no verdict
    model._n_updates = UNFITTED_UPDATES
    fill_window(model, [True, False], n_rows=FIT_WINDOW - 1)
    assert judge(model) == []  # the window is not full yet
    fill_window(model, [True, False])
    (message,) = judge(model)
    assert "objective 1" in message and f"after {UNFITTED_UPDATES} reward-model updates" in message
    assert "Fix: check its reward" in message and "leave it out of planning_objectives" in message
    assert judge(model) == [] and model.unfitted_warned == {1}  # warned once


def test_one_outlier_or_a_rare_reward_does_not_raise_the_alarm() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model._n_updates = UNFITTED_UPDATES
    fill_window(model, [True, True], outlier=True)
    fit = model.fit_quality()
    assert fit["rlap/fit_r2_obj0"] < -100 and fit["rlap/fit_spearman_obj0"] > 0.9  # R^2 swung, the ranks held
    assert judge(model) == []
    # An alive signal: 1 but at 2 % of the rows, fitted well (R^2 high), ranks mostly tied (Spearman low).
    rng = np.random.default_rng(1)
    model._fit_window.clear()
    for _ in range(FIT_WINDOW):
        alive = float(rng.uniform() > 0.02)
        truth = np.array([[alive, rng.normal()]])
        model._fit_window.append((np.array([[alive + 0.05 * rng.normal(), truth[0, 1]]]), truth))
    fit = model.fit_quality()
    assert fit["rlap/fit_r2_obj0"] > 0.5 and fit["rlap/fit_spearman_obj0"] < 0.3
    assert judge(model) == []


def test_the_primary_objective_is_never_advised_out() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(primary_objective=1))
    model._n_updates = UNFITTED_UPDATES
    fill_window(model, [False, False])
    other, primary = judge(model)
    assert "objective 0," in other and "leave it out of planning_objectives" in other
    assert "objective 1," in primary and "primary objective (primary_objective=1)" in primary
    assert "keep it" in primary and "leave it out" not in primary and "weight 0" not in primary
    # The primary objective is checked where NSGA-II does not optimise it too: the selection rule reads it.
    only_0 = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning_objectives=[0], primary_objective=1))
    only_0._n_updates = UNFITTED_UPDATES
    fill_window(only_0, [True, False])
    (message,) = judge(only_0)
    assert "objective 1," in message and "keep it" in message and "leave it out" not in message
    # RLAP-SOP: the objective of the one largest weight is its primary; with equal weights there is none.
    sop = RLAP_SOP("MlpPolicy", CARTPOLE, **tiny_kwargs(objective_weights=[1.0, 3.0]))
    sop._n_updates = UNFITTED_UPDATES
    fill_window(sop, [False, False])
    other, primary = judge(sop)
    assert "give it the weight 0 in objective_weights" in other
    assert "the largest weight in objective_weights" in primary and "weight 0" not in primary
    equal = RLAP_SOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    equal._n_updates = UNFITTED_UPDATES
    fill_window(equal, [False, True])
    (message,) = judge(equal)
    assert "objective 0," in message and "give it the weight 0" in message


def test_planner_stats_only_returns_figures() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model._n_updates = UNFITTED_UPDATES
    fill_window(model, [False, False])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stats = model.planner_stats()
    assert stats["rlap/fit_r2_obj0"] < 0.05 and not model.unfitted_warned


class NoiseObjective(gym.Wrapper):
    """The cart-pole with its second objective replaced by noise that neither the state nor the action changes."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["vector_reward"] = np.array([info["vector_reward"][0], self.np_random.uniform(0.1, 1.0)])
        return obs, reward, terminated, truncated, info


def learn_line(function) -> int:
    """The line of ``function``'s first ``model.learn(`` call."""
    lines, start = inspect.getsourcelines(function)
    return start + next(i for i, line in enumerate(lines) if "model.learn(" in line)


def test_an_unfitted_objective_is_warned_in_training_at_the_users_line(monkeypatch) -> None:
    # A short run: the wait scaled down (the verdict's logic is the same).
    monkeypatch.setattr(reward_learning, "UNFITTED_UPDATES", 300)
    monkeypatch.setattr(reward_learning, "UNFITTED_ROWS", 150)
    env = NoiseObjective(gym.make(CARTPOLE))
    model = RLAP_MOP("MlpPolicy", env, planner="torch", **tiny_kwargs(planning_objectives=[1]))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model.learn(1000)
    (warning,) = [w for w in record if f"{UNFITTED} 1," in str(w.message)]
    assert warning.category is RuntimeWarning and 1 in model.unfitted_warned
    assert model.fit_quality()["rlap/fit_r2_obj1"] < 0.05
    line = learn_line(test_an_unfitted_objective_is_warned_in_training_at_the_users_line)
    assert (warning.filename, warning.lineno) == (__file__, line)


def test_a_high_planned_share_is_warned_once_with_its_cost_and_knobs() -> None:
    # danger_fraction 0.05: nearly every state is in danger.
    model = RLAP_MOP("MlpPolicy", CARTPOLE, planner="torch", **tiny_kwargs(danger_fraction=0.05))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model.learn(1100, log_interval=1)
    (warning,) = [w for w in record if PLANNED_SHARE in str(w.message)]
    message = str(warning.message)
    assert model.planned_share_warned and model.total_planned_steps > 0.25 * 1100
    assert "evaluates the reward model and the critic on 8 x 3 candidate actions" in message
    assert "rlap/planner_ms" in message and "rlap/planned_fraction counts the plans executed" in message
    assert "raise danger_fraction (now 0.05" in message and "state_bounds" in message
    assert "planner_kwargs=dict(warm_generations=5)" in message and "planner='torch'" not in message
    assert "DDPG steps" not in message and "benchmarks/" not in message and "docs/" not in message
    line = learn_line(test_a_high_planned_share_is_warned_once_with_its_cost_and_knobs)
    assert (warning.filename, warning.lineno) == (__file__, line)


def test_a_planned_share_below_the_alarm_is_not_warned() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, planner="torch", **tiny_kwargs(danger_fraction=0.9))
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=PLANNED_SHARE)
        model.learn(1100, log_interval=1)
    assert 0 < model.total_planned_steps < 0.25 * 1100 and not model.planned_share_warned


def test_the_planned_share_is_judged_over_at_least_the_stated_steps() -> None:
    model = RLAP_SOP("MlpPolicy", CARTPOLE, **tiny_kwargs())

    def window(decided: int, planned: int, rejected: int = 0) -> list[str]:
        model._decision_steps, model._planned_steps, model._rejected_steps = decided, planned, rejected
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            model._warn_planned_share()
        return [str(w.message) for w in record]

    assert window(decision.PLANNED_SHARE_STEPS - 1, decision.PLANNED_SHARE_STEPS - 1) == []  # too few steps yet
    assert window(1, 0) != []  # summed with the window before: about 100 % planned
    assert window(1000, 1000) == []  # warned once per model
    model.planned_share_warned = False
    assert window(800, 100, rejected=100) == [] and window(400, 50, rejected=40) == []  # 24 % of 1200 steps
    (message,) = window(1000, 200, rejected=100)  # rejected plans were searched too: 30 %
    assert "RLAP searched a plan at 30% of the last 1000 steps" in message
    assert "planner='torch' or planner_kwargs=dict(warm_generations=5)" in message


def test_objective_conflict_tells_agreeing_objectives_from_a_trade_off() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    rising = th.linspace(0.0, 1.0, 16)[None, :, None]
    model._reset_blind_counts()
    model._count_conflict(th.cat([rising, 2 * rising], dim=-1))  # both rise with the action: no pair conflicts
    assert model._reward_fit_stats()["rlap/objective_conflict"] == 0.0
    model._reset_blind_counts()
    model._count_conflict(th.cat([rising, -rising], dim=-1))  # one falls as the other rises: every pair does
    assert model._reward_fit_stats()["rlap/objective_conflict"] == 1.0


def test_the_blind_probe_runs_at_every_eighth_planning_call_and_counts_over_the_states_it_probed() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model._reset_blind_counts()
    obs = th.zeros(2, model.observation_space.shape[0])
    for _ in range(2 * reward_learning.PROBE_EVERY + 1):
        model._count_blind(obs)
    assert model._probed_states == 3 * 2  # calls 0, 8 and 16, two states each
    fractions = [value for key, value in model._reward_fit_stats().items() if "blind_fraction" in key]
    assert fractions and all(0.0 <= value <= 1.0 for value in fractions)


def test_a_poor_fit_of_an_objective_that_no_longer_varies_says_so() -> None:
    """A mastered task: objective 0 earns about the same reward at every held-back step (the inverted double
    pendulum's 9.35), so its fit R^2 is far below 0 while nothing is wrong with the model."""
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model._n_updates = reward_learning.UNFITTED_UPDATES
    model.reward_model.update_statistics(np.random.default_rng(0).uniform(0.0, 1.0, size=(500, 2)))
    rng = np.random.default_rng(1)
    model._fit_window.clear()
    for _ in range(FIT_WINDOW):
        truth = np.array([[rng.normal(0, 1e-4), rng.normal()]])  # objective 0 settled
        model._fit_window.append((truth + np.array([[rng.normal(0, 1e-2), 0.0]]), truth))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        model._warn_unfitted(model.fit_quality(), *model._optimised_objectives(), *model._primary_objectives())
    (message,) = [str(w.message) for w in record]
    assert "fits objective 0 poorly" in message and "no longer varies" in message and UNFITTED not in message
    assert model.fit_quality()["rlap/fit_r2_obj0"] < -1


def test_blindness_is_warned_only_once_it_holds() -> None:
    """A young model blind in one window (as near 1 k steps on a new task) is not warned; one blind in two windows
    in a row after the stated updates is, once."""
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())

    def window(fraction: float, updates: int) -> list[str]:
        model._n_updates = updates
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            model._warn_blind({"rlap/blind_fraction_obj1": fraction})
        return [str(w.message) for w in record]

    young = reward_learning.BLIND_UPDATES - 1
    assert window(1.0, young) == [] and window(1.0, young) == []  # young
    assert window(1.0, 3000) == [] and window(0.0, 3000) == []  # once, then seeing again: not held
    assert window(0.9, 3000) == []
    (message,) = window(0.8, 3000)
    assert "blind to objective 1" in message and "80%" in message
    assert window(1.0, 3000) == [] and window(1.0, 3000) == []  # warned once


class _Windows(KVWriter):
    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.rows.append(dict(key_values))


@pytest.mark.parametrize("cls", [RLAP_MOP, RLAP_SOP])
def test_objective_conflict_is_logged_where_a_front_is(cls) -> None:
    model = cls("MlpPolicy", CARTPOLE, planner="torch", **tiny_kwargs())
    windows = _Windows()
    model.set_logger(Logger(None, [windows]))
    model.learn(300, log_interval=1)
    values = [row["rlap/objective_conflict"] for row in windows.rows if "rlap/objective_conflict" in row]
    if cls is RLAP_MOP:
        assert values and all(0.0 <= value <= 1.0 for value in values)
    else:
        assert values == []  # a GA has no front
