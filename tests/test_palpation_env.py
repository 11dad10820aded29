"""Tests of the soft-finger palpation env: checkers, rewards, seeding, physics, episode logic, controller, render."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_rlap.envs
from sb3_rlap.envs.palpation import OBS_SCALE, MOPalpationEnv, euler_to_matrix, proportional_controller

sb3_rlap.envs.register_envs()


def tcp_state(env: MOPalpationEnv, tip_x: float, tip_z: float, bend: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """SI state whose *unloaded* finger (bent by ``bend``, pitched by ``bend`` so that it points down) has its tip at
    ``(tip_x, 0, tip_z)``."""
    rot = euler_to_matrix(roll, bend, 0.0)
    length = env.finger_length
    if bend > 0:
        local = np.array([length * (1 - math.cos(bend)) / bend, 0.0, length * (1 - math.sin(bend) / bend)])
    else:
        local = np.zeros(3)
    tcp = np.array([tip_x, 0.0, tip_z]) - rot @ local
    return np.concatenate([tcp, [roll, bend, 0.0, -bend * env.tendon_offset]])


def hold(env: MOPalpationEnv, state: np.ndarray) -> tuple[np.ndarray, bool, bool, dict]:
    """Put the env in ``state`` and take one step with a zero action."""
    env.reset(seed=0)
    env.state = np.array(state, dtype=float)
    _, reward, terminated, truncated, info = env.step(np.zeros(7, dtype=np.float32))
    return reward, terminated, truncated, info


def run_controller(d_begin: float, seeds: range, policy: str = "controller") -> tuple[float, list[int | None]]:
    """Success rate of the proportional controller (or a random policy) and the first in-band step per episode."""
    env = MOPalpationEnv(d_begin=d_begin)
    env.action_space.seed(123)
    successes, first_steps = 0, []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        first = None
        for t in range(env.max_steps):
            action = proportional_controller(obs, env) if policy == "controller" else env.action_space.sample()
            obs, _, terminated, truncated, info = env.step(action)
            if info["in_band"] and first is None:
                first = t + 1
            if terminated or truncated:
                break
        successes += int(info["is_success"])
        first_steps.append(first)
    return successes / len(seeds), first_steps


# ---------------------------------------------------------------------------------------------- checkers and API
def test_sb3_form_passes_sb3_and_gymnasium_checkers():
    env = gym.make("sb3_rlap/Palpation-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env)
        # Gymnasium always warns that a wrapped env is not its unwrapped version: the SB3 form *is* a wrapper.
        warnings.filterwarnings("ignore", message=".*is different from the unwrapped version.*")
        # Its render and close checks re-make the env from its spec, which Gymnasium cannot do for a wrapper whose
        # recorded kwargs hold an array (the LinearReward weights); the MO form's check below covers them.
        gym_check_env(env, skip_render_check=True, skip_close_check=True)
    _, reward, *_rest, info = env.step(env.action_space.sample())
    assert isinstance(reward, float)
    assert reward == pytest.approx(float(np.sum(info["vector_reward"])), rel=1e-6)


def test_mo_form_passes_gymnasium_checker_apart_from_its_vector_reward():
    env = gym.make("sb3_rlap/mo-palpation-v0", render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*reward returned by `step\\(\\)` must be a float.*")
        gym_check_env(env)
    assert env.reward_dim == 4 and env.reward_space.shape == (4,)
    np.testing.assert_array_equal(env.reward_space.high, [2.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(env.reward_space.low, np.zeros(4))


def test_mo_rewards_lie_in_reward_space_and_info_has_the_physics_every_step():
    env = MOPalpationEnv()
    env.action_space.seed(0)
    rewards = []
    for seed in range(4):
        env.reset(seed=seed)
        for _ in range(env.max_steps):
            # Random actions biased downwards so that contact happens too.
            action = np.clip(env.action_space.sample() + np.array([0, 0, -0.7, 0, 0, 0, 0]), -1, 1)
            obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
            assert reward.dtype == np.float32 and reward.shape == (4,)
            assert env.reward_space.contains(reward), reward
            assert env.observation_space.contains(obs)
            assert {"force", "dn", "d_alpha", "d", "buckled", "in_band"} <= info.keys()
            rewards.append(reward)
            if terminated or truncated:
                break
    rewards = np.array(rewards)
    assert (rewards[:, 0] > 1).any() and (rewards[:, 0] < 1).any()  # both rF branches were visited


def test_same_seed_same_trajectory_and_different_seeds_different_starts():
    def rollout(seed: int) -> np.ndarray:
        env = MOPalpationEnv()
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for _ in range(20):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            trace.append(np.concatenate([obs, reward]))
            if terminated or truncated:
                break
        return np.concatenate(trace)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    env = MOPalpationEnv()
    starts = np.array([env.reset(seed=seed)[0] for seed in range(5)])
    assert len({tuple(row) for row in starts}) == 5


def test_d_begin_sets_the_start_distance_through_gym_make():
    for d_begin in (0.015, 0.02, 0.025):
        env = gym.make("sb3_rlap/Palpation-v0", d_begin=d_begin)
        distances = [env.reset(seed=seed)[1]["d"] for seed in range(10)]
        assert np.all(np.abs(np.array(distances) - d_begin) <= 0.001 + 1e-9), distances
        assert np.std(distances) > 1e-4  # noise on every reset
    env = gym.make("sb3_rlap/Palpation-v0", d_begin=0.02)
    obs, info = env.reset(seed=0)
    # TCP height in mm ~ tip height: the TCP sits at the straight finger's tip.
    assert obs[2] == pytest.approx(20.0, abs=1.5)
    assert info["force"] == 0.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"d_begin": 0.0},
        {"d_begin": -0.01},
        {"d_begin": 0.5},
        {"desired_force": 0.0},
        {"bound_force": 3.2},  # below 1.15 Fd: success impossible
        {"bound_normal": 0.0},
        {"bound_angle": -0.1},
        {"dt": 0.0},
        {"max_linear_speed": float("nan")},
        {"max_steps": 0},
        {"position_noise": 0.02},  # could start in contact
        {"angle_noise": 0.5},
        {"render_mode": "human"},
    ],
)
def test_invalid_arguments_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        MOPalpationEnv(**kwargs)


def test_actions_are_velocities_scaled_by_limits_and_integrated_over_dt():
    env = MOPalpationEnv()
    env.reset(seed=0)
    before = env.state.copy()
    env.step(np.array([1, -1, 0.5, 1, 0, -1, 1], dtype=np.float32))
    step = env.state - before
    expected = env.dt * env.max_velocities * np.array([1, -1, 0.5, 1, 0, -1, 0])
    np.testing.assert_allclose(step[:6], expected[:6], atol=1e-12)
    assert step[2] == pytest.approx(0.5 * 0.008 * 0.1)
    # The tendon cannot push: the cable length is clipped at the straight finger's (0).
    for _ in range(10):
        env.step(np.array([0, 0, 0, 0, 0, 0, 1], dtype=np.float32))
    assert env.state[6] == 0.0
    # Out-of-range actions are clipped to the limits.
    before = env.state.copy()
    env.step(np.array([0, 0, -5, 0, 0, 0, 0], dtype=np.float32))
    assert env.state[2] - before[2] == pytest.approx(-0.008 * 0.1)


# ----------------------------------------------------------------------------------------------------- physics
def test_no_contact_means_zero_force():
    env = MOPalpationEnv()
    for height in (0.02, 0.005, 1e-4, 0.0):
        q = env.contact_state(tcp_state(env, 0.0, height))
        assert q["force"] == 0.0 and not q["buckled"]
        assert q["d"] == pytest.approx(height, abs=1e-12)
    # Off the target normal the convex surface is lower: a tip at z = 0 but 10 mm aside is not in contact.
    assert env.contact_state(tcp_state(env, 0.01, 0.0))["force"] == 0.0


def test_pressing_deeper_gives_strictly_larger_force_hertz_in_series_with_the_finger():
    env = MOPalpationEnv()
    depths = np.linspace(1e-4, 0.012, 60)
    forces = np.array([env.contact_state(tcp_state(env, 0.0, -depth))["force"] for depth in depths])
    assert np.all(np.diff(forces) > 0), forces
    assert forces[-1] > env.bound_force  # the straight finger can over-press the tissue
    # At the depth the model predicts for Fd the force is Fd, split into Hertz penetration and finger compression.
    depth_fd = env.kinematic_depth(3.0)
    assert depth_fd == pytest.approx((3.0 / env.tissue_stiffness) ** (2 / 3) + 3.0 / env.finger_stiffness)
    q = env.contact_state(tcp_state(env, 0.0, -depth_fd))
    assert q["force"] == pytest.approx(3.0, rel=1e-9)
    assert q["d"] == pytest.approx(-((3.0 / env.tissue_stiffness) ** (2 / 3)), rel=1e-6)
    assert env.tissue_stiffness == pytest.approx(2.05e4, rel=0.01)
    # Hertz: F_t(delta_t) = k_t delta_t^1.5, so doubling the tissue penetration multiplies F by 2^1.5 (rigid finger).
    contact = env.solve_contact(0.004)
    assert contact["force"] == pytest.approx(env.tissue_stiffness * contact["tissue_depth"] ** 1.5, rel=1e-9)


def test_buckling_makes_the_tip_jump_sideways_past_the_critical_load():
    env = MOPalpationEnv()
    bend = 0.3
    p_cr = env.critical_load(bend)
    assert p_cr == pytest.approx(env.euler_load / (1 + bend / 0.25))
    assert env.euler_load == pytest.approx(math.pi**2 * 8.1e-3 / (4 * 0.05**2))
    assert env.critical_load(0.0) > env.bound_force > p_cr  # flexing the finger lowers its buckling load below 6 N
    depths = np.linspace(1e-4, 0.012, 1200)
    states = [env.contact_state(tcp_state(env, 0.0, -depth, bend=bend)) for depth in depths]
    forces = np.array([q["force"] for q in states])
    deflections = np.array([q["deflection"] for q in states])
    buckled = np.array([q["buckled"] for q in states])
    assert buckled.any() and not buckled.all()
    first = int(np.argmax(buckled))
    assert buckled[first:].all()
    assert np.all(deflections[:first] == 0.0) and np.all(forces[:first] <= p_cr)
    # A jump of at least w0 = 3 mm in tip deflection for a tiny change in depth and force.
    assert deflections[first] - deflections[first - 1] >= env.snap_deflection
    assert forces[first] - forces[first - 1] < 0.02
    # The jump shows in the measured quantities: dn and d_alpha leap, and the stiffness drops.
    q_before, q_after = states[first - 1], states[first]
    assert q_after["dn"] - q_before["dn"] > 0.002
    assert q_after["d_alpha"] - q_before["d_alpha"] > 0.05
    stiffness_before = (forces[first - 1] - forces[first - 11]) / (depths[first - 1] - depths[first - 11])
    stiffness_after = (forces[first + 10] - forces[first]) / (depths[first + 10] - depths[first])
    assert stiffness_after < 0.5 * stiffness_before


# ------------------------------------------------------------------------------------------------- episode logic
def test_failure_when_dn_d_alpha_or_force_leave_their_bounds():
    env = MOPalpationEnv()
    cases = {
        "dn": tcp_state(env, 0.0056, 0.01),
        "d_alpha": tcp_state(env, 0.0, 0.01, roll=0.32),
        "force": tcp_state(env, 0.0, -0.011),
    }
    for name, state in cases.items():
        _, terminated, truncated, info = hold(env, state)
        assert terminated and not truncated, name
        assert info["is_success"] is False, name
    assert hold(env, cases["force"])[3]["force"] > env.bound_force
    # Just inside every bound nothing ends.
    for state in (tcp_state(env, 0.0045, 0.01), tcp_state(env, 0.0, 0.01, roll=0.28), tcp_state(env, 0.0, -0.010)):
        _, terminated, truncated, info = hold(env, state)
        assert not terminated and not truncated and "is_success" not in info


def test_success_iff_force_within_15_percent_of_fd_inside_the_bounds_on_the_last_step():
    env = MOPalpationEnv(max_steps=1)

    def at_force(force: float, tip_x: float = 0.0) -> dict:
        radius = env.tissue_radius  # press ``depth`` below the convex surface at ``tip_x``
        surface = -radius + math.sqrt(radius**2 - tip_x**2)
        _, terminated, truncated, info = hold(env, tcp_state(env, tip_x, surface - env.kinematic_depth(force)))
        assert terminated or truncated
        return info

    assert at_force(3.0)["is_success"] is True
    assert at_force(3.4)["is_success"] is True and at_force(2.6)["is_success"] is True
    assert at_force(3.5)["is_success"] is False and at_force(2.5)["is_success"] is False
    assert at_force(3.0, tip_x=0.0045)["is_success"] is True
    assert at_force(3.0, tip_x=0.0052)["is_success"] is False  # dn out of bounds: failure, not success
    # Success does not end the episode early: in band at step 1 of 50, the episode goes on.
    env50 = MOPalpationEnv()
    _, terminated, truncated, info = hold(env50, tcp_state(env50, 0.0, -env50.kinematic_depth(3.0)))
    assert info["in_band"] and not terminated and not truncated


def test_reward_formulas():
    env = MOPalpationEnv()
    # In contact at Fd, on the normal, aligned, not moving: the maximum (2, 1, 1, 1).
    reward, *_ = hold(env, tcp_state(env, 0.0, -env.kinematic_depth(3.0)))
    np.testing.assert_allclose(reward, [2.0, 1.0, 1.0, 1.0], atol=1e-6)
    # rF in contact: 1 + exp(-10 |F - Fd| / bound_F).
    reward, *_rest, info = hold(env, tcp_state(env, 0.0015, -env.kinematic_depth(4.0), roll=0.1))
    assert reward[0] == pytest.approx(1 + math.exp(-10 * abs(info["force"] - 3.0) / 6.0), rel=1e-5)
    assert reward[1] == pytest.approx(math.exp(-10 * info["dn"] / 0.005), rel=1e-5)
    assert reward[2] == pytest.approx(math.exp(-10 * info["d_alpha"] / 0.3), rel=1e-5)
    # Before contact: exp(-3 d / d_begin), growing as the tip approaches, below the contact branch.
    pre = [hold(env, tcp_state(env, 0.0, height))[0][0] for height in (0.02, 0.015, 0.01, 0.005, 0.001)]
    assert np.all(np.diff(pre) > 0) and pre[-1] < 1.0
    assert pre[1] == pytest.approx(math.exp(-3.0), rel=1e-5)
    # ra = exp(-10 ||TCP part of the scaled action||); the cable velocity is free.
    env.reset(seed=0)
    reward = env.step(np.array([0.3, 0, -0.4, 0, 0, 0, 1.0], dtype=np.float32))[1]
    assert reward[3] == pytest.approx(math.exp(-10 * 0.5), rel=1e-5)


def test_state_bounds_are_the_failure_bounds_in_observation_units():
    env = MOPalpationEnv(bound_normal=0.004, bound_angle=0.25)
    bounds = env.state_bounds
    assert bounds.shape == (2, 7)
    bounded = np.isfinite(bounds).all(axis=0)
    np.testing.assert_array_equal(bounded, [True, True, False, True, True, False, False])
    np.testing.assert_allclose(bounds[1, [0, 1]], 4.0)  # mm
    np.testing.assert_allclose(bounds[1, [3, 4]], math.degrees(0.25))  # degrees
    np.testing.assert_array_equal(bounds[0], -bounds[1])
    # For the straight unloaded finger the per-axis bounds are exactly where dn and d_alpha fail.
    for scale, fails in ((0.99, False), (1.01, True)):
        obs = np.array([4.0 * scale, 0, 10.0, 0, 0, 0, 0])
        q = env.contact_state(obs / OBS_SCALE)
        assert (q["dn"] > env.bound_normal) is fails
        obs = np.array([0, 0, 10.0, 0, math.degrees(0.25) * scale, 0, 0])
        q = env.contact_state(obs / OBS_SCALE)
        assert (q["d_alpha"] > env.bound_angle) is fails


# ------------------------------------------------------------------------------------------- solvability, render
def test_proportional_controller_solves_the_task_and_random_actions_do_not():
    rate_15, first_15 = run_controller(0.015, range(20))
    assert rate_15 >= 0.9
    rate_25, first_25 = run_controller(0.025, range(20))
    assert rate_25 >= 0.9
    # The harder start is harder: at the speed limits it takes most of the episode to reach the force band.
    assert min(first_25) > 35 > max(first_15)
    rate_random, _ = run_controller(0.015, range(20), policy="random")
    assert rate_random <= 0.05


def test_render_returns_a_readable_rgb_image():
    env = MOPalpationEnv(render_mode="rgb_array")
    obs, _ = env.reset(seed=1)
    for _ in range(30):
        obs, *_ = env.step(proportional_controller(obs, env))
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.shape[0] >= 200 and image.shape[1] >= 200
    assert image.std() > 20 and len(np.unique(image.reshape(-1, 3), axis=0)) > 50
    red = (image[..., 0] > 200) & (image[..., 1] < 60) & (image[..., 2] < 60)
    assert red.sum() > 30  # the force arrow is drawn in contact
    assert MOPalpationEnv().render() is None
