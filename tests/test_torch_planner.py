"""The torch planners: the same search as pymoo's (operators, ranks, hypervolume), batched and seeded.

Random streams: every state of a batch gets its own ``torch.Generator``, seeded in state order from
the ``rng`` passed to ``plan``, and a search draws all its random numbers up front. So a state
sees the same random numbers whether it is planned alone or in a batch (tested exactly below), and
with a one-generation search the results are identical. Later generations are equal only up to
last-bit rounding -- CPU kernels round a tensor's vectorised body and its tail differently (``pow``
on a batch of 6 vs of 1) -- so longer searches are tested as statistically equal: per-state
hypervolume and chosen actions within tolerances.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from scipy.stats import ks_2samp

from sb3_rlap.envs.cartpole import MOCartPoleEnv, random_transitions
from sb3_rlap.planners import MOP_PLANNERS, PLANNER_NAMES, SOP_PLANNERS, PlanningModel
from sb3_rlap.planners.selection import SELECTION_RULES
from sb3_rlap.planners.torch_backend import TorchGAPlanner, TorchNSGA2Planner, _rank_and_crowding

th.set_num_threads(1)

POP, GENS, SEEDS = 50, 20, range(10)
A, B = -0.3, 0.5


def mop(backend: str = "torch", action_dim: int = 1, n_obj: int = 2, **kwargs):
    args = dict(
        action_dim=action_dim,
        population_size=POP,
        n_generations=GENS,
        planning_objectives=list(range(n_obj)),
        primary_objective=0,
        n_candidates=5,
        selection="q_then_primary",
        objective_weights=np.ones(n_obj),
    )
    args.update(kwargs)
    return MOP_PLANNERS[backend](**args)


def model_of(objectives, q_value=None) -> PlanningModel:
    return PlanningModel(
        predict_rewards=objectives,
        to_rewards=lambda values: values,
        q_value=q_value or (lambda obs, actions: -(actions**2).sum(dim=1)),
    )


def two_parabolas(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """(a) -(x-a)^2 and -(x-b)^2: the Pareto set is [a, b]."""
    x = actions[:, 0]
    return th.stack([-((x - A) ** 2), -((x - B) ** 2)], dim=1)


def zdt2(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """(b) ZDT2 on the action box mapped to [0, 1]^2: a non-convex front f2 = 1 - f1^2 at x2 = 0."""
    u = (actions + 1.0) / 2.0
    g = 1.0 + 9.0 * u[:, 1]
    f1 = u[:, 0]
    return -th.stack([f1, g * (1.0 - (f1 / g) ** 2)], dim=1)


def state_parabolas(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """-(x - obs_0)^2 and -(x - obs_1)^2: a different Pareto set [obs_0, obs_1] per state."""
    x = actions[:, 0]
    return th.stack([-((x - obs[:, 0]) ** 2), -((x - obs[:, 1]) ** 2)], dim=1)


def front_hv(planner, obs: th.Tensor, model: PlanningModel, seed: int, hv: HV) -> float:
    """Hypervolume (pymoo's HV, minimisation of -objectives) of the final first front, one state."""
    population, rank = planner.search(obs, model, np.random.default_rng(seed))
    with th.no_grad():
        values = model.predict_rewards(obs.expand(population.shape[1], -1), population[0])
    return float(hv(-values[rank[0] == 0].numpy().astype(np.float64)))


def hv_ratio(obs: th.Tensor, model: PlanningModel, reference: np.ndarray, action_dim: int) -> float:
    hv = HV(ref_point=reference)
    medians = {
        backend: np.median([front_hv(mop(backend, action_dim), obs, model, seed, hv) for seed in SEEDS])
        for backend in ("torch", "pymoo")
    }
    return medians["torch"] / medians["pymoo"]


# ---------------------------------------------------------------------------------------------- registration
def test_the_torch_backend_is_registered():
    assert "torch" in PLANNER_NAMES
    planner = mop("torch")
    assert isinstance(planner, TorchNSGA2Planner) and planner.batched
    sop = SOP_PLANNERS["torch"](1, POP, GENS, np.ones(2))
    assert isinstance(sop, TorchGAPlanner) and sop.batched


# ------------------------------------------------------------------------------------- operators vs pymoo
@pytest.mark.parametrize("discrete", [False, True])
@pytest.mark.parametrize("n_obj", [1, 2, 3])
def test_ranks_and_crowding_equal_pymoos(n_obj, discrete):
    """Ranks equal pymoo's non-dominated sorting exactly (with ties and duplicates); crowding
    distances equal pymoo's per-front ones where values are distinct."""
    rng = np.random.default_rng(n_obj)
    for _ in range(20):
        size = int(rng.integers(3, 80))
        shape = (3, size, n_obj)
        values = rng.integers(0, 5, size=shape) if discrete else rng.normal(size=shape)
        values = values.astype(np.float32)
        rank_key, crowding = _rank_and_crowding(th.as_tensor(values).transpose(1, 2).contiguous(), size, {})
        for b in range(3):
            fronts = NonDominatedSorting().do(-values[b].astype(np.float64))
            expected = np.empty(size, dtype=np.int64)
            for k, front in enumerate(fronts):
                expected[front] = k
            np.testing.assert_array_equal(rank_key[b].numpy().astype(np.int64) + size, expected)
            if discrete or n_obj == 1:
                continue
            for front in fronts:
                reference = calc_crowding_distance(-values[b][front].astype(np.float64)) * n_obj
                if len(front) <= 2:
                    reference = np.full(len(front), np.inf)
                np.testing.assert_allclose(crowding[b].numpy()[front], reference, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize(
    "parents",
    [[[-0.3], [0.6]], [[-0.9, 0.2], [-0.8, 0.9]], [[-1.0], [-1.0]], [[0.95], [0.99]]],
)
def test_crossover_and_mutation_follow_pymoos_distribution(parents):
    """SBX + PM children of fixed parents: the same distribution as pymoo's SBX(15, 0.9) + PM(20)."""
    parents = np.asarray(parents, dtype=np.float64)
    dim, n = parents.shape[1], 20000
    planner = TorchGAPlanner(dim, n, 2, np.ones(1))
    _, (gen,) = planner._draw(th.zeros(1, 1), np.random.default_rng(0))
    population = th.zeros(1, n, dim)
    population[0, :2] = th.as_tensor(parents, dtype=th.float32)
    index = th.zeros(1, n, dim, dtype=th.long)
    index[0, n // 2 :] = 1  # every mating is (parent 0, parent 1)
    gen.parents = index
    half, one, two = (th.tensor(c) for c in (0.5, 1.0, 2.0))
    ours = planner._offspring(population, gen, half, one, two)[0].numpy()

    problem = Problem(n_var=dim, n_obj=1, xl=-1.0, xu=1.0)
    matings = np.array([[0, 1]] * (n // 2))
    theirs = SBX(eta=15, prob=0.9).do(
        problem, Population.new("X", parents), matings, random_state=np.random.default_rng(1)
    )
    theirs = PM(eta=20).do(problem, theirs, random_state=np.random.default_rng(2)).get("X").astype(np.float32)
    for j in range(dim):
        assert ks_2samp(ours[:, j], theirs[:, j]).pvalue > 1e-3
        unchanged = np.isin(ours[:, j], parents[:, j].astype(np.float32)).mean()
        assert unchanged == pytest.approx(np.isin(theirs[:, j], parents[:, j].astype(np.float32)).mean(), abs=0.02)
    assert np.isfinite(ours).all() and np.abs(ours).max() <= 1.0


# ----------------------------------------------------------------------------------- hypervolume parity
def test_hypervolume_parity_on_a_one_dimensional_front():
    ratio = hv_ratio(th.zeros(1, 4), model_of(two_parabolas), np.full(2, 1.1 * (B - A) ** 2), action_dim=1)
    print(f"HV torch / pymoo, (a) 1-D two parabolas: {ratio:.4f}")
    assert ratio >= 0.98


def test_hypervolume_parity_on_a_non_convex_front():
    ratio = hv_ratio(th.zeros(1, 4), model_of(zdt2), np.array([1.1, 1.1]), action_dim=2)
    print(f"HV torch / pymoo, (b) ZDT2 on [-1, 1]^2: {ratio:.4f}")
    assert ratio >= 0.98


@pytest.fixture(scope="module")
def cartpole_reward_model():
    """A small MLP fitted to log rewards of MOCartPoleEnv transitions (random states and actions) and
    four dangerous states where its two objectives conflict (sizeable Pareto sets on a grid)."""
    env = MOCartPoleEnv()
    states, actions, rewards = random_transitions(2000, seed=0)
    obs = th.as_tensor(states, dtype=th.float32)
    inputs = th.cat([obs, th.as_tensor(actions)], dim=1)
    targets = th.log(th.as_tensor(rewards).clamp_min(1e-8))
    th.manual_seed(0)
    net = th.nn.Sequential(th.nn.Linear(5, 32), th.nn.Tanh(), th.nn.Linear(32, 32), th.nn.Tanh(), th.nn.Linear(32, 2))
    optimizer = th.optim.Adam(net.parameters(), lr=1e-2)
    for _ in range(300):
        loss = ((net(inputs) - targets) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert loss.item() < 0.7 * targets.var(dim=0).mean().item()  # it learned something

    def predict(o: th.Tensor, a: th.Tensor) -> th.Tensor:
        with th.no_grad():
            return net(th.cat([o, a], dim=1))

    dangerous = obs[(obs[:, 0].abs() > 0.8 * env.bound_theta) | (obs[:, 2].abs() > 0.8 * env.bound_x)]
    grid = th.linspace(-1.0, 1.0, 201).unsqueeze(1)
    sizes = np.array(
        [
            len(NonDominatedSorting().do(-predict(s.expand(201, -1), grid).numpy(), only_non_dominated_front=True))
            for s in dangerous
        ]
    )
    conflicting = dangerous[np.argsort(sizes, kind="stable")]
    chosen = conflicting[[int(q * (len(conflicting) - 1)) for q in (0.8, 0.9, 0.95, 1.0)]]
    return PlanningModel(predict, th.exp, lambda o, a: th.zeros(len(a))), chosen


def test_hypervolume_parity_on_a_cartpole_reward_model(cartpole_reward_model):
    model, states = cartpole_reward_model
    grid = th.linspace(-1.0, 1.0, 2001).unsqueeze(1)
    ratios = []
    for state in states:
        worst = -model.predict_rewards(state.expand(len(grid), -1), grid).numpy()
        # The reference point: the box's nadir (worst value of each objective over the action box).
        reference = worst.max(axis=0) + 0.01 * (worst.max(axis=0) - worst.min(axis=0))
        ratios.append(hv_ratio(state.unsqueeze(0), model, reference.astype(np.float64), action_dim=1))
    print("HV torch / pymoo, (c) cart-pole reward model, per state:", np.round(ratios, 4))
    assert min(ratios) >= 0.98


# ------------------------------------------------------------------------------- batches and seeding
STATES = th.tensor(np.random.default_rng(1).uniform(-1, 1, size=(6, 4)), dtype=th.float32)


@pytest.mark.parametrize("planner_class", ["mop", "sop"])
def test_a_batch_draws_each_states_stream_as_planned_alone(planner_class):
    """Same random numbers per state, batch or not: a one-generation search is identical."""
    planner = mop(n_generations=1) if planner_class == "mop" else TorchGAPlanner(1, POP, 1, np.ones(2))
    model = model_of(state_parabolas)
    batched, _ = planner.search(STATES, model, np.random.default_rng(7))
    rng = np.random.default_rng(7)
    alone = th.cat([planner.search(STATES[i : i + 1], model, rng)[0] for i in range(len(STATES))])
    assert th.equal(batched, alone)

    planner = mop()
    batch_init, batch_gens = planner._draw(STATES, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    for i in range(len(STATES)):
        init, gens = planner._draw(STATES[i : i + 1], rng, None)
        assert th.equal(batch_init[i], init[0])
        assert all(
            th.equal(bg.sbx_u[i], g.sbx_u[0]) and th.equal(bg.parents[i], g.parents[0])
            for bg, g in zip(batch_gens, gens)
        )


def test_batched_planning_is_statistically_equal_to_planning_one_by_one():
    planner, model = mop(), model_of(state_parabolas)
    hv_batch, hv_alone, gaps = [], [], []
    for seed in range(5):
        batched, rank_b = planner.search(STATES, model, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        for i in range(len(STATES)):
            alone, rank_a = planner.search(STATES[i : i + 1], model, rng)
            lo, hi = sorted(STATES[i, :2].tolist())
            hv = HV(ref_point=np.full(2, 1.1 * (hi - lo) ** 2 + 1e-3))
            for population, rank, out in ((batched[i], rank_b[i], hv_batch), (alone[0], rank_a[0], hv_alone)):
                values = state_parabolas(STATES[i : i + 1].expand(POP, -1), population)
                out.append(hv(-values[rank == 0].numpy().astype(np.float64)))
            # no cross-talk: each state's front lies in its own Pareto set [obs_0, obs_1]
            front = batched[i][rank_b[i] == 0, 0]
            gaps.append(max(lo - front.min().item(), front.max().item() - hi, 0.0))
    assert max(gaps) < 0.02
    np.testing.assert_allclose(np.mean(hv_batch), np.mean(hv_alone), rtol=0.01)
    np.testing.assert_allclose(hv_batch, hv_alone, rtol=0.05)
    # and the executed actions agree
    batched_actions = planner.plan(STATES, model, np.random.default_rng(9)).actions
    rng = np.random.default_rng(9)
    alone_actions = np.concatenate([planner.plan(STATES[i : i + 1], model, rng).actions for i in range(len(STATES))])
    assert np.median(np.abs(batched_actions - alone_actions)) < 0.01


def test_seeded_searches_repeat_and_different_seeds_differ():
    planner, model = mop(), model_of(two_parabolas)
    first = planner.plan(STATES, model, np.random.default_rng(5))
    again = planner.plan(STATES, model, np.random.default_rng(5))
    np.testing.assert_array_equal(first.actions, again.actions)
    pop_a, _ = planner.search(STATES[:1], model, np.random.default_rng(0))
    pop_b, _ = planner.search(STATES[:1], model, np.random.default_rng(1))
    assert not th.equal(pop_a, pop_b)


# ---------------------------------------------------------------------------------------- SOP and warm start
@pytest.mark.parametrize("action_dim", [1, 2])
def test_the_ga_finds_the_weighted_optimum(action_dim):
    """Maximise 3 r1 + r2 with r1 = -|x - c1|^2, r2 = -|x - c2|^2: optimum (3 c1 + c2) / 4, per state."""

    def objectives(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        c1, c2 = obs[:, None, 0], obs[:, None, 1]
        return th.stack([-((actions - c1) ** 2).sum(1), -((actions - c2) ** 2).sum(1)], dim=1)

    planner = SOP_PLANNERS["torch"](action_dim, POP, GENS, np.array([3.0, 1.0]))
    result = planner.plan(STATES, model_of(objectives), np.random.default_rng(0))
    optimum = ((3 * STATES[:, 0] + STATES[:, 1]) / 4).numpy()
    assert result.actions.shape == (len(STATES), action_dim)
    np.testing.assert_allclose(result.actions, np.repeat(optimum[:, None], action_dim, axis=1), atol=0.02)
    np.testing.assert_array_equal(result.pareto_sizes, 1)


# -------------------------------------------------------------------------------------- options and shapes
@pytest.mark.parametrize("selection", SELECTION_RULES)
def test_every_selection_rule_plans_a_batch(selection):
    def three(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return -th.stack([((actions - c) ** 2).sum(1) for c in (0.5, -0.5, 0.0)], dim=1)

    planner = mop(
        action_dim=3,
        population_size=11,
        n_generations=4,
        planning_objectives=[0, 2],
        objective_weights=np.ones(3),
        selection=selection,
        n_candidates=3,
    )
    result = planner.plan(STATES, model_of(three), np.random.default_rng(0))
    assert result.actions.shape == (len(STATES), 3) and result.actions.dtype == np.float32
    assert np.abs(result.actions).max() <= 1.0
    assert ((result.pareto_sizes >= 1) & (result.pareto_sizes <= 11)).all()


def test_three_planning_objectives_reach_their_pareto_set():
    centres = th.tensor([[0.5, 0.0], [-0.5, 0.0], [0.0, 0.5]])

    def three(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return -((actions.unsqueeze(1) - centres) ** 2).sum(-1)

    population, rank = mop(action_dim=2, n_obj=3).search(th.zeros(2, 4), model_of(three), np.random.default_rng(0))
    front = population[rank == 0]
    assert len(front) >= POP  # most of both populations are non-dominated
    # The Pareto set is the triangle of the centres: every front member is (nearly) inside it.
    assert front[:, 1].min() >= -0.05 and front[:, 1].max() <= 0.55 and front[:, 0].abs().max() <= 0.55


@pytest.mark.skipif(not th.cuda.is_available(), reason="CUDA not available")
def test_planning_on_cuda_matches_the_cpu_statistically():
    planner, model = mop(), model_of(state_parabolas)
    obs = STATES.cuda()
    result = planner.plan(obs, model, np.random.default_rng(0))
    population, rank = planner.search(obs, model, np.random.default_rng(0))
    assert population.device.type == "cuda" and rank.device.type == "cuda"
    lo, hi = np.sort(STATES[:, :2].numpy(), axis=1).T
    assert ((result.actions[:, 0] >= lo - 0.02) & (result.actions[:, 0] <= hi + 0.02)).all()
    big = planner.plan(obs.repeat(43, 1), model, np.random.default_rng(0))  # 258 states at once
    assert big.actions.shape == (258, 1) and np.isfinite(big.actions).all()


def test_learn_with_the_torch_backend_plans_several_envs_per_call():
    rlap = pytest.importorskip("sb3_rlap")
    from stable_baselines3.common.env_util import make_vec_env

    from tests.conftest import CARTPOLE, tiny_kwargs

    model = rlap.RLAP_MOP("MlpPolicy", make_vec_env(CARTPOLE, n_envs=4, seed=0), **tiny_kwargs(planner="torch"))
    calls = []
    plan = model.planner.plan

    def counting_plan(obs, *args, **kwargs):
        calls.append(len(obs))
        return plan(obs, *args, **kwargs)

    model.planner.plan = counting_plan
    model.learn(400)
    assert isinstance(model.planner, TorchNSGA2Planner)
    assert model.total_planned_steps > 0 and max(calls) > 1
