"""The critic's trust (sb3_rlap.rlap.critic_trust) and planning="auto", which guards only as far as it allows."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.statistics import spearman
from sb3_rlap.planners import MultiObjectivePlanner, PlanResult
from sb3_rlap.rlap.critic_trust import MIN_TRANSITIONS, CriticTrust, hardly_differ, realised_returns
from tests.conftest import CARTPOLE, tiny_kwargs

GAMMA = 0.9
ROOT = pathlib.Path(__file__).resolve().parents[1]


def buffer_of(episodes: list[tuple[list[float], bool]], running: int = 0, size: int = 64) -> ReplayBuffer:
    """A one-env replay buffer holding ``episodes`` (rewards, ended by a time limit) then ``running`` steps of an
    episode not yet over; observation = the step's index, action = 0."""
    buffer = ReplayBuffer(size, spaces.Box(-np.inf, np.inf, (1,)), spaces.Box(-1, 1, (1,)), "cpu")
    steps = [(r, i == len(rs) - 1, truncated) for rs, truncated in episodes for i, r in enumerate(rs)]
    steps += [(1.0, False, False)] * running
    for index, (reward, done, truncated) in enumerate(steps):
        info = {"TimeLimit.truncated": done and truncated}
        obs, next_obs = np.array([[index]]), np.array([[index + 1]])
        buffer.add(obs, next_obs, np.zeros((1, 1)), np.array([reward]), np.array([done]), [info])
    return buffer


def test_realised_returns_are_the_discounted_sums_to_the_episode_end() -> None:
    buffer = buffer_of([([1.0, 2.0, 3.0], False), ([5.0, 7.0], True)], running=4)
    found = realised_returns(buffer, window=100, gamma=GAMMA)
    by_row = dict(zip(found.rows.tolist(), found.returns.tolist()))
    assert set(by_row) == {0, 1, 2, 3, 4}  # the running episode (rows 5-8) is left out
    assert by_row[2] == pytest.approx(3.0)
    assert by_row[0] == pytest.approx(1.0 + GAMMA * 2.0 + GAMMA**2 * 3.0)
    assert by_row[3] == pytest.approx(5.0 + GAMMA * 7.0)
    truncated = dict(zip(found.rows.tolist(), found.truncated.tolist()))
    assert truncated == {0: False, 1: False, 2: False, 3: True, 4: True}
    tails = dict(zip(found.rows.tolist(), zip(found.tail_rows.tolist(), found.tail_discount.tolist())))
    assert tails[3] == (4, pytest.approx(GAMMA**2)) and tails[4] == (4, pytest.approx(GAMMA))


def test_realised_returns_keep_the_newest_window_across_the_wrap() -> None:
    buffer = buffer_of([([1.0] * 10, False)] * 7, size=32)  # 70 steps into 32 rows: the buffer wrapped
    found = realised_returns(buffer, window=15, gamma=GAMMA)
    assert len(found.rows) == 15
    newest = [buffer.observations[row, 0, 0] for row in found.rows]
    assert sorted(newest) == list(range(55, 70))


