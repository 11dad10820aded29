"""The counterfactual planner audit: from the same states, would the policy's own action have done better?

At planned states met during training, the audit copies the training env (:func:`copy_env`) just before
the planned action is executed and replays two branches from that snapshot: (a) the plan, (b) the current
deterministic policy's own action ``pi(s)``, each followed by the current deterministic policy for the rest
of ``horizon`` steps. Per branch it records whether the branch failed (``terminated`` without
``info["is_success"]``) within the horizon, its discounted ``horizon``-step return, and the critic's value
of the first action. The training env, its random streams and the model are left exactly as they were, so
a seeded run trains the same with the audit on or off.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.utils import EzPickle
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecMonitor, VecNormalize

from sb3_rlap.rlap.rlap import RLAP

#: The vectorised wrappers a branch can do without: VecNormalize (the audit normalises the branch's observations
#: with the model's statistics, as training does) and VecMonitor (it only records episodes). Any other one changes
#: what the policy sees or does in a way a branch, replayed on the env below the wrappers, would leave out.
REPLAYABLE_VEC_WRAPPERS: tuple[type[VecEnvWrapper], ...] = (VecNormalize, VecMonitor)


@dataclass(frozen=True)
class AuditedState:
    """One planned state's two branches."""

    plan_failed: bool
    policy_failed: bool
    plan_return: float
    policy_return: float
    plan_q: float
    policy_q: float
    accepted: bool


def summarize(states: list[AuditedState]) -> dict[str, float]:
    """The ``audit/*`` figures of ``states``: failure rates and mean returns and Q of either branch, the share
    of states where the plan returned more than ``pi(s)``, and how often the critic ranked the two branches as
    their returns did (over states where the returns differ)."""
    if not states:
        return {}
    get = lambda name: np.array([getattr(state, name) for state in states], dtype=float)  # noqa: E731
    plan_return, policy_return = get("plan_return"), get("policy_return")
    differ = plan_return != policy_return
    critic_right = np.sign(get("plan_q") - get("policy_q")) == np.sign(plan_return - policy_return)
    return {
        "audit/n_states": float(len(states)),
        "audit/plan_failure_rate": float(get("plan_failed").mean()),
        "audit/policy_failure_rate": float(get("policy_failed").mean()),
        "audit/plan_return": float(plan_return.mean()),
        "audit/policy_return": float(policy_return.mean()),
        "audit/plan_q": float(get("plan_q").mean()),
        "audit/policy_q": float(get("policy_q").mean()),
        "audit/plan_better_fraction": float((plan_return > policy_return).mean()),
        "audit/critic_agreement": float(critic_right[differ].mean()) if differ.any() else float("nan"),
        "audit/accepted_fraction": float(get("accepted").mean()),
    }


def copy_env(env: Any) -> Any:
    """A copy of ``env`` (with its wrappers) that goes on from the same state, for replaying branches.

    ``copy.deepcopy``, except for two kinds of envs in the wrapper chain:

    - SB3's ``Monitor``: its episode counters are copied, its log file is not (an open file cannot be copied, and
      the copy's episodes are not the run's): the copy writes no log;
    - the envs that pickle through Gymnasium's ``EzPickle`` (MuJoCo's, Box2D's): their pickle rebuilds them from
      the constructor's arguments, so a deepcopy would replay from a fresh simulator; their attributes (the
      simulator's data, the random generator) are copied instead.

    An env that needs something else defines ``__deepcopy__``.
    """
    memo: dict[int, Any] = {}
    inner = env
    while inner is not None:
        if isinstance(inner, Monitor) and inner.results_writer is not None:
            memo[id(inner.results_writer)] = None
        if isinstance(inner, EzPickle) and not hasattr(type(inner), "__deepcopy__") and id(inner) not in memo:
            duplicate = object.__new__(type(inner))
            memo[id(inner)] = duplicate
            duplicate.__dict__.update(copy.deepcopy(vars(inner), memo))
        inner = getattr(inner, "env", None)
    return copy.deepcopy(env, memo)


def _dummy_vec_env(env: VecEnv) -> DummyVecEnv:
    """The ``DummyVecEnv`` below ``env``'s vectorised wrappers, which must all be :data:`REPLAYABLE_VEC_WRAPPERS`."""
    while isinstance(env, VecEnvWrapper):
        if not isinstance(env, REPLAYABLE_VEC_WRAPPERS):
            raise TypeError(
                f"PlannerAuditCallback cannot replay {type(env).__name__}: its branches run on copies of the envs "
                f"inside the DummyVecEnv, without the vectorised wrappers, so they would leave out what "
                f"{type(env).__name__} does to observations, actions or rewards. Wrap each env in a Gymnasium "
                f"wrapper that does the same instead (make_vec_env(..., wrapper_class=...); e.g. "
                f"gymnasium.wrappers.FrameStackObservation for VecFrameStack), or train without the audit. "
                f"Replayable: {', '.join(cls.__name__ for cls in REPLAYABLE_VEC_WRAPPERS)}"
            )
        env = env.venv
    if not isinstance(env, DummyVecEnv):
        raise TypeError(
            f"PlannerAuditCallback replays from copies of the training envs, so they must live in this process: "
            f"train on a DummyVecEnv (SB3's default, make_vec_env(..., vec_env_cls=DummyVecEnv)), not "
            f"{type(env).__name__}"
        )
    return env


