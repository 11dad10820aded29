"""Reward-model targets for every sign and scale, a blind model caught, fit quality, bound objectives."""

from __future__ import annotations

import warnings

import gymnasium as gym
import mo_gymnasium
import numpy as np
import pytest
import torch as th
from scipy.stats import spearmanr
from stable_baselines3.common.noise import NormalActionNoise

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.reward_model import resolve_targets
from sb3_rlap.common.wrappers import BoundProximityObjectives, UnitLinearReward
from sb3_rlap.rlap import reward_learning
from tests.conftest import CARTPOLE, tiny_kwargs

GRID = np.linspace(-1.0, 1.0, 21, dtype=np.float32)[:, None]
MOUNTAINCAR_BOUNDS = [[-1.2, -np.inf], [0.6, np.inf]]


class TwoScalesEnv(gym.Env):
    """Two objectives of mixed sign, one of order 1e3 and one of order 1e-3, both depending on (s, a).

    The state is drawn afresh each step; ``r0 = 1e3 (0.3 - (a - s0)^2)``, ``r1 = 1e-3 (0.3 - (a + s1)^2)``.
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    reward_space = gym.spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
    state_bounds = np.array([[-1.0, -1.0], [1.0, 1.0]])

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.state = self.np_random.uniform(-1, 1, size=2).astype(np.float32)
        return self.state, {}

    @staticmethod
    def rewards(state: np.ndarray, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64).reshape(-1, 1)[:, 0]
        return np.stack([1e3 * (0.3 - (a - state[0]) ** 2), 1e-3 * (0.3 - (a + state[1]) ** 2)], axis=-1)

    def step(self, action):
        rewards = self.rewards(self.state, action)[0]
        self.t += 1
        self.state = self.np_random.uniform(-1, 1, size=2).astype(np.float32)
        return self.state, rewards, False, self.t >= 50, {}


def predicted_ranking(model, states: np.ndarray, objective: int, truth) -> float:
    """Mean Spearman correlation over ``states`` of the model's predictions and ``truth(state, actions)``."""
    correlations = []
    for state in states:
        obs = th.as_tensor(np.repeat(state[None], len(GRID), axis=0), dtype=th.float32)
        with th.no_grad():
            predicted = model.reward_model(obs, th.as_tensor(GRID))[:, objective].numpy()
        correlations.append(spearmanr(predicted, truth(state, GRID)).statistic)
    return float(np.mean(correlations))


def test_default_fits_mountaincar_fuel_cost() -> None:
    env = mo_gymnasium.make("mo-mountaincarcontinuous-v0")
    noise = NormalActionNoise(np.zeros(1), 0.5 * np.ones(1))  # mountain-car needs exploring pushes
    kwargs = tiny_kwargs(learning_starts=100, action_noise=noise, policy_kwargs=dict(net_arch=[64, 64]))
    model = RLAP_MOP("MlpPolicy", env, state_bounds=MOUNTAINCAR_BOUNDS, planner="torch", **kwargs)
    model.learn(1500)
    assert model.reward_targets == ["standardize", "standardize"]  # both objectives are <= 0
    states = np.array([[-0.5, 0.0], [-1.0, 0.02], [0.4, -0.03], [-0.2, 0.05]], dtype=np.float32)
    fuel = predicted_ranking(model, states, 1, lambda s, a: -(a[:, 0] ** 2))
    print("mountaincar fuel: mean Spearman of 21 actions", fuel)
    assert fuel >= 0.9
    stats = model.planner_stats()
    print({key: value for key, value in stats.items() if "fit" in key or "blind" in key})
    assert stats["rlap/fit_spearman_obj1"] > 0.8 and stats["rlap/fit_r2_obj1"] > 0.5


def test_mixed_signs_and_scales_are_both_fitted(tmp_path) -> None:
    noise = NormalActionNoise(np.zeros(1), 0.5 * np.ones(1))
    kwargs = tiny_kwargs(action_noise=noise, policy_kwargs=dict(net_arch=[64, 64]))
    model = RLAP_MOP("MlpPolicy", TwoScalesEnv(), planner="torch", **kwargs)
    model.learn(1500)
    assert model.reward_targets == ["standardize", "standardize"]
    states = np.random.default_rng(0).uniform(-1, 1, size=(10, 2)).astype(np.float32)
    for j in (0, 1):
        rho = predicted_ranking(model, states, j, lambda s, a, j=j: TwoScalesEnv.rewards(s, a)[:, j])
        print(f"objective {j}: mean Spearman of 21 actions {rho:.3f}")
        assert rho >= 0.9
    # The statistics and the resolved targets survive save/load.
    model.save(tmp_path / "model.zip")
    loaded = RLAP_MOP.load(tmp_path / "model.zip")
    assert loaded.reward_targets == model.reward_targets
    for name in ("reward_count", "reward_mean", "reward_m2", "log_reward_mean", "log_reward_m2"):
        assert th.equal(getattr(loaded.reward_model, name), getattr(model.reward_model, name))
    std = model.reward_model.reward_std()
    assert float(std[0] / std[1]) > 1e5  # the scales the summed loss would otherwise weigh 1e10 : 1
    values = th.zeros((3, 2))
    assert th.equal(loaded.targets().untransform(values), model.targets().untransform(values))
    # Training on after load (a new, empty replay buffer) merges only the new rewards.
    count, mean = float(loaded.reward_model.reward_count), loaded.reward_model.reward_mean.clone()
    loaded.set_env(TwoScalesEnv())
    loaded.learn(200, reset_num_timesteps=False)
    assert 150 <= float(loaded.reward_model.reward_count) - count <= 200
    assert th.allclose(loaded.reward_model.reward_mean, mean, rtol=0.5, atol=1e-4)


