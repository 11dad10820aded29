"""Training failures on any env: episodes the env ended itself (``terminated``) against those the time limit cut.

The benchmark counts failures by the same rule (:func:`is_failure`): an episode fails when its last info says
so (``info["failure"]``, where the env gives it), else when it ends without being truncated and without
``info["is_success"]``. An env whose termination can be a success (a goal reached) marks it with
``info["is_success"] = True``, SB3's convention, so that it is not counted.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback


def is_failure(info: dict[str, Any]) -> bool:
    """Whether an episode's last ``info`` marks a failure: the env's own ``info["failure"]`` where it gives one (an
    env whose success does not end the episode, such as Palpation-v2, whose successful episodes can still fail
    later), else ended by the env (not ``TimeLimit.truncated``) and not ``info["is_success"]``."""
    if "failure" in info:
        return bool(info["failure"])
    return not info.get("TimeLimit.truncated", False) and not info.get("is_success", False)


class TrainingFailuresCallback(BaseCallback):
    """Logs ``rollout/failures``, ``rollout/truncations`` and ``rollout/failures_per_1000_steps`` with SB3's logger.

    ``model.learn(n, callback=TrainingFailuresCallback())`` on any SB3 algorithm (RLAP's or not). The counts
    are totals since the callback was made (one instance passed to several ``learn()`` calls keeps counting);
    ``failures_per_1000_steps`` divides by the environment steps it has seen, summed over the envs.

    :param verbose: SB3's verbosity
    """

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        #: Failed episodes (:func:`is_failure`): ended by the env itself and not marked ``info["is_success"]``,
        #: or marked ``info["failure"]``.
        self.failures = 0
        #: Episodes cut by a time limit (``info["TimeLimit.truncated"]``, which SB3's VecEnvs set) that did not fail.
        self.truncations = 0
        #: Episodes ended in any way.
        self.episodes = 0
        #: Environment steps seen, summed over the envs.
        self.steps = 0

    def _on_step(self) -> bool:
        dones, infos = self.locals["dones"], self.locals["infos"]
        self.steps += len(dones)
        for done, info in zip(dones, infos, strict=True):
            if done:
                self.episodes += 1
                if is_failure(info):
                    self.failures += 1
                elif info.get("TimeLimit.truncated", False):
                    self.truncations += 1
        # Recorded every step: SB3 dumps the logger at episode ends (off-policy) or rollout ends (on-policy).
        self.logger.record("rollout/failures", self.failures)
        self.logger.record("rollout/truncations", self.truncations)
        self.logger.record("rollout/failures_per_1000_steps", 1000.0 * self.failures / self.steps)
        return True