class PlannerAuditCallback(BaseCallback):
    """Logs ``audit/*`` every ``audit_freq`` steps: plan against the policy's own action, from the same states.

    ``model.learn(n, callback=PlannerAuditCallback())`` on any RLAP model whose training envs can be copied
    by :func:`copy_env` (an env that cannot, for instance one holding a handle to an outside simulator, fails
    at the start of training with the reason). In each window the first ``n_states`` planned states are audited;
    each costs ``2 * horizon`` env steps and policy calls on copies.

    :param audit_freq: environment steps per window (a row of ``audit/*`` per window with audited states)
    :param n_states: planned states audited per window at most
    :param horizon: ``k``: steps per branch (the first action, then the deterministic policy)
    :param verbose: SB3's verbosity
    """

    def __init__(
        self,
        audit_freq: int = 1000,
        n_states: int = 16,
        horizon: int = 10,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if audit_freq < 1 or n_states < 1 or horizon < 1:
            raise ValueError(f"audit_freq, n_states and horizon must be >= 1, got {audit_freq}, {n_states}, {horizon}")
        self.audit_freq = audit_freq
        self.n_states = n_states
        self.horizon = horizon
        self.window: list[AuditedState] = []
        #: every audited state of the run, for a summary at the end (:func:`summarize`)
        self.history: list[AuditedState] = []
        #: per window with audited states: its last step, its ``audit/*`` figures and the critic's trust in force
        #: during it (``critic_trust``: its rank correlation), to compare the two
        self.window_records: list[dict[str, float]] = []
        self._next_dump = audit_freq
        self._envs: DummyVecEnv | None = None

    def _init_callback(self) -> None:
        if not isinstance(self.model, RLAP):
            raise TypeError(f"PlannerAuditCallback audits an RLAP model's plans, got {type(self.model).__name__}")
        self._envs = _dummy_vec_env(self.training_env)
        try:
            copy_env(self._envs.envs[0])
        except Exception as error:
            raise TypeError(
                f"PlannerAuditCallback needs training envs that it can snapshot (copy_env); this one cannot "
                f"({type(error).__name__}: {error}). Give the env a __deepcopy__ that copies its state, or audit "
                f"on a copyable simulation of the task."
            ) from error
        self._next_dump = self.num_timesteps + self.audit_freq

    def _on_training_start(self) -> None:
        self.model.plan_listener = self.audit  # type: ignore[attr-defined]

    def _on_training_end(self) -> None:
        self.model.plan_listener = None  # type: ignore[attr-defined]
        self._dump()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next_dump:
            self._dump()
            self._next_dump += self.audit_freq
        return True

    def _dump(self) -> None:
        figures = summarize(self.window)
        for key, value in figures.items():
            self.logger.record(key, value)
        if figures:
            trust = self.model.critic_trust  # type: ignore[attr-defined]
            self.window_records.append(
                {
                    "step": float(self.num_timesteps),
                    **{key.removeprefix("audit/"): value for key, value in figures.items()},
                    "critic_trust": trust.value,
                }
            )
        self.window = []

    def audit(
        self,
        env_indices: np.ndarray,
        planned: np.ndarray,
        own: np.ndarray,
        q_plan: np.ndarray,
        q_own: np.ndarray,
        accepted: np.ndarray,
    ) -> None:
        """The model's hook, called with planned states before the plan is executed (scaled actions)."""
        assert self._envs is not None
        for i, env_index in enumerate(env_indices):
            if len(self.window) >= self.n_states:
                return
            snapshot = self._envs.envs[int(env_index)]
            plan_failed, plan_return = self._branch(snapshot, planned[i])
            policy_failed, policy_return = self._branch(snapshot, own[i])
            state = AuditedState(
                plan_failed,
                policy_failed,
                plan_return,
                policy_return,
                float(q_plan[i]),
                float(q_own[i]),
                bool(accepted[i]),
            )
            self.window.append(state)
            self.history.append(state)

    def _branch(self, snapshot: Any, first_action: np.ndarray) -> tuple[bool, float]:
        """Failure within the horizon and the discounted return of ``first_action`` then the policy, on a copy."""
        model: Any = self.model
        env = copy_env(snapshot)
        action = model.policy.unscale_action(first_action[None])[0]
        total, discount = 0.0, 1.0
        for _ in range(self.horizon):
            obs, reward, terminated, truncated, info = env.step(action)
            total += discount * float(reward)
            discount *= model.gamma
            if terminated:
                return not info.get("is_success", False), total
            if truncated:
                break
            if model._vec_normalize_env is not None:
                obs = model._vec_normalize_env.normalize_obs(obs)
            action, _ = model.predict(obs, deterministic=True)
        return False, total
