"""What every planner backend shares: the model it searches over, its result and its interface.

A planner searches the scaled action box ``[-1, 1]^d`` for a batch of states. It knows nothing of
Stable-Baselines3: it sees the learned models only through :class:`PlanningModel`, so it can be
tested on hand-written problems.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch as th

from sb3_rlap.planners.selection import select_candidates, validate_selection

# (observations (N, obs_dim), actions (N, d)) -> values
PairFunction = Callable[[th.Tensor, th.Tensor], th.Tensor]


@dataclass
class PlanningModel:
    """The learned functions a planner evaluates, each on flat batches of (state, action) pairs.

    :param predict_rewards: ``(N, obs_dim), (N, d) -> (N, m)``: the reward model's outputs in its
        fitted space, monotone increasing in every objective's reward (so Pareto sets and argmaxes
        are those of the rewards themselves)
    :param to_rewards: maps ``predict_rewards`` outputs back to reward space (identity for raw fits,
        ``exp`` for log fits); used where objectives are added or normalised
    :param q_value: ``(N, obs_dim), (N, d) -> (N,)``: the critic
    :param predict_rewards_at: optional, ``obs (N, obs_dim) -> (actions (N, d) -> (N, m))``: ``predict_rewards`` at
        fixed states for repeated calls, its state-only work done once, equal bit for bit (see :meth:`at_states`)
    """

    predict_rewards: PairFunction
    to_rewards: Callable[[th.Tensor], th.Tensor]
    q_value: PairFunction
    predict_rewards_at: Callable[[th.Tensor], Callable[[th.Tensor], th.Tensor]] | None = None

    def at_states(self, obs: th.Tensor) -> Callable[[th.Tensor], th.Tensor]:
        """``predict_rewards(obs, actions)`` as a function of ``actions``, for a search that evaluates many
        populations at the same flat states ``obs`` (``predict_rewards_at``'s where given)."""
        if self.predict_rewards_at is None:
            return functools.partial(self.predict_rewards, obs)
        return self.predict_rewards_at(obs)


@dataclass
class PlanResult:
    """Actions chosen for a batch of ``B`` states.

    :param actions: scaled actions in ``[-1, 1]``, shape ``(B, d)``
    :param pareto_sizes: size of the final first front per state (1 for single-objective planning)
    :param population: the final populations ``(B, P, d)`` on the planner's device, which
        :meth:`Planner.resume` continues from (``None``: the planner keeps none)
    :param front_spreads: per state, the first front's spread in reward space: the mean over the planning
        objectives of the front's range of predicted rewards (multi-objective planning; 0 for a front collapsed
        onto one point whatever its size)
    """

    actions: np.ndarray
    pareto_sizes: np.ndarray
    population: th.Tensor | None = None
    front_spreads: np.ndarray | None = None


class Planner(ABC):
    """Evolutionary search over the scaled action box for a batch of states.

    :param action_dim: ``d``
    :param population_size: individuals per generation (the paper's ``N``)
    :param n_generations: generations per plan
    """

    #: Whether :meth:`plan` searches a batch of states in one call (else one state after another).
    batched: bool = False

    def __init__(self, action_dim: int, population_size: int, n_generations: int) -> None:
        if population_size < 4:
            raise ValueError(f"population_size must be >= 4 for crossover and tournaments, got {population_size}")
        if n_generations < 1:
            raise ValueError(f"n_generations must be >= 1, got {n_generations}")
        self.action_dim = action_dim
        self.population_size = population_size
        self.n_generations = n_generations

    @abstractmethod
    def plan(self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator) -> PlanResult:
        """Plan actions for ``obs`` of shape ``(B, obs_dim)`` (already preprocessed for the networks), from a
        uniform initial population in ``[-1, 1]^d``, as in the paper.

        :param rng: source of the search's seeds, so a seeded run is reproducible
        """

    def resume(
        self, obs: th.Tensor, model: PlanningModel, rng: np.random.Generator, population: th.Tensor, n_generations: int
    ) -> PlanResult:
        """Continue searches from earlier final populations (``PlanResult.population``) at new states ``obs``.

        The populations ``(B, P, d)`` are evaluated at ``obs`` and ranked as a first generation would be (the
        states moved, so their old objective values are stale), then ``n_generations`` generations of offspring
        follow; ``n_generations=0`` chooses the plan among the populations themselves. Planners that cannot
        resume a search keep this default, which raises.

        :param population: the populations to start from, one per state
        :param n_generations: generations of offspring after the populations' evaluation
        """
        raise NotImplementedError(f"{type(self).__name__} cannot resume a search (it has no resume())")


class MultiObjectivePlanner(Planner):
    """RLAP-MOP's planner (paper Algorithm 2): NSGA-II on the planning objectives, then a selection rule.

    :param planning_objectives: indices of the objectives NSGA-II maximises
    :param primary_objective: index of the primary objective (for ``q_then_primary`` and ``primary``)
    :param n_candidates: the paper's ``n``, the Q-filtered set size
    :param selection: a rule of :data:`sb3_rlap.planners.selection.SELECTION_RULES`
    :param objective_weights: weights of the ``aggregate`` rule, one per objective (their number is
        the number of objectives ``m``)
    """

    def __init__(
        self,
        action_dim: int,
        population_size: int,
        n_generations: int,
        planning_objectives: list[int],
        primary_objective: int,
        n_candidates: int,
        selection: str,
        objective_weights: np.ndarray,
    ) -> None:
        super().__init__(action_dim, population_size, n_generations)
        if not 1 <= n_candidates <= population_size:
            raise ValueError(f"n_candidates must be in [1, population_size={population_size}], got {n_candidates}")
        m = len(objective_weights)
        if not 0 <= primary_objective < m:
            raise ValueError(f"primary_objective must be in [0, reward_dim={m}), got {primary_objective}")
        bad = [i for i in planning_objectives if not 0 <= i < m]
        if bad or not planning_objectives or len(set(planning_objectives)) != len(planning_objectives):
            raise ValueError(
                f"planning_objectives must be distinct indices in [0, reward_dim={m}), got {planning_objectives}"
            )
        self.planning_objectives = list(planning_objectives)
        self.primary_objective = primary_objective
        self.n_candidates = n_candidates
        self.selection = validate_selection(selection)
        self.objective_weights = np.asarray(objective_weights, dtype=np.float32)

    def choose(
        self, obs: th.Tensor, population: th.Tensor, rank: th.Tensor, model: PlanningModel
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Apply the selection rule to final populations.

        :param obs: ``(B, obs_dim)``
        :param population: ``(B, P, d)``
        :param rank: ``(B, P)`` non-domination ranks on the planning objectives
        :return: the chosen actions ``(B, d)``, the first-front sizes ``(B,)`` and their spreads ``(B,)``
            (:attr:`PlanResult.front_spreads`)
        """
        batch, pop, dim = population.shape
        flat_obs = obs.repeat_interleave(pop, dim=0)
        flat_actions = population.reshape(batch * pop, dim)
        rewards = model.to_rewards(model.predict_rewards(flat_obs, flat_actions)).reshape(batch, pop, -1)
        q_values = model.q_value(flat_obs, flat_actions).reshape(batch, pop)
        weights = th.as_tensor(self.objective_weights, dtype=rewards.dtype, device=rewards.device)
        index = select_candidates(
            self.selection,
            rewards,
            q_values,
            rank,
            self.primary_objective,
            self.planning_objectives,
            weights,
            self.n_candidates,
        )
        chosen = th.gather(population, 1, index.view(batch, 1, 1).expand(batch, 1, dim)).squeeze(1)
        front = (rank == 0).unsqueeze(-1)
        planned = rewards[..., list(self.planning_objectives)]
        top = th.where(front, planned, th.full_like(planned, -th.inf)).amax(dim=1)
        bottom = th.where(front, planned, th.full_like(planned, th.inf)).amin(dim=1)
        return chosen, front.squeeze(-1).sum(dim=1), (top - bottom).mean(dim=1)


class SingleObjectivePlanner(Planner):
    """RLAP-SOP's planner (paper Algorithm 1): a GA maximising ``sum_i w_i r_i`` in reward space.

    :param objective_weights: ``w``, one weight per objective
    """

    def __init__(
        self, action_dim: int, population_size: int, n_generations: int, objective_weights: np.ndarray
    ) -> None:
        super().__init__(action_dim, population_size, n_generations)
        self.objective_weights = np.asarray(objective_weights, dtype=np.float32)

    def fitness(self, obs: th.Tensor, actions: th.Tensor, model: PlanningModel) -> th.Tensor:
        """Weighted reward sum for flat ``(N, obs_dim), (N, d)`` pairs, shape ``(N,)``."""
        return self.weighted_sum(model.predict_rewards(obs, actions), model)

    def weighted_sum(self, outputs: th.Tensor, model: PlanningModel) -> th.Tensor:
        """:meth:`fitness` of the reward model's outputs ``(N, m)``."""
        rewards = model.to_rewards(outputs)
        weights = th.as_tensor(self.objective_weights, dtype=rewards.dtype, device=rewards.device)
        return (rewards * weights).sum(dim=-1)
