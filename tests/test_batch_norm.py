"""An actor with BatchNorm: the imitation term's planned states stay out of its batch statistics."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3
from sb3_rlap.common.policies import RLAPPolicy, RLAPSACPolicy
from sb3_rlap.rlap.batch_norm import batch_statistics_frozen, has_batch_statistics
from tests.conftest import CARTPOLE, tiny_kwargs

#: Where the planned states are put: far from every cart-pole state, so that any trace of them shows.
FAR = 1e3


class BatchNormFeatures(BaseFeaturesExtractor):
    """The observation through a BatchNorm layer: its statistics are those of the observations it is given."""

    def __init__(self, observation_space: gym.spaces.Box) -> None:
        super().__init__(observation_space, get_flattened_obs_dim(observation_space))
        self.norm = nn.BatchNorm1d(self.features_dim)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.norm(th.flatten(observations, start_dim=1))


def batch_norm_actor(policy_class: type) -> type:
    """``policy_class`` whose actor (and its target) reads the observation through :class:`BatchNormFeatures`; the
    critics and the reward model keep SB3's flattening (the reward model scores single transitions)."""

    class BatchNormActorPolicy(policy_class):  # type: ignore[misc, valid-type]
        def make_actor(self, features_extractor=None):
            actor = super().make_actor(features_extractor)
            actor.features_extractor = BatchNormFeatures(self.observation_space).to(self.device)
            return actor

    return BatchNormActorPolicy


@pytest.mark.parametrize("cls", [RLAP_MOP, RLAP_MOP_TD3, RLAP_MOP_SAC])
def test_the_actor_s_batch_statistics_see_only_the_minibatch(cls) -> None:
    policy = batch_norm_actor(RLAPSACPolicy if cls is RLAP_MOP_SAC else RLAPPolicy)
    model = cls(policy, CARTPOLE, **tiny_kwargs(learning_starts=100))
    model.learn(150)
    assert has_batch_statistics(model.actor) and len(model.planned_pairs) > 0
    model.planned_pairs.observations[:] = FAR  # the planned states the actor imitates at

    norm = model.actor.features_extractor.norm
    seen: list[th.Tensor] = []  # what the layer normalised by its batch's statistics
    norm.register_forward_pre_hook(lambda layer, inputs: seen.append(inputs[0].clone()) if layer.training else None)
    sampled: list[th.Tensor] = []
    sample = model.replay_buffer.sample
    model.replay_buffer.sample = lambda *a, **k: sampled.append(sample(*a, **k)) or sampled[-1]  # type: ignore[method-assign]
    expected_mean, expected_var = norm.running_mean.clone(), norm.running_var.clone()
    model.train(gradient_steps=2, batch_size=32)  # two: TD3 updates its actor every second step

    assert model.logger.name_to_value["rlap/msd_loss"] > 0  # the actor did see the planned states
    # The actor's passes in training mode: per step DDPG's one, every second step TD3's, and SAC's two (SB3's SAC
    # samples the next actions with the actor in training mode too).
    minibatches = [data.observations for data in sampled]
    if cls is RLAP_MOP_SAC:
        minibatches += [data.next_observations for data in sampled]
    assert len(seen) == {RLAP_MOP: 2, RLAP_MOP_TD3: 1, RLAP_MOP_SAC: 4}[cls]
    for observations in seen:
        assert observations.shape == (32, 4) and observations.abs().max() < FAR
        assert any(th.equal(observations, minibatch) for minibatch in minibatches)
        # SB3's update: the unbiased variance, with BatchNorm1d's default momentum 0.1.
        expected_mean = 0.9 * expected_mean + 0.1 * observations.mean(dim=0)
        expected_var = 0.9 * expected_var + 0.1 * observations.var(dim=0, unbiased=True)
    th.testing.assert_close(norm.running_mean, expected_mean)
    th.testing.assert_close(norm.running_var, expected_var)
    assert norm.training  # back in training mode after the planned states' pass


def test_the_frozen_block_leaves_the_other_layers_and_restores_the_mode() -> None:
    net = nn.Sequential(nn.Linear(2, 3), nn.BatchNorm1d(3), nn.Dropout(0.5))
    net.train(True)
    before = net[1].running_mean.clone()
    with batch_statistics_frozen(net):
        assert not net[1].training and net[0].training and net[2].training
        net(th.full((4, 2), 5.0))
    assert net[1].training and th.equal(net[1].running_mean, before)
    net.eval()
    with batch_statistics_frozen(net):  # a layer already in evaluation mode stays so
        pass
    assert not net[1].training
    assert not has_batch_statistics(nn.Sequential(nn.Linear(2, 3), nn.ReLU()))


def test_without_batch_norm_the_actor_still_runs_one_pass() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs())
    model.learn(100)
    assert not has_batch_statistics(model.actor) and len(model.planned_pairs) > 0
    batches: list[int] = []
    model.actor.register_forward_pre_hook(lambda actor, inputs: batches.append(len(inputs[0])))
    model.train(gradient_steps=1, batch_size=32)
    assert batches == [32 + len(model.planned_pairs)]  # the minibatch and the planned states together


@pytest.mark.parametrize("cls", [RLAP_MOP, RLAP_MOP_TD3, RLAP_MOP_SAC])
def test_batch_norm_in_every_network_trains_in_every_mode(cls) -> None:
    """BatchNorm in the features extractor of the actor, the critics and the reward model (SB3's
    ``features_extractor_class``): the single transition the fit is scored on, the critic's judgement of the planned
    states and the trust estimate's pass over the buffer run with the batch statistics frozen, so they neither
    fail (BatchNorm refuses a batch of one in training mode) nor move the running statistics."""
    for planning in ("paper", "guarded", "auto"):
        kwargs = tiny_kwargs(planner="torch", planning=planning)
        kwargs["policy_kwargs"] = dict(net_arch=[16], features_extractor_class=BatchNormFeatures)
        if cls is RLAP_MOP_SAC:
            kwargs.pop("action_noise")
        model = cls("MlpPolicy", CARTPOLE, **kwargs)
        model.critic_trust.freq, model.critic_trust.window = 200, 100
        model.learn(600)
        assert model.total_planned_steps > 0 and np.isfinite(model.critic_trust.value)  # estimated
        norm = model.reward_model.features_extractor.norm
        before = norm.running_mean.clone(), int(norm.num_batches_tracked)
        model._score_newest_transition(model.targets())
        assert th.equal(norm.running_mean, before[0]) and int(norm.num_batches_tracked) == before[1]