def trust_from(q_of_return: int, episodes: int = 20, rewards=None) -> CriticTrust:
    """The trust of a critic whose value is ``q_of_return`` times the transition's realised return (``rewards``:
    a function of the rng giving each episode's 10 rewards; default uniform)."""
    rng = np.random.default_rng(0)
    draw = rewards or (lambda rng: list(rng.uniform(0, 1, 10)))
    buffer = buffer_of([(draw(rng), False) for _ in range(episodes)], size=512)
    found = realised_returns(buffer, 10_000, GAMMA)
    truth = dict(zip(found.rows.tolist(), found.returns.tolist()))

    def q_value(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return th.tensor([q_of_return * truth[int(row)] for row in obs[:, 0]])

    trust = CriticTrust(window=MIN_TRANSITIONS * 2, freq=10, threshold=0.5, exit_threshold=0.5)
    identity = lambda array: array  # noqa: E731
    trust.update(7, buffer, GAMMA, q_value, lambda obs: obs * 0, identity, identity, th.device("cpu"))
    return trust


def test_a_critic_that_ranks_as_the_returns_is_trusted_and_its_opposite_is_not() -> None:
    right, wrong = trust_from(1), trust_from(-1)
    assert right.value == pytest.approx(1.0) and right.trusted and right.estimated_at == 7
    assert wrong.value == pytest.approx(-1.0) and not wrong.trusted
    assert not right.due(16) and right.due(17)


def test_too_few_completed_transitions_give_no_estimate_and_no_trust() -> None:
    trust = trust_from(1, episodes=MIN_TRANSITIONS // 10 - 1)
    assert np.isnan(trust.value) and not trust.trusted and not trust.estimated


def test_returns_that_hardly_differ_give_no_estimate_and_keep_the_trust() -> None:
    """A task mastered: every episode reaches its time limit with about the same reward at every step (as the
    inverted double pendulum's 9.35 per step), its tail bootstrapped by a critic near the true value, so the
    realised returns differ by the critic's noise alone: no estimate, and the trust stays as it was."""
    rng = np.random.default_rng(0)
    buffer = buffer_of([(list(9.35 + rng.normal(0, 0.01, 10)), True) for _ in range(20)], size=512)
    noise = th.as_tensor(rng.normal(0, 0.5, 1000), dtype=th.float32)
    critic = lambda obs, actions: 9.35 / (1 - GAMMA) + noise[: len(obs)]  # noqa: E731
    trust = CriticTrust(window=MIN_TRANSITIONS * 2, threshold=0.8, exit_threshold=0.5)
    identity = lambda array: array  # noqa: E731
    trust.record(0.9)
    trust.update(7, buffer, GAMMA, critic, lambda obs: obs * 0, identity, identity, th.device("cpu"))
    assert np.isnan(trust.value) and trust.trusted  # the last state kept
    assert not hardly_differ(realised_returns(buffer_of([([1.0] * 10, False)] * 20, size=512), 200, GAMMA).returns)


def test_auto_guards_only_while_the_critic_is_trusted() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="auto"))
    assert not model.guarded()  # no estimate yet: the paper's behaviour (DDPG's rule)
    model.critic_trust.record(0.85)
    assert model.guarded()
    model.critic_trust.record(0.4)
    assert not model.guarded()
    guarded = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="guarded"))
    guarded.critic_trust.record(-1.0)
    assert guarded.guarded()  # whatever the trust
    assert not RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="paper")).guarded()


def test_the_trust_holds_through_a_dip_above_the_exit_threshold() -> None:
    trust = CriticTrust(threshold=0.8, exit_threshold=0.5)
    for rank, trusted in ((0.7, False), (0.85, True), (0.6, True), (float("nan"), True), (0.4, False), (0.6, False)):
        trust.record(rank)
        assert trust.trusted is trusted, rank
    with pytest.raises(ValueError, match="exit_threshold"):
        CriticTrust(threshold=0.5, exit_threshold=0.6)


def test_auto_estimates_in_training_logs_and_saves_the_trust(tmp_path) -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="auto"))
    model.critic_trust.window, model.critic_trust.freq = 200, 200
    model.learn(1000)
    assert model.critic_trust.estimated_at == 800
    assert np.isfinite(model.critic_trust.value)
    stats = model._decision_stats()
    assert stats["rlap/critic_trust_rank"] == model.critic_trust.value
    assert stats["rlap/guards_in_force"] == float(model.critic_trust.trusted)
    model.save(tmp_path / "auto")
    loaded = RLAP_MOP.load(tmp_path / "auto")
    assert loaded.critic_trust == model.critic_trust


