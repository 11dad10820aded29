"""The class hierarchy: the baseline is SB3's DDPG, RLAP is a component on DDPG, TD3 and SAC."""

from __future__ import annotations

import ast
import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3, RLAP_SOP, DDPGBaseline
from tests.conftest import CARTPOLE, tiny_base_kwargs, tiny_kwargs

DANGER = np.array([[0.29, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]], dtype=np.float32)  # row 0 in danger
PLANNERS = Path(__file__).resolve().parent.parent / "sb3_rlap" / "planners"


def _parameters(model) -> list[th.Tensor]:
    return [p.detach().clone() for p in model.policy.parameters()]


def _assert_same(a: list[th.Tensor], b: list[th.Tensor]) -> None:
    assert len(a) == len(b) and all(th.equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("n_steps", [1, 3])
def test_ddpg_baseline_is_sb3_ddpg_bit_for_bit(n_steps: int) -> None:
    kwargs = tiny_base_kwargs(learning_rate=1e-3, n_steps=n_steps)
    ours = DDPGBaseline("MlpPolicy", CARTPOLE, actor_learning_rate=1e-3, **copy.deepcopy(kwargs)).learn(300)
    sb3 = DDPG("MlpPolicy", CARTPOLE, **copy.deepcopy(kwargs)).learn(300)
    _assert_same(_parameters(ours), _parameters(sb3))
    assert not hasattr(ours.policy, "reward_model")
    # A different actor rate changes only the actor's optimizer.
    slow = DDPGBaseline("MlpPolicy", CARTPOLE, actor_learning_rate=1e-5, **copy.deepcopy(kwargs))
    assert slow.actor.optimizer.param_groups[0]["lr"] == 1e-5 and slow.critic.optimizer.param_groups[0]["lr"] == 1e-3


@pytest.mark.parametrize("cls", [RLAP_MOP_TD3, RLAP_MOP_SAC])
def test_td3_and_sac_variants_learn_plan_and_round_trip(cls, tmp_path) -> None:
    kwargs = tiny_kwargs(planner="torch")
    if cls is RLAP_MOP_SAC:
        del kwargs["action_noise"]
    model = cls("MlpPolicy", CARTPOLE, **kwargs)
    before = _parameters(model)
    model.learn(400)
    assert model.total_planned_steps > 0 and len(model.planned_pairs) > 0
    assert model.logger.name_to_value.get("rlap/msd_loss", 0.0) > 0  # the imitation term took part
    changed = [not th.equal(a, b) for a, b in zip(before, _parameters(model), strict=True)]
    assert all(changed[: len(list(model.actor.parameters()))])  # the actor learned
    path = tmp_path / "model.zip"
    model.save(path)
    loaded = cls.load(path, device="cpu")
    assert type(loaded) is cls and loaded.current_msd_coef == model.current_msd_coef
    _assert_same(_parameters(loaded), _parameters(model))
    planned, _ = loaded.predict(DANGER, deterministic=True, plan=True)
    bare, _ = loaded.predict(DANGER, deterministic=True)
    assert not np.allclose(planned[0], bare[0]) and np.allclose(planned[1], bare[1])  # only the state in danger
    loaded.set_env(make_vec_env(CARTPOLE, n_envs=1, seed=1))
    loaded.learn(60, reset_num_timesteps=False)  # training continues after load


@pytest.mark.parametrize("backend", ["pymoo", "torch"])
def test_planning_at_inference_leaves_training_bit_for_bit(backend: str) -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class PlanEveryStep(BaseCallback):
        def _on_step(self) -> bool:
            self.model.predict(DANGER, deterministic=True, plan=True)
            return True

    plain = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planner=backend)).learn(250)
    interleaved = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planner=backend))
    interleaved.learn(250, callback=PlanEveryStep())
    assert interleaved.total_planned_steps == plain.total_planned_steps > 0
    _assert_same(_parameters(plain), _parameters(interleaved))
    assert plain.planner_rng.bit_generator.state == interleaved.planner_rng.bit_generator.state


def test_callers_dicts_are_left_alone_and_conflicts_are_refused() -> None:
    policy_kwargs = {"net_arch": [16]}
    replay_buffer_kwargs: dict = {}
    snapshot = copy.deepcopy(policy_kwargs)
    model = RLAP_MOP(
        "MlpPolicy",
        CARTPOLE,
        policy_kwargs=policy_kwargs,
        replay_buffer_kwargs=replay_buffer_kwargs,
        buffer_size=100,
        reward_learning_rate=3e-4,
    )
    assert policy_kwargs == snapshot and replay_buffer_kwargs == {}
    assert model.reward_model.optimizer.param_groups[0]["lr"] == 3e-4
    DDPG("MlpPolicy", CARTPOLE, policy_kwargs=policy_kwargs, buffer_size=100)  # the same dict works for SB3
    with pytest.raises(ValueError, match=r"reward_learning_rate=, not the policy's"):
        RLAP_MOP("MlpPolicy", CARTPOLE, policy_kwargs={"reward_learning_rate": 1e-3})
    with pytest.raises(ValueError, match="n-step"):
        RLAP_MOP("MlpPolicy", CARTPOLE, n_steps=3)


