"""Robustness: bad input, bad numbers, VecNormalize, several envs, resume, determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from sb3_rlap import RLAP_MOP, RLAP_SOP
from tests.conftest import CARTPOLE, tiny_kwargs


class Corrupt(gym.Wrapper):
    """Puts NaN in the observation or in the reward vector from step ``start`` on, every ``every`` steps."""

    def __init__(self, env: gym.Env, where: str, start: int = 60, every: int = 7) -> None:
        super().__init__(env)
        self.where, self.start, self.every, self.count = where, start, every, 0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.count += 1
        if self.count >= self.start and self.count % self.every == 0:
            if self.where == "obs":
                obs = np.full_like(obs, np.nan)
            else:
                info["vector_reward"] = np.array([np.nan, 1.0], dtype=np.float32)
        return obs, reward, terminated, truncated, info


class VaryingRewardLength(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["vector_reward"] = np.ones(3, dtype=np.float32)
        return obs, reward, terminated, truncated, info


# ------------------------------------------------------------------------------ clear errors, early
@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"state_bounds": np.zeros((2, 3))}, ValueError, r"state_bounds must have shape \(2, obs_dim\) = \(2, 4\)"),
        ({"state_bounds": [[1, 0, 0, 0], [-1, 0, 0, 0]]}, ValueError, "low > high in dimensions"),
        ({"state_bounds": [[-np.inf] * 4, [np.inf] * 4]}, ValueError, "no bounded dimension"),
        ({"danger_fraction": 0.0}, ValueError, r"danger_fraction must be in \(0, 1\]"),
        ({"danger_fraction": 1.2}, ValueError, r"danger_fraction must be in \(0, 1\]"),
        ({"primary_objective": 5}, ValueError, r"primary_objective must be in \[0, reward_dim=2\)"),
        (
            {"planning_objectives": [0, 2]},
            ValueError,
            r"planning_objectives must be distinct indices in \[0, reward_dim=2\), got \[0, 2\]",
        ),
        ({"planning_objectives": []}, ValueError, "planning_objectives must be distinct"),
        (
            {"objective_weights": [1.0, 1.0, 1.0]},
            ValueError,
            r"planner_kwargs\['objective_weights'\] must have one weight per objective",
        ),
        ({"population_size": 3}, ValueError, "population_size must be >= 4"),
        ({"n_candidates": 9}, ValueError, r"n_candidates must be in \[1, population_size=8\]"),
        ({"planner": "cma"}, ValueError, "planner must be one of"),
        ({"reward_transform": "sqrt"}, ValueError, "reward_transform must be one of"),
        ({"selection": "best"}, ValueError, "selection must be one of"),
    ],
)
def test_bad_arguments_fail_at_construction(kwargs, error, message):
    with pytest.raises(error, match=message):
        RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(**kwargs))


def test_dict_observations_are_rejected_as_sb3_does():
    env = gym.make("sb3_rlap/MOCartPole-v0")
    env = gym.wrappers.TransformObservation(
        env, lambda obs: {"state": obs}, spaces.Dict({"state": env.observation_space})
    )
    with pytest.raises(ValueError, match="MultiInputPolicy"):
        RLAP_MOP("MlpPolicy", env)


def test_image_observations_are_rejected():
    env = gym.make("sb3_rlap/MOCartPole-v0")
    image = spaces.Box(0, 255, (8, 8, 3), np.uint8)
    env = gym.wrappers.TransformObservation(env, lambda obs: np.zeros((8, 8, 3), np.uint8), image)
    with pytest.raises(ValueError, match=r"1-D gymnasium\.spaces\.Box"):
        RLAP_MOP("MlpPolicy", env, reward_dim=2, state_bounds=np.ones((2, 192)) * [[-1], [1]])


def test_varying_reward_length_fails_on_the_first_step():
    model = RLAP_MOP("MlpPolicy", VaryingRewardLength(gym.make(CARTPOLE)), **tiny_kwargs())
    with pytest.raises(ValueError, match="with 3 objectives but the reward model has reward_dim=2"):
        model.learn(5)


def test_mo_env_whose_vector_does_not_match_its_reward_space():
    env = gym.make("sb3_rlap/mo-cartpole-v0")
    env.unwrapped.reward_space = spaces.Box(0, 1, (3,))
    with pytest.raises(ValueError, match=r"reward vector of shape \(2,\) but its reward_space has shape \(3,\)"):
        RLAP_MOP("MlpPolicy", env, **tiny_kwargs(objective_weights=None)).learn(5)


# ------------------------------------------------------------------------------------ bad numbers
def test_nan_observations_fall_back_to_the_policy_and_are_counted():
    env = Corrupt(gym.make(CARTPOLE), "obs", start=1, every=1)
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs(learning_starts=0))
    model._last_obs = np.array([[np.nan, 0.0, 0.29, 0.0]], dtype=np.float32)
    model.action_noise = None
    with pytest.warns(RuntimeWarning, match="fell back to the policy's action"):
        model._sample_action(0, None, 1)
    assert model.planner_fallbacks == 1 and model.total_planned_steps == 0


def test_nan_reward_model_output_falls_back():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(learning_starts=0))
    with th.no_grad():
        model.policy.reward_model.net[0].weight.fill_(np.nan)
    model._last_obs = np.array([[0.29, 0.0, 0.0, 0.0]], dtype=np.float32)
    with pytest.warns(RuntimeWarning, match="fell back"):
        _, action = model._sample_action(0, None, 1)
    assert np.isfinite(action).all() and model.planner_fallbacks == 1


def test_nan_reward_vectors_are_left_out_of_the_fit():
    model = RLAP_MOP("MlpPolicy", Corrupt(gym.make(CARTPOLE), "reward"), **tiny_kwargs())
    with pytest.warns(RuntimeWarning, match="left out of the reward model's fit"):
        model.learn(300)
    assert model.nonfinite_reward_rows > 0
    assert all(th.isfinite(p).all() for p in model.policy.reward_model.parameters())


def test_nan_loss_stops_training_with_a_clear_error():
    model = RLAP_MOP("MlpPolicy", Corrupt(gym.make(CARTPOLE), "obs", start=20, every=1), **tiny_kwargs())
    before = [p.clone() for p in model.critic.parameters()]
    with pytest.raises(RuntimeError, match="critic loss is nan: training stopped before the optimizer step"):
        model.learn(300)
    assert all(th.equal(a, b) for a, b in zip(before, model.critic.parameters()))


# ------------------------------------------------------------------------------------ VecNormalize
def test_danger_is_judged_on_raw_observations_and_the_planner_sees_normalised_ones():
    env = VecNormalize(make_vec_env(CARTPOLE, n_envs=1, seed=0), norm_reward=False, clip_obs=1.0)
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs(learning_starts=0))
    # Statistics that map the raw angle 0.29 (in danger) to a normalised 0.0 (looks safe).
    env.obs_rms.mean = np.array([0.29, 0.0, 0.0, 0.0])
    env.obs_rms.var = np.ones(4)

    def step_from(raw: np.ndarray) -> None:
        # What SB3's collect_rollouts holds: the observation before VecNormalize and the normalised one.
        model._last_original_obs = raw
        model._last_obs = env.normalize_obs(raw).astype(np.float32)
        model._sample_action(0, None, 1)

    seen = []
    planner_plan = model.planner.plan
    model.planner.plan = lambda obs, *args: seen.append(obs.clone()) or planner_plan(obs, *args)
    raw = np.array([[0.29, 0.0, 0.0, 0.0]])
    step_from(raw)
    assert len(seen) == 1  # planned although the normalised observation is at the centre
    np.testing.assert_allclose(seen[0].numpy(), model._last_obs, atol=1e-6)  # ... on the normalised one
    np.testing.assert_allclose(model.planned_pairs.pairs()[0], raw, atol=1e-5)  # pairs kept raw
    # And a raw-safe observation that normalises far out does not plan.
    step_from(np.zeros((1, 4)))
    assert len(seen) == 1
    # VecNormalize's clip: with std 0.01 the raw angle 0.29 normalises to 29, clipped to 1, which unnormalises to
    # a safe 0.01: judged on the observation before VecNormalize, it plans.
    env.obs_rms.mean, env.obs_rms.var = np.zeros(4), np.full(4, 1e-4)
    assert abs(env.unnormalize_obs(env.normalize_obs(raw))[0, 0]) < 0.02
    step_from(raw)
    assert len(seen) == 2


def test_learn_with_vecnormalize():
    env = VecNormalize(make_vec_env(CARTPOLE, n_envs=2, seed=0))
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs())
    model.learn(300)
    assert model.total_planned_steps > 0


# ----------------------------------------------------------------------------------- several envs
@pytest.mark.parametrize("n_envs", [1, 2, 4])
@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_several_envs(n_envs, vec_env_cls):
    # The "module:id" form imports sb3_rlap (which registers the env) in each subprocess.
    env = make_vec_env(f"sb3_rlap:{CARTPOLE}", n_envs=n_envs, seed=0, vec_env_cls=vec_env_cls)
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs(planned_batch_size=8))
    model.learn(100 * n_envs + 100)
    assert model.total_planned_steps > 0
    # lambda grew once per finished episode of any env.
    np.testing.assert_allclose(model.current_msd_coef, 1.05**model._episode_num)
    # One planned-pairs buffer for the whole algorithm, holding the H newest pairs of all envs.
    assert model.planned_pairs.observations.shape == (8, 4)
    assert len(model.planned_pairs) == min(8, model.total_planned_steps)
    env.close()


# ----------------------------------------------------------------------------------------- resume
@pytest.mark.parametrize("algo", [RLAP_MOP, RLAP_SOP])
def test_resume_continues_where_it_stopped(algo, tmp_path):
    model = algo("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model.learn(300)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffer")

    loaded = algo.load(tmp_path / "model", env=make_vec_env(CARTPOLE, n_envs=1, seed=1))
    loaded.load_replay_buffer(tmp_path / "buffer")
    assert loaded.current_msd_coef == model.current_msd_coef
    assert loaded.num_timesteps == 300 and loaded._episode_num == model._episode_num
    np.testing.assert_array_equal(loaded.planned_pairs.pairs()[0], model.planned_pairs.pairs()[0])
    np.testing.assert_array_equal(loaded.replay_buffer.vector_rewards, model.replay_buffer.vector_rewards)
    step_before = float(loaded.policy.reward_model.optimizer.state_dict()["state"][0]["step"])

    episodes = loaded._episode_num
    loaded.learn(200, reset_num_timesteps=False)
    assert loaded.num_timesteps == 500  # logs continue from 300
    assert loaded.current_msd_coef == pytest.approx(model.current_msd_coef * 1.05 ** (loaded._episode_num - episodes))
    step_after = float(loaded.policy.reward_model.optimizer.state_dict()["state"][0]["step"])
    assert step_after == step_before + 200  # Adam's state went on, not restarted


def test_set_env_to_a_new_env_with_the_same_spaces():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model.learn(150)
    model.set_env(make_vec_env(CARTPOLE, n_envs=1, seed=5))
    model.learn(150, reset_num_timesteps=False)
    assert model.num_timesteps >= 300


# ---------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("backend", ["pymoo", "torch"])
@pytest.mark.parametrize("algo", [RLAP_MOP, RLAP_SOP])
def test_same_seed_same_actions_and_parameters(algo, backend):
    runs = []
    for _ in range(2):
        model = algo("MlpPolicy", CARTPOLE, **tiny_kwargs(seed=3, planner=backend))
        model.learn(250)
        obs = np.array([[0.27, 0.1, 0.0, 0.0], [0.0, 0.0, 0.7, 0.0]], dtype=np.float32)
        assert model.total_planned_steps > 0
        runs.append((model.predict(obs, deterministic=True, plan=True)[0], model.policy.state_dict()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    for key, value in runs[0][1].items():
        th.testing.assert_close(value, runs[1][1][key], rtol=0, atol=0)