def test_the_estimate_reads_the_rewards_on_the_critics_scale_under_vec_normalize(monkeypatch) -> None:
    """With VecNormalize(norm_reward=True) the critic learns scaled rewards: the realised returns are scaled as
    its minibatches scale them, then ranked against Q."""
    env = VecNormalize(make_vec_env(CARTPOLE, n_envs=1, seed=0), norm_obs=False, norm_reward=True)
    model = RLAP_MOP("MlpPolicy", env, **tiny_kwargs(planning="auto"))
    model.critic_trust.window, model.critic_trust.freq = 200, 200
    seen: list[np.ndarray] = []
    normalize = env.normalize_reward
    monkeypatch.setattr(env, "normalize_reward", lambda reward: seen.append(reward) or normalize(reward))
    model.learn(600)
    assert seen and np.isfinite(model.critic_trust.value)
    found = realised_returns(model.replay_buffer, 200, model.gamma, normalize)
    raw = realised_returns(model.replay_buffer, 200, model.gamma)
    assert not np.allclose(found.returns, raw.returns)  # the scaled returns, not the raw ones


class FixedPlanner(MultiObjectivePlanner):
    """Plans the same action, +1 on every dimension, for every state."""

    def plan(self, obs, model, rng) -> PlanResult:  # type: ignore[override]
        return PlanResult(np.ones((len(obs), self.action_dim), dtype=np.float32), np.ones(len(obs), dtype=int))


@pytest.mark.parametrize("planning", ["guarded", "paper"])
def test_predict_with_planning_follows_the_models_guards(planning: str) -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning=planning, planner=FixedPlanner))
    rng = np.random.default_rng(0)
    obs = np.column_stack([rng.choice([-1, 1], 64) * 0.27, rng.normal(0, 0.2, (64, 3))]).astype(np.float32)
    assert model.danger_region(obs).all()
    own, _ = model.predict(obs, deterministic=True)
    with th.no_grad():
        tensor = th.as_tensor(obs)
        prefers_plan = model._critic_value(tensor, th.ones(64, 1)) > model._critic_value(tensor, th.as_tensor(own))
    assert 0 < int(prefers_plan.sum()) < 64  # both cases occur
    planned, _ = model.predict(obs, deterministic=True, plan=True)
    unguarded, _ = model.predict(obs, deterministic=True, plan=True, guard=False)
    high = model.action_space.high  # the plan +1, unscaled
    assert np.allclose(unguarded, high)
    expected = np.where(prefers_plan.numpy()[:, None], high, own) if planning == "guarded" else unguarded
    assert np.allclose(planned, expected)


def test_a_recorded_double_pendulum_is_not_estimated_once_balanced_and_the_cart_pole_always_is() -> None:
    """The windows ``benchmarks/critic_trust_flat/record.py`` stored: on InvertedDoublePendulum-v5 the rank estimate
    fell from 0.95 to between -0.15 and 0.26 once every episode reached the time limit, while the critic had
    learned; those windows are not estimated, the cart-pole's and the learning ones are. The window where the limit
    is first reached (half the episodes truncated) is estimated, at 0.45: there the trust ends all the same."""
    windows = np.load(ROOT / "benchmarks" / "critic_trust_flat" / "windows.npz")
    flat = {name: hardly_differ(windows[f"{name}_returns"]) for name in {key.rsplit("_", 1)[0] for key in windows}}
    assert flat == {
        "cartpole_3000": False,
        "cartpole_6000": False,
        "double_pendulum_3000": False,
        "double_pendulum_11000": False,
        "double_pendulum_12000": True,
        "double_pendulum_16000": True,
    }
    trust, held = CriticTrust(threshold=0.8, exit_threshold=0.5), []
    for step in (3000, 11000, 12000, 16000):
        returns, q = windows[f"double_pendulum_{step}_returns"], windows[f"double_pendulum_{step}_q"]
        trust.record(float("nan") if hardly_differ(returns) else spearman(q, returns))
        held.append(trust.trusted)
    assert held == [True, False, False, False] and np.isnan(trust.value)
