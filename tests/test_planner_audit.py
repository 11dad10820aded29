"""The counterfactual planner audit (issue 19): branches replayed from copies, training left unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import SubprocVecEnv

from sb3_rlap import RLAP_MOP, PlannerAuditCallback
from sb3_rlap.rlap.planner_audit import copy_env, summarize

ENV = "sb3_rlap/MOCartPole-v1"
SMALL = dict(
    planner="torch", learning_starts=100, planner_kwargs=dict(n_generations=3), policy_kwargs=dict(net_arch=[16])
)


def audited_model(horizon: int) -> tuple[RLAP_MOP, PlannerAuditCallback]:
    model = RLAP_MOP("MlpPolicy", ENV, seed=0, **SMALL)
    callback = PlannerAuditCallback(audit_freq=100, n_states=4, horizon=horizon)
    callback.init_callback(model)
    model.env.reset()  # type: ignore[union-attr]
    return model, callback


def audit_from(model: RLAP_MOP, callback: PlannerAuditCallback, state: list[float], plan: float, own: float) -> None:
    cart = model.env.envs[0].unwrapped  # type: ignore[union-attr]
    cart.state = np.array(state, dtype=float)
    callback.audit(np.array([0]), np.array([[plan]]), np.array([[own]]), np.zeros(1), np.zeros(1), np.ones(1, bool))


def test_full_force_saves_the_falling_pole_and_the_opposite_force_does_not() -> None:
    # theta just inside its 0.3 rad bound, falling at 0.2 rad/s: with F = +80 N theta's acceleration is strongly
    # negative (the cart runs under the pole) and one 10 ms step stays inside; with F = -80 N it crosses.
    model, callback = audited_model(horizon=1)
    audit_from(model, callback, [0.299, 0.2, 0.0, 0.0], plan=1.0, own=-1.0)
    (state,) = callback.history
    assert not state.plan_failed and state.policy_failed
    assert state.plan_return > state.policy_return
    figures = summarize(callback.history)
    assert figures["audit/plan_failure_rate"] == 0.0 and figures["audit/policy_failure_rate"] == 1.0
    assert figures["audit/plan_better_fraction"] == 1.0


def test_no_force_saves_a_pole_falling_past_the_bound() -> None:
    # At 3 rad/s, theta moves 0.03 rad in one step: no force (at most 80 N) can keep it below 0.3 rad.
    model, callback = audited_model(horizon=1)
    audit_from(model, callback, [0.299, 3.0, 0.0, 0.0], plan=1.0, own=-1.0)
    (state,) = callback.history
    assert state.plan_failed and state.policy_failed


def test_the_audit_leaves_the_training_env_and_the_window_bounded() -> None:
    model, callback = audited_model(horizon=10)
    cart = model.env.envs[0].unwrapped  # type: ignore[union-attr]
    for _ in range(6):
        audit_from(model, callback, [0.1, 0.0, 0.0, 0.0], plan=0.5, own=0.0)
    assert np.array_equal(cart.state, [0.1, 0.0, 0.0, 0.0]) and cart.steps == 0
    assert len(callback.window) == 4  # n_states per window
    assert all(not s.plan_failed for s in callback.history)  # 10 steps from near upright do not fail


def test_seeded_training_is_the_same_with_the_audit_on() -> None:
    runs = []
    for audit in (False, True):
        model = RLAP_MOP("MlpPolicy", ENV, seed=1, **SMALL)
        callback = PlannerAuditCallback(audit_freq=200, n_states=8) if audit else None
        model.learn(600, callback=callback)
        runs.append((model.total_planned_steps, [p.detach().clone() for p in model.policy.parameters()]))
        if callback is not None:
            assert 0 < len(callback.history) <= 8 * 3
            assert model.plan_listener is None  # unhooked after training
    assert runs[0][0] == runs[1][0] > 0
    assert all(np.array_equal(a.numpy(), b.numpy()) for a, b in zip(runs[0][1], runs[1][1], strict=True))


def test_the_audit_needs_envs_in_this_process() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env(f"sb3_rlap:{ENV}", n_envs=2, vec_env_cls=SubprocVecEnv)  # "module:id" registers it there
    model = RLAP_MOP("MlpPolicy", env, seed=0, **SMALL)
    with pytest.raises(TypeError, match="DummyVecEnv"):
        model.learn(10, callback=PlannerAuditCallback())
    env.close()


@pytest.mark.parametrize("env_id", [ENV, "InvertedPendulum-v5"])
def test_a_copy_goes_on_from_the_same_state(env_id: str) -> None:
    # MuJoCo's envs pickle through EzPickle, so copy.deepcopy rebuilds a fresh simulator; the audit's copy
    # must instead continue the training env's episode: same observations, same random stream.
    if env_id.startswith("Inverted"):
        pytest.importorskip("mujoco")
    import copy

    import gymnasium as gym

    env = gym.make(env_id)
    env.reset(seed=3)
    push = np.full(env.action_space.shape, 0.5, dtype=np.float32)
    for _ in range(4):
        env.step(push)
    duplicate, naive = copy_env(env), copy.deepcopy(env)
    expected = [env.step(push)[0] for _ in range(3)]
    assert all(np.array_equal(duplicate.step(push)[0], obs) for obs in expected)
    assert np.array_equal(duplicate.reset()[0], env.reset()[0])
    if env_id.startswith("Inverted"):  # the failure copy_env exists for: a deepcopy starts over
        assert not np.array_equal(naive.step(push)[0], expected[0])


def test_a_monitor_log_file_is_not_copied_and_its_counters_are(tmp_path) -> None:
    # SB3's Monitor(env, filename), what rl-zoo3 and most scripts train on, holds an open log file.
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make(ENV), str(tmp_path / "run"))
    log = tmp_path / "run.monitor.csv"
    env.reset(seed=0)
    while not env.step(np.ones(1, dtype=np.float32))[2]:  # push until the pole falls: one episode logged
        pass
    env.reset()
    for _ in range(3):
        env.step(np.zeros(1, dtype=np.float32))
    logged = log.read_text()
    duplicate = copy_env(env)
    assert duplicate.results_writer is None and env.results_writer is not None
    assert duplicate.episode_returns == env.episode_returns and duplicate.rewards == env.rewards
    assert duplicate.total_steps == env.total_steps and duplicate.t_start == env.t_start
    while not duplicate.step(np.ones(1, dtype=np.float32))[2]:  # the copy's episode ends: counted, not written
        pass
    assert len(duplicate.episode_returns) == 2 and len(env.episode_returns) == 1
    assert log.read_text() == logged
    while not env.step(np.ones(1, dtype=np.float32))[2]:  # the original still writes its own
        pass
    assert len(log.read_text().splitlines()) == len(logged.splitlines()) + 1


def zoo_model(tmp_path, **hyperparams) -> RLAP_MOP:
    """An RLAP-MOP model on the envs rl-zoo3's ExperimentManager builds (Monitor log files, VecNormalize...)."""
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_rlap.experiments.zoo import default_config_file, register_with_rl_zoo3

    register_with_rl_zoo3()
    small = dict(learning_starts=100, planner_kwargs=dict(population_size=8, n_generations=2), planner="torch")
    experiment = ExperimentManager(
        argparse.Namespace(),
        "rlap_mop",
        ENV,
        str(tmp_path),
        n_timesteps=300,
        eval_freq=-1,
        hyperparams={**small, "policy_kwargs": "dict(net_arch=[16])", **hyperparams},
        config=default_config_file("rlap_mop", ENV),
        seed=0,
        verbose=0,
        device="cpu",
    )
    model, _ = experiment.setup_experiment()
    return model


