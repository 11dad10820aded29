"""RLAP_SOP and RLAP_MOP as SB3 algorithms: learning, planning, the MSD term, lambda, save/load, logs."""

from __future__ import annotations

import copy
import glob
import os

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import KVWriter, Logger, configure
from stable_baselines3.td3.policies import TD3Policy
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_rlap import RLAP_MOP, RLAP_SOP, DDPGBaseline
from sb3_rlap.common.policies import RLAPPolicy
from sb3_rlap.rlap import RLAP
from tests.conftest import CARTPOLE, tiny_base_kwargs, tiny_kwargs

ALGOS = [RLAP_MOP, RLAP_SOP]


def actor_params(model) -> th.Tensor:
    return th.cat([p.detach().flatten() for p in model.actor.parameters()])


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("n_envs", [1, 2])
def test_learn_plans_and_the_msd_term_moves_the_actor(algo, n_envs, tmp_path):
    env = make_vec_env(CARTPOLE, n_envs=n_envs, seed=0)
    model = algo("MlpPolicy", env, **tiny_kwargs())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(400, log_interval=1)

    assert model.total_planned_steps > 0
    assert len(model.planned_pairs) == model.planned_pairs.capacity
    # lambda grew once per finished episode.
    assert model._episode_num > 0
    np.testing.assert_allclose(model.current_msd_coef, 1.05**model._episode_num, rtol=1e-9)

    log = np.genfromtxt(tmp_path / "progress.csv", delimiter=",", names=True, deletechars="")
    assert np.nanmax(log["rlap/msd_loss"]) > 0
    assert np.nanmax(log["rlap/planned_fraction"]) > 0
    assert np.nanmin(log["rlap/reward_model_loss"]) > 0

    # The same run without the MSD term ends with a different actor.
    no_msd = algo("MlpPolicy", make_vec_env(CARTPOLE, n_envs=n_envs, seed=0), **tiny_kwargs(msd_coef=0.0))
    no_msd.learn(400)
    assert not th.allclose(actor_params(model), actor_params(no_msd))


def test_only_envs_in_danger_plan():
    model = RLAP_MOP("MlpPolicy", make_vec_env(CARTPOLE, n_envs=2, seed=0), **tiny_kwargs(learning_starts=0))
    model._last_obs = np.array([[0.0, 0.0, 0.0, 0.0], [0.29, 0.0, 0.0, 0.0]], dtype=np.float32)
    model.policy.actor.mu[-2].bias.data.fill_(10.0)  # tanh -> the policy says +1 everywhere
    model.action_noise = None
    _, buffer_action = model._sample_action(0, None, 2)
    assert buffer_action[0, 0] == pytest.approx(1.0, abs=1e-4)  # the safe env keeps the policy's action
    assert model.total_planned_steps == 1 and len(model.planned_pairs) == 1
    np.testing.assert_allclose(model.planned_pairs.pairs()[0][0], model._last_obs[1])


def test_warm_up_does_not_plan():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(learning_starts=10_000))
    model.learn(200)
    assert model.total_planned_steps == 0


def test_separate_learning_rates_and_rmsprop():
    model = RLAP_MOP(
        "MlpPolicy",
        CARTPOLE,
        **tiny_kwargs(
            learning_rate=1e-3,
            actor_learning_rate=lambda progress: 2.5e-5 * (1 + progress) / 2,
            policy_kwargs=dict(net_arch=[50], optimizer_class=th.optim.RMSprop),
        ),
    )
    assert isinstance(model.actor.optimizer, th.optim.RMSprop)
    assert isinstance(model.policy.reward_model.optimizer, th.optim.Adam)  # the paper's reward model
    model.learn(120)
    critic_lr = model.critic.optimizer.param_groups[0]["lr"]
    actor_lr = model.actor.optimizer.param_groups[0]["lr"]
    assert critic_lr == pytest.approx(1e-3)
    assert 0 < actor_lr < 2.5e-5  # the schedule was applied


def test_reward_model_lives_in_the_policy_with_one_output_per_objective():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    obs = th.zeros(3, 4)
    actions = th.zeros(3, 1)
    assert model.policy.reward_model(obs, actions).shape == (3, 2)
    assert any(name.startswith("reward_model.") for name in model.policy.state_dict())


