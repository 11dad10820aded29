"""SB3's contracts on every RLAP variant: a surface of at most the base's arguments plus 15, each an attribute of the
same name that ``load(path, **kwargs)`` changes where it is used, ``policy_kwargs`` that rebuild a model, and
``set_random_seed`` that repeats the plans."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from stable_baselines3 import DDPG, SAC, TD3

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3, RLAP_SOP, RLAP_SOP_TD3
from sb3_rlap.planners.torch_backend import TorchGAPlanner, TorchNSGA2Planner
from tests.conftest import CARTPOLE, REMOVED_ARGUMENTS, tiny_kwargs

VARIANTS = {RLAP_MOP: DDPG, RLAP_SOP: DDPG, RLAP_MOP_TD3: TD3, RLAP_SOP_TD3: TD3, RLAP_MOP_SAC: SAC}
IDS = [cls.__name__ for cls in VARIANTS]
#: Arguments SB3 itself keeps elsewhere: the env (``get_env()``), the policy (built from ``policy_class``) and the
#: planner (built from ``planner_class``, as SB3 builds its policy).
ELSEWHERE = {"policy", "env", "_init_setup_model", "planner"}
DANGER_OBS = np.array([0.27, 0.0, 0.0, 0.0], dtype=np.float32)  # the pole near its bound


def _arguments(cls: type) -> list[str]:
    return [name for name in inspect.signature(cls.__init__).parameters if name != "self"]


def _tiny(cls: type, **overrides):
    kwargs = tiny_kwargs(**overrides)
    if cls is RLAP_MOP_SAC:
        kwargs.pop("action_noise")
    return cls("MlpPolicy", CARTPOLE, **kwargs)


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_the_surface_is_the_base_plus_at_most_15_and_none_of_the_studys_knobs(cls: type) -> None:
    ours, base = _arguments(cls), _arguments(VARIANTS[cls])
    assert len(ours) - len(base) <= 15
    assert not set(REMOVED_ARGUMENTS) & set(ours)
    doc = cls.__doc__ or ""
    assert "MlpPolicy" in doc and "CnnPolicy" not in doc and "MultiInputPolicy" not in doc


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_every_argument_is_an_attribute_of_the_same_name(cls: type) -> None:
    model = _tiny(cls)
    ours = set(_arguments(cls)) - set(_arguments(VARIANTS[cls])) - ELSEWHERE  # SB3 keeps its own as it does
    missing = [name for name in ours if not hasattr(model, name)]
    assert not missing
    assert model.planner_class == "pymoo" and model.policy_class is not None


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_load_changes_the_arguments_where_they_are_used(cls: type, tmp_path) -> None:
    model = _tiny(cls)
    model.learn(120)
    model.save(tmp_path / "model")
    loaded = cls.load(
        tmp_path / "model",
        env=model.get_env(),
        danger_fraction=0.5,
        planning="guarded",
        planner="torch",
        planner_kwargs=dict(population_size=12, n_generations=2),
        reward_learning_rate=3e-4,
        planned_batch_size=4,
        msd_coef=0.0,
    )
    assert loaded.danger_fraction == 0.5 and loaded.danger_region(DANGER_OBS[None] * [0.6, 0, 0, 0])[0]
    assert loaded.guarded() and loaded.current_msd_coef == 0.0
    assert isinstance(loaded.planner, (TorchNSGA2Planner, TorchGAPlanner)) and loaded.planner.population_size == 12
    assert loaded.planned_pairs.capacity == 4 and len(loaded.planned_pairs) == min(4, len(model.planned_pairs))
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.reward_model.optimizer.param_groups[0]["lr"] == 3e-4  # the saved optimizer's 1e-3 replaced


def test_load_refuses_a_reward_transform_the_model_was_not_fitted_to(tmp_path) -> None:
    model = _tiny(RLAP_MOP)
    model.learn(120)
    model.save(tmp_path / "model")
    with pytest.raises(ValueError, match="cannot change after training"):
        RLAP_MOP.load(tmp_path / "model", reward_transform="none")


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_policy_kwargs_rebuild_a_model(cls: type) -> None:
    model = _tiny(cls)
    again = _tiny(cls, policy_kwargs=model.policy_kwargs)
    assert again.policy_kwargs == model.policy_kwargs
    assert again.reward_model.optimizer.param_groups[0]["lr"] == model.reward_learning_rate


def test_reward_learning_rate_is_the_algorithms_alone() -> None:
    with pytest.raises(ValueError, match="reward_learning_rate="):
        _tiny(RLAP_MOP, policy_kwargs=dict(net_arch=[16], reward_learning_rate=1e-2))
    assert "reward_learning_rate" not in _tiny(RLAP_MOP, reward_learning_rate=1e-2).policy_kwargs


@pytest.mark.parametrize("cls", VARIANTS, ids=IDS)
def test_set_random_seed_repeats_the_plans(cls: type) -> None:
    model = _tiny(cls)
    model.learn(120)
    plans = []
    for _ in range(2):
        model.set_random_seed(7)
        plans.append(model.predict(DANGER_OBS, deterministic=True, plan=True)[0])
        training = model.planner_rng.integers(2**31)
    assert np.array_equal(plans[0], plans[1])
    model.set_random_seed(7)
    assert model.planner_rng.integers(2**31) == training


def test_unknown_planner_settings_are_refused_at_construction() -> None:
    with pytest.raises(ValueError, match="does not take: \\['generations'\\]"):
        _tiny(RLAP_MOP, planner_kwargs=dict(generations=5))
    with pytest.raises(ValueError, match="planner must be one of"):
        _tiny(RLAP_MOP, planner="cma")


@pytest.mark.parametrize(
    "cls, rule", [(RLAP_MOP, (0.8, 0.5, False)), (RLAP_MOP_TD3, (0.8, 0.5, False)), (RLAP_MOP_SAC, (0.5, 0.5, True))]
)
def test_auto_is_the_studied_rule(cls: type, rule: tuple) -> None:
    trust = _tiny(cls, planning="auto").critic_trust
    assert (trust.threshold, trust.exit_threshold, trust.unestimated) == rule
    assert (trust.window, trust.freq) == (2000, 1000)


def test_planned_fraction_counts_the_executed_plans_only(monkeypatch) -> None:
    """Under the guards a rejected plan is searched but not executed: it counts in plan_rejected_fraction."""
    model = _tiny(RLAP_MOP, planning="guarded")
    # A critic that never prefers a plan: every plan is rejected, none executed.
    monkeypatch.setattr(
        model,
        "_judge_plans",
        lambda obs, planned, rows, guarded: (planned, planned[:, 0], planned[:, 0], np.zeros(len(rows), dtype=bool)),
    )
    logged = []
    monkeypatch.setattr(
        model,
        "_reset_planner_stats",
        lambda: (logged.append(model._decision_stats()), model._reset_decision_stats(), model._reset_blind_counts()),
    )
    model.learn(300)
    windows = [stats for stats in logged if stats["rlap/planner_calls"]]
    assert windows and all(stats["rlap/planned_fraction"] == 0.0 for stats in windows)
    assert all(stats["rlap/plan_rejected_fraction"] == 1.0 for stats in windows)
    assert model.total_planned_steps == 0 and len(model.planned_pairs) == 0