def test_the_audit_runs_on_rl_zoo3_and_make_vec_env_envs(tmp_path) -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    zoo = zoo_model(tmp_path / "zoo", normalize=True)
    assert isinstance(zoo.env, VecNormalize) and zoo.env.venv.envs[0].results_writer is not None
    vec = make_vec_env(ENV, n_envs=2, seed=0, monitor_dir=str(tmp_path / "monitor"))
    made = RLAP_MOP(
        "MlpPolicy",
        VecMonitor(VecNormalize(vec)),
        seed=0,
        **{**SMALL, "planner_kwargs": dict(n_generations=3, population_size=8)},
    )
    for model in (zoo, made):
        callback = PlannerAuditCallback(audit_freq=100, n_states=4, horizon=3)
        model.learn(300, callback=callback)
        assert callback.history and model.total_planned_steps > 0


def test_a_vec_wrapper_the_audit_cannot_replay_stops_training_at_its_start(tmp_path) -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecFrameStack

    stacked_bounds = [[-1.0] * 8, [1.0] * 8]  # two stacked observations
    for model in (
        zoo_model(tmp_path, frame_stack=2, state_bounds=stacked_bounds),  # rl-zoo3's frame_stack: a VecFrameStack
        RLAP_MOP("MlpPolicy", VecFrameStack(make_vec_env(ENV), 2), seed=0, state_bounds=stacked_bounds),
    ):
        with pytest.raises(TypeError, match=r"cannot replay VecFrameStack.*FrameStackObservation"):
            model.learn(10, callback=PlannerAuditCallback())
        assert model.num_timesteps == 0