def test_auto_keeps_log_for_the_paper_tasks() -> None:
    assert resolve_targets("auto", 2, np.zeros(2), np.array([[0.3, 1e-4], [1.0, 0.5]])) == ["log", "log"]
    assert resolve_targets("auto", 2, np.zeros(2), np.array([[0.3, 0.0]])) == ["log", "standardize"]
    assert resolve_targets("auto", 2, np.array([-1.0, 0.0]), None) == ["standardize", "log"]
    assert resolve_targets(["log", "none"], 2, None, None) == ["log", "none"]
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs()).learn(120)
    assert model.reward_targets == ["log", "log"]
    model = RLAP_MOP("MlpPolicy", "sb3_rlap/Palpation-v0", **tiny_kwargs(action_noise=None)).learn(80)
    assert model.reward_targets == ["log"] * 4


def test_log_that_cannot_represent_a_reward_is_an_error_or_a_warning() -> None:
    env = mo_gymnasium.make("mo-mountaincarcontinuous-v0")
    with pytest.raises(ValueError, match=r"objective 0's reward_space is \[-1, 0\], never > 0: use 'auto'"):
        RLAP_MOP("MlpPolicy", env, state_bounds=MOUNTAINCAR_BOUNDS, reward_transform="log")
    with pytest.raises(ValueError, match="reward_transform has 3 entries"):
        RLAP_MOP("MlpPolicy", CARTPOLE, reward_transform=["log", "log", "none"])
    model = RLAP_MOP("MlpPolicy", TwoScalesEnv(), reward_transform="log", planner="torch", **tiny_kwargs())
    with pytest.warns(RuntimeWarning, match=r"objective 0 is fitted as log r, but .* rewards <= 0") as record:
        model.learn(200)
    assert sum("is fitted as log r" in str(w.message) for w in record) == 2  # once per objective


def test_blind_model_is_caught_and_a_good_one_is_not() -> None:
    good = RLAP_MOP("MlpPolicy", CARTPOLE, planner="torch", **tiny_kwargs())
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*blind.*")
        good.learn(400)
    assert good.total_planned_steps > 0 and not good.blind_warned
    blind = RLAP_MOP("MlpPolicy", CARTPOLE, planner="torch", **tiny_kwargs())
    blind.learn(100)
    first = blind.reward_model.net[0]
    with th.no_grad():
        first.weight[:, -1] = 0.0  # the action input (the last column) no longer reaches the outputs
    blind.reward_learning_rate = 0.0
    blind._n_updates = reward_learning.BLIND_UPDATES  # past the young model's wait: blindness now is the model's
    from stable_baselines3.common.logger import KVWriter, Logger

    class Windows(KVWriter):
        def __init__(self) -> None:
            self.rows: list[dict] = []

        def write(self, key_values, key_excluded, step=0) -> None:
            self.rows.append(dict(key_values))

    windows = Windows()
    blind.set_logger(Logger(None, [windows]))
    with pytest.warns(RuntimeWarning, match="blind to objective 0"):
        blind.learn(300, reset_num_timesteps=False, log_interval=1)
    assert blind.blind_warned == {0, 1}
    # Counted too: blind to the action everywhere, the model is blind at every state probed in each window (the
    # first also holds the states probed before its weights were cut).
    for j in (0, 1):
        fractions = [row[f"rlap/blind_fraction_obj{j}"] for row in windows.rows if f"rlap/blind_fraction_obj{j}" in row]
        assert len(fractions) > 1 and 0 <= fractions[0] <= 1 and set(fractions[1:]) == {1.0}, fractions


def test_bound_objectives_are_planning_only() -> None:
    bounds = [[-np.inf, -0.2, -np.inf, -np.inf], [np.inf, 0.2, np.inf, np.inf]]
    plain, wrapped = gym.make(CARTPOLE), BoundProximityObjectives(gym.make(CARTPOLE), state_bounds=bounds)
    assert wrapped.planning_only_objectives == [2] and wrapped.reward_space.shape == (3,)
    plain.reset(seed=3)
    wrapped.reset(seed=3)
    for action in np.linspace(-1, 1, 30, dtype=np.float32):
        obs, reward, *_, info = plain.step([action])
        _, reward_w, *_, info_w = wrapped.step([action])
        assert reward_w == reward and type(reward_w) is type(reward)  # the critic's reward, bit for bit
        np.testing.assert_array_equal(info_w["vector_reward"][:2], info["vector_reward"])
        assert info_w["vector_reward"][2] == pytest.approx(np.exp(-10 * abs(obs[1]) / 0.2))
    # A plain Gymnasium env (one scalar reward): its reward, then the bound objectives.
    pendulum = BoundProximityObjectives(
        UnitLinearReward(mo_gymnasium.make("mo-mountaincarcontinuous-v0")), MOUNTAINCAR_BOUNDS
    )
    assert pendulum.planning_only_objectives == [2]
    model = RLAP_MOP(
        "MlpPolicy", BoundProximityObjectives(gym.make("Pendulum-v1"), [[-1, -1, -8], [1, 1, 8]]), buffer_size=100
    )
    assert model.reward_dim == 4 and model.reward_targets is None
