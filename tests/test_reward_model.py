"""What the reward model is fitted to: raw r, log r or a sigmoid head (docs/design.md, the paper's open decisions)."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import CARTPOLE, tiny_kwargs
from scipy.stats import spearmanr

from sb3_rlap import RLAP_MOP
from sb3_rlap.common.reward_model import (
    REWARD_TRANSFORMS,
    check_reward_range,
    reward_model_loss,
    transform_rewards,
    untransform_rewards,
)
from sb3_rlap.envs.cartpole import MOCartPoleEnv, random_transitions


@pytest.fixture(scope="module")
def dangerous_action_rankings():
    """True one-step angle rewards of 21 actions at dangerous cart-pole states (|theta| > 0.8 bound)."""
    env = MOCartPoleEnv()
    env.reset(seed=1)
    states = np.random.default_rng(1).uniform(-1.0, 1.0, size=(200, 4)) * [env.bound_theta, 1, env.bound_x, 1]
    states = states[np.abs(states[:, 0]) > 0.8 * env.bound_theta][:30]
    grid = np.linspace(-1.0, 1.0, 21, dtype=np.float32)[:, None]
    truth = np.empty((len(states), len(grid)))
    for i, state in enumerate(states):
        for j, action in enumerate(grid):
            env.state = state.copy()
            truth[i, j] = env.step(action)[1][0]
    return th.as_tensor(states, dtype=th.float32), th.as_tensor(grid), truth


def fit(reward_transform: str, steps: int = 2000) -> th.nn.Module:
    """A 5 -> 50 -> 2 model fitted by Adam on minibatches of random cart-pole transitions."""
    states, actions, rewards = random_transitions(2000, seed=0)
    inputs = th.cat([th.as_tensor(states, dtype=th.float32), th.as_tensor(actions)], dim=1)
    targets = transform_rewards(th.as_tensor(rewards, dtype=th.float32), reward_transform)
    th.manual_seed(0)
    net = th.nn.Sequential(th.nn.Linear(5, 50), th.nn.ReLU(), th.nn.Linear(50, 2))
    optimizer = th.optim.Adam(net.parameters(), lr=1e-3)
    generator = th.Generator().manual_seed(0)
    for _ in range(steps):
        index = th.randint(0, len(inputs), (64,), generator=generator)
        loss = reward_model_loss(net(inputs[index]), targets[index], reward_transform)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return net


def rank_correlation(net: th.nn.Module, rankings) -> float:
    """Mean Spearman correlation, over the dangerous states, of predicted and true angle rewards."""
    states, grid, truth = rankings
    with th.no_grad():
        predicted = [net(th.cat([s.expand(len(grid), -1), grid], dim=1))[:, 0].numpy() for s in states]
    return float(np.nanmean([spearmanr(p, t).statistic for p, t in zip(predicted, truth)]))


def test_log_and_sigmoid_fits_rank_actions_near_the_bound_and_raw_mse_does_not(dangerous_action_rankings):
    correlations = {t: rank_correlation(fit(t), dangerous_action_rankings) for t in REWARD_TRANSFORMS}
    print("Spearman correlation of predicted and true angle rewards near the bound:", correlations)
    assert correlations["none"] < 0.3  # rewards ~exp(-8): MSE on r is flat there, the planner would search noise
    assert correlations["log"] > 0.6
    assert correlations["sigmoid"] > 0.6


@pytest.mark.parametrize("reward_transform", REWARD_TRANSFORMS)
def test_outputs_map_back_to_reward_space(reward_transform):
    rewards = th.tensor([[1e-4, 0.5], [0.9, 1.0]])
    if reward_transform == "sigmoid":  # the fitted logits of r are logit(r)
        outputs = th.log(rewards / (1 - rewards.clamp_max(1 - 1e-6)))
    else:
        outputs = transform_rewards(rewards, reward_transform)
    assert th.allclose(untransform_rewards(outputs, reward_transform), rewards, rtol=1e-3)


def test_sigmoid_loss_is_smallest_at_the_reward():
    target = th.full((1, 1), 0.2)
    logits = th.linspace(-4.0, 2.0, 601).unsqueeze(1)
    losses = th.stack([reward_model_loss(z.view(1, 1), target, "sigmoid") for z in logits])
    assert th.sigmoid(logits[losses.argmin()]).item() == pytest.approx(0.2, abs=0.01)


def test_sigmoid_trains_rlap_mop_on_the_cartpole():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, reward_transform="sigmoid", **tiny_kwargs())
    untrained = copy.deepcopy(model.reward_model)
    model.learn(300)
    assert model.total_planned_steps > 0
    # The sigmoid head learned the rewards of the run: its error on the transitions is well below the untrained one's.
    buffer, n = model.replay_buffer, model.replay_buffer.size()
    obs, actions = th.as_tensor(buffer.observations[:n, 0]), th.as_tensor(buffer.actions[:n, 0])
    rewards = th.as_tensor(buffer.vector_rewards[:n, 0])
    with th.no_grad():
        error, untrained_error = (
            (untransform_rewards(net(obs, actions), "sigmoid") - rewards).abs().mean(dim=0)
            for net in (model.reward_model, untrained)
        )
    assert (error < 0.9 * untrained_error).all(), (error, untrained_error)
    predicted = untransform_rewards(model.reward_model(th.zeros((3, 4)), th.zeros((3, 1))), "sigmoid")
    assert ((predicted > 0) & (predicted < 1)).all()


def test_sigmoid_rejects_rewards_outside_the_unit_interval_at_construction():
    with pytest.raises(ValueError, match=r"reward_transform='sigmoid'.*must lie in \[0, 1\].*spans \[0, 2\]"):
        RLAP_MOP("MlpPolicy", gym.make("sb3_rlap/Palpation-v0"), reward_transform="sigmoid", **tiny_kwargs())
    with pytest.raises(ValueError, match=r"info\['vector_reward'\] spans \[-0.5, 1\]"):
        check_reward_range("sigmoid", th.tensor([[-0.5, 1.0]]), "info['vector_reward']")
    check_reward_range("log", th.tensor([[-0.5, 3.0]]), "anything")  # only the sigmoid head is bounded


def test_reward_optimizer_steps_foreach_by_default_with_the_same_parameters_as_the_loop():
    models = []
    for optimizer_kwargs in (None, {"foreach": False}):
        policy_kwargs = dict(net_arch=[16], reward_optimizer_kwargs=optimizer_kwargs)
        model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(policy_kwargs=policy_kwargs))
        model.learn(300)  # construction seeds the global generators, so each model learns before the next
        models.append(model)
    default, loop = (model.policy.reward_model for model in models)
    assert default.optimizer.defaults["foreach"] is True
    assert loop.optimizer.defaults["foreach"] is False  # the user's choice is kept
    for fast, slow in zip(default.parameters(), loop.parameters()):
        assert th.equal(fast, slow)


def test_a_fused_reward_optimizer_is_not_also_given_foreach():
    policy_kwargs = dict(net_arch=[16], reward_optimizer_kwargs={"fused": True})
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(policy_kwargs=policy_kwargs))
    assert model.policy.reward_model.optimizer.defaults["fused"] is True
    assert not model.policy.reward_model.optimizer.defaults["foreach"]
    model.learn(150)  # the fused step runs (torch refuses fused together with foreach)


def test_evaluations_at_fixed_states_equal_the_forward_pass_bit_for_bit():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(policy_kwargs=dict(net_arch=[16])))
    reward_model = model.policy.reward_model
    generator = th.Generator().manual_seed(0)
    obs = th.rand(50, 4, generator=generator).repeat_interleave(2, dim=0)
    predict = reward_model.at_states(obs)
    with th.no_grad():
        for _ in range(3):  # each call overwrites the action columns of the same input
            actions = th.rand(100, 1, generator=generator) * 2 - 1
            assert th.equal(predict(actions), reward_model(obs, actions))


def test_one_backward_pass_for_the_critic_and_the_reward_model_gives_each_its_own_gradients():
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(policy_kwargs=dict(net_arch=[16])))
    model.learn(200)
    twin = copy.deepcopy(model)
    before = copy.deepcopy(model.policy.state_dict())
    data = model.replay_buffer.sample(32)

    def critic_loss(m: RLAP_MOP) -> th.Tensor:
        return ((m.critic.q1_forward(data.observations, data.actions) - data.rewards) ** 2).mean()

    losses = model._critic_and_reward_step(critic_loss(model), data)
    # The same two steps one after the other, each with its own backward pass.
    for network, loss in ((twin.critic, critic_loss(twin)), (twin.reward_model, twin._reward_model_loss(data))):
        network.optimizer.zero_grad()
        loss.backward()
        network.optimizer.step()
    assert np.isfinite(losses).all()
    after, alone = model.policy.state_dict(), twin.policy.state_dict()
    for name in after:
        assert th.equal(after[name], alone[name]), name
    for changed in ("critic.qf0.0.weight", "reward_model.net.0.weight"):  # both networks stepped
        assert not th.equal(after[changed], before[changed])