@pytest.mark.parametrize("algo", ALGOS)
def test_save_load_round_trip(algo, tmp_path):
    model = algo("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model.learn(300)
    model.save(tmp_path / "model.zip")
    loaded = algo.load(tmp_path / "model.zip", env=gym.make(CARTPOLE))

    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.2, 0.2, size=(16, 4)).astype(np.float32)
    obs[:8, 0] = 0.28  # in the dangerous region
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    with th.no_grad():
        o, a = th.as_tensor(obs), th.zeros(16, 1)
        np.testing.assert_array_equal(model.policy.reward_model(o, a).numpy(), loaded.policy.reward_model(o, a).numpy())
    planned = model.predict(obs, deterministic=True, plan=True)[0]
    np.testing.assert_array_equal(planned, loaded.predict(obs, deterministic=True, plan=True)[0])
    assert not np.allclose(planned[:8], model.predict(obs[:8], deterministic=True)[0])  # planning changed them
    np.testing.assert_array_equal(planned[8:], model.predict(obs[8:], deterministic=True)[0])  # safe: untouched

    # The training state continues: lambda, planned pairs and the reward model's optimizer.
    assert loaded.current_msd_coef == model.current_msd_coef
    np.testing.assert_array_equal(loaded.planned_pairs.pairs()[1], model.planned_pairs.pairs()[1])
    saved_state = model.policy.reward_model.optimizer.state_dict()["state"]
    loaded_state = loaded.policy.reward_model.optimizer.state_dict()["state"]
    assert saved_state.keys() == loaded_state.keys() and len(saved_state) > 0
    th.testing.assert_close(saved_state[0]["exp_avg"], loaded_state[0]["exp_avg"])

    # Policy-only saving carries the reward model too.
    model.policy.save(tmp_path / "policy.pt")
    policy = RLAPPolicy.load(tmp_path / "policy.pt")
    with th.no_grad():
        np.testing.assert_array_equal(policy.reward_model(o, a).numpy(), model.policy.reward_model(o, a).numpy())


def test_single_observation_predict_with_planning():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    obs = np.array([0.29, 0.0, 0.0, 0.0], dtype=np.float32)  # in the dangerous region
    stream = copy.deepcopy(model.inference_planner_rng)  # the numbers predict's planner is about to draw
    action, _ = model.predict(obs, deterministic=True, plan=True)
    own, _ = model.predict(obs, deterministic=True)
    assert action.shape == own.shape == (1,)
    # The planner's action for that state (the paper mode executes every plan), not the policy's.
    planned, rows, _, _ = model._plan(obs[None], model.policy.scale_action(own[None]), stream)
    assert list(rows) == [0]
    np.testing.assert_array_equal(action, model.policy.unscale_action(planned)[0])
    assert not np.allclose(action, own, atol=1e-3)


def test_tensorboard_event_file_holds_the_rlap_scalars(tmp_path):
    model = RLAP_MOP("MlpPolicy", CARTPOLE, tensorboard_log=str(tmp_path), **tiny_kwargs())
    model.learn(400, log_interval=1)
    (event_file,) = glob.glob(os.path.join(tmp_path, "RLAP_MOP_1", "events.out.tfevents.*"))
    tags = set(EventAccumulator(event_file).Reload().Tags()["scalars"])
    expected = {
        "rlap/planned_fraction",
        "rlap/planner_ms",
        "rlap/pareto_size",
        "rlap/msd_coef",
        "rlap/msd_loss",
        "rlap/reward_model_loss",
        "train/critic_loss",
        "train/actor_learning_rate",
    }
    assert expected <= tags


