"""RLAP's copies of SB3's update loops: with nothing to plan and no imitation they are SB3's DDPG, TD3 and SAC.

RLAP's update (``sb3_rlap.rlap.td3_updates``, ``sac_updates``) copies SB3's ``train()`` and adds the reward
model's step and the MSD term. With bounds no state reaches (so the planner never runs) and ``msd_coef=0``,
the actor, the critics and their targets must come out bitwise SB3's after a few hundred steps. One thing
cannot hold bitwise without help: RLAP's policy builds its reward model after the actor and the critics from
the global torch stream, which SB3's target-policy noise (TD3, DDPG) and SAC's sampling then draw from, so
both runs re-seed the global streams after construction. The reward model's own step touches neither the
networks nor a random stream, so the equality holds with it too.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3
from tests.conftest import CARTPOLE

#: Bounds no cart-pole state reaches: the decision module never hands a state to the planner.
UNREACHED = np.array([[-1e9] * 4, [1e9] * 4])
STEPS = 300


def _base_kwargs(base: type) -> dict:
    kwargs: dict = dict(learning_starts=50, batch_size=32, buffer_size=2000, policy_kwargs=dict(net_arch=[16]), seed=0)
    if base is not SAC:
        kwargs["action_noise"] = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
    return kwargs


def _trained(model, steps: int = STEPS) -> tuple:
    """``model`` after ``steps`` steps, and where it left the global torch and NumPy streams."""
    set_random_seed(1)  # RLAP's reward model drew from the global torch stream at construction
    model.learn(steps)
    return model, th.get_rng_state(), np.random.get_state()[1].copy()


def _networks(model) -> dict[str, th.Tensor]:
    """Every tensor of the policy but the reward model's (which SB3's policy does not have)."""
    return {name: tensor for name, tensor in model.policy.state_dict().items() if not name.startswith("reward_model")}


def _assert_bitwise_equal(ours: tuple, theirs: tuple) -> None:
    (model, torch_stream, numpy_stream), (sb3, sb3_torch_stream, sb3_numpy_stream) = ours, theirs
    a, b = _networks(model), _networks(sb3)
    assert a.keys() == b.keys()
    different = [name for name in a if not th.equal(a[name], b[name])]
    assert not different, f"differ from SB3's: {different}"
    assert model._n_updates == sb3._n_updates > 0
    # The same random numbers drawn, too (where a draw does not change a value, as a zero-std noise).
    assert th.equal(torch_stream, sb3_torch_stream) and np.array_equal(numpy_stream, sb3_numpy_stream)


CASES = {
    "ddpg": (RLAP_MOP, DDPG, {}),
    "td3": (RLAP_MOP_TD3, TD3, {}),
    "td3_zero_target_noise": (RLAP_MOP_TD3, TD3, {"target_policy_noise": 0.0}),  # SB3 still draws it
    "sac": (RLAP_MOP_SAC, SAC, {}),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("reward_step", ["removed", "kept"])
def test_rlap_without_planning_or_imitation_is_sb3_bit_for_bit(case: str, reward_step: str) -> None:
    cls, base, extra = CASES[case]
    kwargs = {**_base_kwargs(base), **extra}
    ours = cls("MlpPolicy", CARTPOLE, state_bounds=UNREACHED, msd_coef=0.0, planner="torch", **kwargs)
    if reward_step == "removed":
        ours._reward_model_loss = lambda data: None
    theirs = base("MlpPolicy", CARTPOLE, **kwargs)
    _assert_bitwise_equal(_trained(ours), _trained(theirs))
    assert ours.total_planned_steps == 0
    if reward_step == "kept":  # the reward model did train alongside
        assert ours.logger.name_to_value["rlap/reward_model_loss"] > 0


#: Where users run it: several envs (one step collects a transition from each) and several gradient steps per
#: collection, alone and together (``gradient_steps=-1``: as many as transitions collected).
SCALE = {
    "n_envs_2": dict(n_envs=2),
    "gradient_steps_3": dict(train_freq=2, gradient_steps=3),
    "n_envs_3_gradient_steps_all": dict(n_envs=3, train_freq=2, gradient_steps=-1),
}


@pytest.mark.parametrize("case", ["ddpg", "td3", "sac"])
@pytest.mark.parametrize("scale", SCALE)
def test_parity_holds_with_several_envs_and_gradient_steps(case: str, scale: str) -> None:
    cls, base, extra = CASES[case]
    settings = dict(SCALE[scale])
    n_envs = settings.pop("n_envs", 1)
    runs = []
    for algorithm, more in ((cls, dict(state_bounds=UNREACHED, msd_coef=0.0, planner="torch")), (base, {})):
        env = make_vec_env(CARTPOLE, n_envs=n_envs, seed=0)
        runs.append(algorithm("MlpPolicy", env, **_base_kwargs(base), **extra, **settings, **more))
    ours, theirs = runs
    calls: list[int] = []  # the gradient steps of each of our train() calls
    train = ours.train
    ours.train = lambda gradient_steps, batch_size: calls.append(gradient_steps) or train(gradient_steps, batch_size)
    _assert_bitwise_equal(_trained(ours), _trained(theirs))
    assert ours.total_planned_steps == 0 and ours.n_envs == theirs.n_envs == n_envs
    per_call = settings.get("gradient_steps", 1)
    assert calls and set(calls) == {per_call if per_call > 0 else settings.get("train_freq", 1) * n_envs}


def test_the_parity_tests_can_fail() -> None:
    """With imitation on, the same run is no longer SB3's: the comparison above sees a change to the networks."""
    ours = RLAP_MOP_TD3(
        "MlpPolicy",
        CARTPOLE,
        planner="torch",
        planner_kwargs=dict(population_size=8, n_generations=2),
        **_base_kwargs(TD3),
    )
    theirs = TD3("MlpPolicy", CARTPOLE, **_base_kwargs(TD3))
    with pytest.raises(AssertionError, match="differ from SB3's"):
        _assert_bitwise_equal(_trained(ours), _trained(theirs))
