"""Warm-started searches (``warm_generations``): each env's search resumes from its previous step's final population.

Consecutive states of an episode differ little, so the final population of one step's search is a good start for the
next step's: a resumed search (:meth:`sb3_rlap.planners.Planner.resume`) re-evaluates it at the new state and runs
``warm_generations`` generations of offspring instead of a fresh search's ``n_generations``. :class:`SearchMemory`
keeps the populations of one environment step, per env, for the next: an env resumes only where its previous step
was planned and did not end its episode.
"""

from __future__ import annotations

import numpy as np
import torch as th

from sb3_rlap.planners import Planner, PlanningModel, PlanResult


def resumable(planner: Planner) -> bool:
    """Whether ``planner`` can resume a search (it overrides :meth:`~sb3_rlap.planners.Planner.resume`)."""
    return type(planner).resume is not Planner.resume


class SearchMemory:
    """The final populations of the searches of the previous environment step, per env (training state: saved with
    the model, like the planned pairs)."""

    def __init__(self) -> None:
        #: env index -> final population ``(P, d)`` of its search at the previous step
        self.populations: dict[int, np.ndarray] = {}
        # The searches of the step in progress, kept by :meth:`end_step` for the next one.
        self._searched: dict[int, np.ndarray] = {}

    def plan(
        self,
        planner: Planner,
        obs: th.Tensor,
        model: PlanningModel,
        rng: np.random.Generator,
        envs: np.ndarray | None,
        warm_generations: int | None,
    ) -> PlanResult:
        """Plan for ``obs`` ``(k, obs_dim)``: fresh searches as ``planner.plan`` runs them, and with
        ``warm_generations`` and ``envs`` (the env of each row) resumed ones for the envs searched at the previous
        step (one call for the fresh rows, then one for the resumed ones, each batched).

        :param envs: the env of each row during training; ``None`` (inference): fresh searches, nothing kept
        :param warm_generations: generations of a resumed search; ``None``: every search fresh, nothing kept
        """
        if warm_generations is None or envs is None:
            return planner.plan(obs, model, rng)
        warm = np.array([int(env) in self.populations for env in envs], dtype=bool)
        fresh = np.flatnonzero(~warm)
        resumed = np.flatnonzero(warm)
        actions = np.empty((len(obs), planner.action_dim), dtype=np.float32)
        sizes = np.empty(len(obs), dtype=np.int64)
        spreads = np.full(len(obs), np.nan)
        populations: list[tuple[np.ndarray, th.Tensor | None]] = []
        if len(fresh):
            result = planner.plan(obs[th.as_tensor(fresh, device=obs.device)], model, rng)
            actions[fresh], sizes[fresh] = result.actions, result.pareto_sizes
            if result.front_spreads is not None:
                spreads[fresh] = result.front_spreads
            populations.append((fresh, result.population))
        if len(resumed):
            start = np.stack([self.populations[int(env)] for env in envs[resumed]])
            result = planner.resume(
                obs[th.as_tensor(resumed, device=obs.device)],
                model,
                rng,
                th.as_tensor(start, device=obs.device),
                warm_generations,
            )
            actions[resumed], sizes[resumed] = result.actions, result.pareto_sizes
            if result.front_spreads is not None:
                spreads[resumed] = result.front_spreads
            populations.append((resumed, result.population))
        self._searched = {}
        for rows, population in populations:
            if population is not None:  # a planner that keeps no population: its envs start afresh next step
                final = population.detach().cpu().numpy()
                self._searched.update((int(envs[row]), final[i]) for i, row in enumerate(rows))
        return PlanResult(actions, sizes, front_spreads=None if np.isnan(spreads).all() else spreads)

    def end_step(self, dones: np.ndarray) -> None:
        """Close an environment step: the envs searched in it resume at the next one, unless their episode ended."""
        self.populations = {env: population for env, population in self._searched.items() if not dones[env]}
        self._searched = {}

    def clear(self) -> None:
        """Forget every population (the envs were reset)."""
        self.populations, self._searched = {}, {}