def test_danger_without_the_normalisation_is_a_clear_error(tmp_path) -> None:
    env = VecNormalize(make_vec_env(CARTPOLE, n_envs=1, seed=0), norm_reward=False)
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs())
    model.learn(80)
    model.save(tmp_path / "model.zip")
    env.save(str(tmp_path / "stats.pkl"))
    loaded = RLAP_MOP.load(tmp_path / "model.zip")
    with pytest.raises(ValueError, match="VecNormalize"):
        loaded.predict(DANGER, plan=True)
    loaded.predict(DANGER)  # the bare policy needs no bounds
    stats = VecNormalize.load(str(tmp_path / "stats.pkl"), make_vec_env(CARTPOLE, n_envs=1))
    loaded.set_env(stats)
    loaded.predict(stats.normalize_obs(DANGER), plan=True)


def test_variants_share_one_machinery() -> None:
    from sb3_rlap.rlap import RLAP, SACUpdates, TD3Updates

    for cls in (RLAP_MOP, RLAP_SOP, RLAP_MOP_TD3, RLAP_MOP_SAC):
        assert issubclass(cls, RLAP)
    assert issubclass(RLAP_MOP, TD3Updates) and issubclass(RLAP_MOP_SAC, SACUpdates)
    assert not issubclass(DDPGBaseline, RLAP)


def test_planners_import_no_stable_baselines3() -> None:
    for path in PLANNERS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            names += [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(name.startswith(("stable_baselines3", "sb3_rlap.rlap", "sb3_rlap.common")) for name in names)


def test_import_sb3_rlap_leaves_the_experiment_side_out() -> None:
    """Nothing of the experiment side beyond what SB3 imports itself (SB3 2.7's logger imports matplotlib; tqdm
    and rich are SB3's own optional imports, for its progress bar)."""

    def loaded(module: str) -> set[str]:
        code = (
            f"import sys, {module}; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'rl_zoo3', 'optuna')"
            " or m.startswith('sb3_rlap.experiments')))"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        return set(ast.literal_eval(out))

    assert loaded("sb3_rlap") <= loaded("stable_baselines3")


def test_every_source_folder_is_an_installed_package() -> None:
    from setuptools import find_packages

    root = PLANNERS.parent
    folders = {
        ".".join(path.parent.relative_to(root.parent).parts)
        for path in root.rglob("*.py")
        if "__pycache__" not in path.parts
    }
    assert folders <= set(find_packages(str(root.parent), include=["sb3_rlap*"]))


def test_bases_out_of_order_fail_where_the_class_is_defined_with_the_order() -> None:
    from sb3_rlap.rlap import MultiObjectivePlanning, TD3Updates

    order = r"DDPG comes before TD3Updates.*class X\(MultiObjectivePlanning, TD3Updates, DDPG\)"
    with pytest.raises(TypeError, match=order):

        class X(MultiObjectivePlanning, DDPG, TD3Updates):
            pass

    class Y(MultiObjectivePlanning, TD3Updates, DDPG):  # the order the message gives
        pass

    assert Y("MlpPolicy", CARTPOLE, **tiny_kwargs()).learn(60).num_timesteps == 60


def test_the_hooks_are_abstract() -> None:
    from sb3_rlap.rlap import RLAP, TD3Updates

    assert {"_planner_arguments", "_critic_value"} <= RLAP.__abstractmethods__

    class NoPlannerSide(TD3Updates, DDPG):
        pass

    with pytest.raises(TypeError, match="abstract method _planner_arguments"):
        NoPlannerSide("MlpPolicy", CARTPOLE, **tiny_kwargs())


def test_a_planner_class_or_factory_replaces_the_built_in_planners() -> None:
    import functools

    from sb3_rlap.planners import MultiObjectivePlanner, PlanResult, SingleObjectivePlanner

    class Centre:
        """Plans the centre of the action box for every state."""

        def plan(self, obs, model, rng):
            return PlanResult(np.zeros((len(obs), self.action_dim), dtype=np.float32), np.ones(len(obs), dtype=int))

    class CentreMOP(Centre, MultiObjectivePlanner):
        pass

    class CentreSOP(Centre, SingleObjectivePlanner):
        pass

    for cls, planner in (
        (RLAP_MOP, CentreMOP),
        (RLAP_SOP, CentreSOP),
        (RLAP_MOP, functools.partial(CentreMOP)),  # a factory is built the same way
    ):
        model = cls("MlpPolicy", CARTPOLE, planner=planner, **tiny_kwargs()).learn(200)
        assert model.planner_class is planner
        assert type(model.planner) in (CentreMOP, CentreSOP) and model.total_planned_steps > 0
        assert not model.planned_pairs.pairs()[1].any()  # every stored plan is the planner's zero action
    with pytest.raises(TypeError, match=r"must build a sb3_rlap\.planners\.Planner"):
        RLAP_MOP("MlpPolicy", CARTPOLE, planner=lambda **arguments: object(), **tiny_kwargs())
    with pytest.raises(ValueError, match="planner must be one of"):
        RLAP_MOP("MlpPolicy", CARTPOLE, planner=3, **tiny_kwargs())
