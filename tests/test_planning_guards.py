"""The planning modes: the paper's (every plan executed and imitated) and the guards (acceptance by the critic,
Q-filtered imitation)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sb3_rlap import RLAP_MOP, RLAP_MOP_SAC, RLAP_MOP_TD3
from sb3_rlap.rlap.decision import PLANNING_MODES
from tests.conftest import CARTPOLE, tiny_kwargs


class Recorder:
    """A plan listener: what each planned state was offered, and the buffer row its action lands in."""

    def __init__(self, model: RLAP_MOP) -> None:
        self.model, self.rows, self.planned, self.own, self.q, self.accepted = model, [], [], [], [], []

    def __call__(self, envs, planned, own, q_plan, q_own, accepted) -> None:
        assert len(envs) == 1  # one env: its next buffer row holds this step's action
        self.rows.append(self.model.replay_buffer.pos)
        self.planned.append(planned[0].copy())
        self.own.append(own[0].copy())
        self.q.append((float(q_plan[0]), float(q_own[0])))
        self.accepted.append(bool(accepted[0]))


def trained(steps: int = 300, **kwargs) -> tuple[RLAP_MOP, Recorder]:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(**kwargs))
    recorder = Recorder(model)
    model.plan_listener = recorder
    model.learn(steps)
    assert recorder.rows, "the run planned nowhere"
    return model, recorder


def stored(model: RLAP_MOP, recorder: Recorder) -> np.ndarray:
    return model.replay_buffer.actions[recorder.rows, 0]


def test_the_paper_executes_every_plan() -> None:
    model, recorder = trained()
    np.testing.assert_allclose(stored(model, recorder), np.array(recorder.planned), atol=1e-6)
    assert model.total_planned_steps == len(recorder.rows)


def test_acceptance_executes_only_plans_the_critic_prefers() -> None:
    from stable_baselines3.common.logger import KVWriter, Logger

    class Windows(KVWriter):
        """Each dumped window's rejected fraction, beside how many plans the recorder had seen by then."""

        def __init__(self, recorder: Recorder) -> None:
            self.recorder, self.rows = recorder, []

        def write(self, key_values, key_excluded, step=0) -> None:
            self.rows.append((len(self.recorder.accepted), key_values.get("rlap/plan_rejected_fraction")))

    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="guarded"))
    recorder = model.plan_listener = Recorder(model)
    windows = Windows(recorder)
    model.set_logger(Logger(None, [windows]))
    model.learn(300, log_interval=1)
    accepted = np.array(recorder.accepted)
    q = np.array(recorder.q)
    np.testing.assert_array_equal(accepted, q[:, 0] > q[:, 1])
    assert 0 < accepted.sum() < len(accepted)  # some of each in this run
    np.testing.assert_allclose(stored(model, recorder)[accepted], np.array(recorder.planned)[accepted], atol=1e-6)
    assert model.total_planned_steps == accepted.sum()
    # The logged fraction is each window's share of rejected plans (a window without plans logs none).
    start, logged = 0, 0
    for end, fraction in windows.rows:
        if end > start:
            assert fraction == pytest.approx(1 - accepted[start:end].mean()), (start, end)
            logged += 1
        else:
            assert fraction is None
        start = end
    assert logged > 1


def test_the_q_filter_drops_pairs_the_critic_does_not_prefer() -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="guarded"))
    obs = th.zeros(2, 4)
    planned, actor = th.tensor([[0.5], [-0.5]]), th.tensor([[0.0], [0.0]])
    q = model._critic_value(obs, planned) > model._critic_value(obs, actor)
    term, _ = model._msd_term(actor, obs, planned)
    expected = model.current_msd_coef * ((actor - planned) ** 2).sum(dim=1).mul(q).mean()
    assert th.isclose(term, expected)
    model.planning = "paper"
    unfiltered, _ = model._msd_term(actor, obs, planned)
    assert th.isclose(unfiltered, model.current_msd_coef * th.tensor(0.25))


def test_actions_are_judged_by_the_value_the_actor_maximises() -> None:
    # TD3's actor maximises its first critic, SAC's the minimum over both: the planner, the guards, the imitation
    # filter and the critic's trust all judge by that one value.
    generator = th.Generator().manual_seed(0)  # enough states that the two critics disagree on the minimum
    obs, actions = th.randn(64, 4, generator=generator), th.rand(64, 1, generator=generator) * 2 - 1
    td3 = RLAP_MOP_TD3("MlpPolicy", CARTPOLE, **tiny_kwargs())
    assert th.equal(td3._critic_value(obs, actions), td3.critic.q1_forward(obs, actions).squeeze(-1))
    assert not th.equal(td3._critic_value(obs, actions), th.cat(td3.critic(obs, actions), dim=1).min(dim=1).values)
    assert td3.planning_model.q_value == td3._critic_value
    sac = RLAP_MOP_SAC("MlpPolicy", CARTPOLE, **tiny_kwargs())
    assert th.equal(sac._critic_value(obs, actions), th.cat(sac.critic(obs, actions), dim=1).min(dim=1).values)


def test_the_default_is_the_paper_and_guarded_plans() -> None:
    kwargs = {key: value for key, value in tiny_kwargs().items() if key != "planning"}
    default = RLAP_MOP("MlpPolicy", CARTPOLE, **kwargs)
    assert default.planning == "paper" and not default.guarded()
    model = RLAP_MOP("MlpPolicy", CARTPOLE, planning="guarded", **kwargs)
    recorder = Recorder(model)
    model.plan_listener = recorder
    model.learn(300)
    accepted = np.array(recorder.accepted)
    assert len(accepted) and model.total_planned_steps == accepted.sum()


def test_an_unknown_mode_fails_at_construction() -> None:
    assert PLANNING_MODES == ("paper", "guarded", "auto")
    with pytest.raises(ValueError, match="planning must be one of"):
        RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="safest"))


def test_the_mode_survives_save_and_load(tmp_path) -> None:
    model = RLAP_MOP("MlpPolicy", CARTPOLE, **tiny_kwargs(planning="guarded"))
    model.save(tmp_path / "model")
    loaded = RLAP_MOP.load(tmp_path / "model")
    assert loaded.planning == "guarded" and loaded.guarded() and loaded.plan_listener is None