class _Windows(KVWriter):
    """Every dumped log window, as a dict."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.rows.append(dict(key_values))


def test_a_window_without_a_plan_logs_no_planner_time_or_front_size():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(learning_starts=150))
    windows = _Windows()
    model.set_logger(Logger(None, [windows]))
    model.learn(400, log_interval=1)
    planned = [row for row in windows.rows if row["rlap/planner_calls"] > 0]
    unplanned = [row for row in windows.rows if row["rlap/planner_calls"] == 0]
    assert planned and unplanned  # the warm-up's windows plan nothing
    assert all("rlap/planner_ms" in row and "rlap/pareto_size" in row for row in planned)
    assert not any("rlap/planner_ms" in row or "rlap/pareto_size" in row for row in unplanned)
    assert all("rlap/planned_fraction" in row for row in windows.rows)  # 0 there is a value: no plan was due


def test_mo_gymnasium_env_is_wrapped_in_linear_reward(capsys):
    model = RLAP_MOP("MlpPolicy", gym.make("sb3_rlap/mo-cartpole-v0"), verbose=1, **tiny_kwargs())
    assert "LinearReward" in capsys.readouterr().out
    model.learn(120)
    assert model.replay_buffer.vector_rewards[:100].max() > 0


def test_ddpg_baseline_is_sb3_ddpg_with_an_actor_learning_rate():
    model = DDPGBaseline("MlpPolicy", CARTPOLE, **tiny_base_kwargs(actor_learning_rate=1e-4))
    model.learn(300)
    assert type(model.policy) is TD3Policy and not hasattr(model.policy, "reward_model")
    assert not isinstance(model, RLAP) and type(model.replay_buffer) is ReplayBuffer
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    # Works on an env with no reward vector and no bounds, like SB3's DDPG.
    DDPGBaseline("MlpPolicy", "Pendulum-v1", **tiny_base_kwargs()).learn(60)


# --------------------------------------------------------------------------------- bad input
def test_non_box_action_space_is_rejected():
    with pytest.raises(TypeError, match=r"spaces\.Box"):
        RLAP_MOP("MlpPolicy", "CartPole-v1")


@pytest.mark.parametrize("primary", [2, -1])
def test_primary_objective_out_of_range(primary):
    with pytest.raises(ValueError, match=r"primary_objective must be in \[0, reward_dim=2\)"):
        RLAP_MOP("MlpPolicy", CARTPOLE, planner_kwargs=dict(primary_objective=primary))


def test_no_bounds_anywhere():
    with pytest.raises(ValueError, match=r"no bounds for the dangerous region: pass state_bounds"):
        RLAP_MOP("MlpPolicy", "Pendulum-v1", reward_dim=2)


def test_rewards_missing_from_info_fail_on_the_first_step_naming_linear_reward():
    bounds = [[-1.0, -1.0, -8.0], [1.0, 1.0, 8.0]]
    model = RLAP_SOP("MlpPolicy", "Pendulum-v1", reward_dim=2, state_bounds=bounds)
    with pytest.raises(ValueError, match="LinearReward") as error:
        model.learn(10)
    assert "info['vector_reward']" in str(error.value)
    assert model.num_timesteps == 1


def test_the_front_size_counts_the_states_it_is_divided_by_under_the_guard():
    # Under planning="guarded" rejected plans still searched a front: the size is summed and divided over the
    # same planned states, so it never exceeds the population.
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="guarded"))
    windows = _Windows()
    model.set_logger(Logger(None, [windows]))
    model.learn(600, log_interval=1)
    planned = [row for row in windows.rows if "rlap/pareto_size" in row]
    assert any(row.get("rlap/plan_rejected_fraction", 0) > 0 for row in planned)  # the guard rejected some
    assert all(1 <= row["rlap/pareto_size"] <= model.planner.population_size for row in planned)
    assert all(row["rlap/front_spread"] >= 0 for row in planned)


def test_the_front_spread_tells_a_collapsed_front_from_a_spread_one():
    from sb3_rlap.planners.torch_backend import TorchNSGA2Planner

    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    planner = TorchNSGA2Planner(1, 8, 2, [0, 1], 0, 3, "q_then_primary", np.ones(2))
    obs = th.zeros(2, 4)
    collapsed = th.zeros(2, 8, 1)  # every member the same action: one point, whatever the front's size
    spread = th.linspace(-1, 1, 8).repeat(2, 1).unsqueeze(-1)
    rank = th.zeros(2, 8, dtype=th.long)
    with th.no_grad():
        _, sizes, zero = planner.choose(obs, collapsed, rank, model.planning_model)
        _, _, wide = planner.choose(obs, spread, rank, model.planning_model)
    assert (sizes == 8).all() and th.equal(zero, th.zeros(2))
    assert (wide > 0).all()
