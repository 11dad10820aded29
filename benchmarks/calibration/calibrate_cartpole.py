"""Calibrate MOCartPole-v1's unspecified constants to the paper's DDPG level, and choose its velocity bounds.

    python benchmarks/calibration/calibrate_cartpole.py screen [--candidates NAME ...] [--seeds 0 1 2]
    python benchmarks/calibration/calibrate_cartpole.py confirm --candidates NAME [--seeds 0 1 ... 9]
    python benchmarks/calibration/calibrate_cartpole.py bounds [--candidates NAME]
    python benchmarks/calibration/calibrate_cartpole.py table

**DDPG only** (SPEC section 3): ``sb3_rlap.DDPGBaseline`` with exactly the hyperparameters of the
``sb3_rlap/MOCartPole-v0`` entry of ``sb3_rlap/hyperparams/ddpg.yml`` (``load_hyperparams``), trained
for the entry's 6000 steps on a candidate's cart-pole, then its final deterministic policy evaluated on 20 episodes
(env ``i`` reset with seed ``10000 + i``): SR = fraction with ``info["is_success"]`` on the last step, ER = the
discounted return (gamma 0.99) of the scalar reward ``r_p + r_c``. RLAP is never run here.

Resumable: every finished run appends one JSON line to ``results_cartpole.jsonl`` beside this file, and a rerun
skips the (stage, constants, seed, steps) already there. ``confirm`` first checks that the registered
``sb3_rlap/MOCartPole-v1`` has the candidate's constants, then trains and evaluates through that id; ``screen``
builds ``MOCartPoleEnv`` with a candidate's constants directly.

``bounds`` applies the velocity-bound rule (docs/calibration.md) with a saturated-LQR oracle and writes
``velocity_bounds_cartpole.json``. ``table`` prints the markdown table of every candidate in the results file.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np
import scipy.linalg
import torch as th

from sb3_rlap.experiments.benchmark.evaluation import ER_GAMMA, EVAL_SEED_OFFSET
from sb3_rlap.experiments.hyperparams import load_hyperparams, model_kwargs

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results_cartpole.jsonl")
BOUNDS_OUT = os.path.join(HERE, "velocity_bounds_cartpole.json")
HP_ENTRY = "sb3_rlap/MOCartPole-v0"
EVAL_EPISODES = 20

# Every candidate tried, as overrides of v0's constructor defaults (bound_theta 0.3 rad, bound_x 0.8 m,
# max_force 30 N, dt 0.02 s, init_noise 0.05). Appended to as the search went on; never edited.
CANDIDATES: dict[str, dict[str, float]] = {
    "v0": {},
    "f60": {"max_force": 60.0},
    "f80": {"max_force": 80.0},
    "f100": {"max_force": 100.0},
    "f70": {"max_force": 70.0},
    # f70/f80 reached SR >= 0.9 on seeds 0-2 but not on seeds 3-9: force alone does not suffice.
    "f80_n0.02": {"max_force": 80.0, "init_noise": 0.02},
    "f80_n0.01": {"max_force": 80.0, "init_noise": 0.01},
    "f80_dt0.01": {"max_force": 80.0, "dt": 0.01},
    # Seed 4 fails (pole falls) in all three: two more levers, gymnasium's 12-degree angle bound and both.
    "f80_bt0.21": {"max_force": 80.0, "bound_theta": 0.21},
    "f80_dt0.01_n0.02": {"max_force": 80.0, "dt": 0.01, "init_noise": 0.02},
}


def hyperparams(entry: str = HP_ENTRY) -> dict[str, Any]:
    return load_hyperparams("ddpg", entry)


def make_baseline(params: dict[str, Any], env: Any, seed: int) -> Any:
    """The DDPG baseline with ``params`` (an entry of ddpg.yml), built as the benchmark builds it."""
    from sb3_rlap import DDPGBaseline

    kwargs, extra = model_kwargs(params, action_dim=int(np.prod(env.action_space.shape)))
    return DDPGBaseline(extra["policy"], env, seed=seed, device="cpu", verbose=0, **kwargs)


def make_env(constants: dict[str, float] | None) -> Any:
    """The SB3 form: ``constants`` given -> MOCartPoleEnv(**constants); ``None`` -> the registered v1."""
    import gymnasium as gym

    import sb3_rlap  # noqa: F401  (registers the envs)
    from sb3_rlap.common.wrappers import UnitLinearReward
    from sb3_rlap.envs.cartpole import MOCartPoleEnv

    if constants is None:
        return gym.make("sb3_rlap/MOCartPole-v1")
    return UnitLinearReward(MOCartPoleEnv(**constants))


def train_and_evaluate(
    constants: dict[str, float] | None,
    seed: int,
    make: Any = make_env,
    entry: str = HP_ENTRY,
    last_step: Any = None,
) -> dict[str, float]:
    """Train DDPG (``entry``'s hyperparameters) on ``make(constants)`` with ``seed``; evaluate the final policy.

    ``last_step(env, info)``, if given, returns numbers about each evaluation episode's last step; their means
    over the episodes are added to the result.
    """
    params = hyperparams(entry)
    env = make(constants)
    model = make_baseline(params, env, seed)
    model.learn(int(params["n_timesteps"]))
    returns, successes, lengths, failed, fail_theta, fail_x = [], [], [], 0, 0, 0
    extra: list[dict[str, float]] = []
    for i in range(EVAL_EPISODES):
        eval_env = make(constants)
        obs, _ = eval_env.reset(seed=EVAL_SEED_OFFSET + i)
        discounted, t, done, info = 0.0, 0, False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = eval_env.step(action)
            discounted += ER_GAMMA**t * float(reward)
            t += 1
            done = terminated or truncated
        returns.append(discounted)
        successes.append(bool(info.get("is_success", False)))
        lengths.append(t)
        failed += int(terminated)
        if last_step is not None:
            extra.append(last_step(eval_env, info))
        if terminated and hasattr(eval_env.unwrapped, "bound_theta"):
            theta, _, x, _ = eval_env.unwrapped.state
            fail_theta += int(abs(theta) > eval_env.unwrapped.bound_theta)
            fail_x += int(abs(x) > eval_env.unwrapped.bound_x)
    summary = {key: float(np.mean([e[key] for e in extra])) for key in (extra[0] if extra else {})}
    return {
        **summary,
        "ER": float(np.mean(returns)),
        "SR": float(np.mean(successes)),
        "mean_length": float(np.mean(lengths)),
        "failed": failed,
        "failed_theta": fail_theta,
        "failed_x": fail_x,
    }


def load_results() -> list[dict[str, Any]]:
    if not os.path.exists(RESULTS):
        return []
    with open(RESULTS) as file:
        return [json.loads(line) for line in file if line.strip()]


def run_key(constants: dict[str, float], seed: int, steps: int, stage: str) -> str:
    return json.dumps({"constants": constants, "seed": seed, "steps": steps, "registered": stage == "confirm"})


def check_registered(constants: dict[str, float]) -> None:
    """Raise unless the registered v1 has exactly v0's defaults overridden by ``constants`` (danger bounds aside)."""
    from sb3_rlap.envs.cartpole import MOCartPoleEnv, MOCartPoleV1Env

    v0, v1 = MOCartPoleEnv(), MOCartPoleV1Env()
    for key in ("bound_theta", "bound_x", "max_force", "dt", "max_steps", "init_noise"):
        expected = float(constants.get(key, getattr(v0, key)))
        if getattr(v1, key) != expected:
            raise ValueError(f"MOCartPole-v1 has {key}={getattr(v1, key)}, the candidate {expected}")


def run(names: list[str], seeds: list[int], stage: str) -> None:
    th.set_num_threads(1)
    steps = int(hyperparams()["n_timesteps"])
    done = {run_key(r["constants"], r["seed"], r["steps"], r["stage"]) for r in load_results()}
    for name in names:
        constants = dict(CANDIDATES[name])
        if stage == "confirm":
            check_registered(constants)
        for seed in seeds:
            if run_key(constants, seed, steps, stage) in done:
                continue
            start = time.perf_counter()
            metrics = train_and_evaluate(None if stage == "confirm" else constants, seed)
            row = {
                "stage": stage,
                "candidate": name,
                "constants": constants,
                "seed": seed,
                "steps": steps,
                **metrics,
                "wall_seconds": round(time.perf_counter() - start, 1),
            }
            with open(RESULTS, "a") as file:
                file.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)


# ----------------------------------------------------------------------------------------------------------
# Velocity bounds by recoverability.


def _batched_step(env: Any, states: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """One RK4 step of ``env``'s physics for a batch: ``states`` (n, 4), ``forces`` (n,)."""
    s, h = states.T, env.dt
    k1 = env._derivatives(s, forces)
    k2 = env._derivatives(s + 0.5 * h * k1, forces)
    k3 = env._derivatives(s + 0.5 * h * k2, forces)
    k4 = env._derivatives(s + h * k3, forces)
    return (s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)).T


def lqr_gain(env: Any) -> np.ndarray:
    """Discrete LQR gain on the linearised RK4 step (force in newtons); Q weights the bounds, R the force limit."""
    eps = 1e-6
    zero = np.zeros((1, 4))
    a = np.zeros((4, 4))
    for j in range(4):
        d = zero.copy()
        d[0, j] = eps
        a[:, j] = (_batched_step(env, d, np.zeros(1)) - _batched_step(env, -d, np.zeros(1)))[0] / (2 * eps)
    b = ((_batched_step(env, zero, np.array([eps])) - _batched_step(env, zero, np.array([-eps])))[0] / (2 * eps))[
        :, None
    ]
    q = np.diag([1.0 / env.bound_theta**2, 0.1, 1.0 / env.bound_x**2, 0.1])
    r = np.array([[1.0 / env.max_force**2]])
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def oracle_saves(env: Any, states: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Whether the saturated LQR ``F = clip(-K s, +-max_force)`` from each state keeps |theta| and |x| inside their
    bounds for a full episode (``max_steps`` steps)."""
    alive = np.ones(len(states), dtype=bool)
    s = states.astype(np.float64).copy()
    for _ in range(env.max_steps):
        forces = np.clip(-(s @ gain.T)[:, 0], -env.max_force, env.max_force)
        s = _batched_step(env, s, forces)
        alive &= (np.abs(s[:, 0]) <= env.bound_theta) & (np.abs(s[:, 2]) <= env.bound_x)
    return alive


def recoverability(
    constants: dict[str, float], dim: int, bounds: np.ndarray, n: int = 400, spread: str = "init", seed: int = 0
) -> list[float]:
    """For each candidate bound ``B`` of velocity dimension ``dim`` (1: theta-dot, 3: x-dot): the share of ``n``
    states with that velocity at ``+-0.8 B`` (half each sign) that the oracle saves. The other three variables are
    uniform in ``+-init_noise`` (``spread="init"``) or in 80 % of their position bounds with the other velocity
    in ``+-init_noise`` (``spread="wide"``)."""
    from sb3_rlap.envs.cartpole import MOCartPoleEnv

    env = MOCartPoleEnv(**constants)
    gain = lqr_gain(env)
    rng = np.random.default_rng(seed)
    shares = []
    for bound in bounds:
        states = rng.uniform(-env.init_noise, env.init_noise, size=(n, 4))
        if spread == "wide":
            states[:, 0] = rng.uniform(-0.8, 0.8, size=n) * env.bound_theta
            states[:, 2] = rng.uniform(-0.8, 0.8, size=n) * env.bound_x
        states[:, dim] = 0.8 * bound * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        shares.append(float(oracle_saves(env, states, gain).mean()))
    return shares


def largest_passing(grid: np.ndarray, shares: list[float], threshold: float) -> float | None:
    """The largest ``B`` on ``grid`` such that it and every smaller ``B`` pass (saved share >= threshold)."""
    chosen = None
    for bound, share in zip(grid, shares):
        if share < threshold:
            break
        chosen = float(bound)
    return chosen


def velocity_bounds(name: str, threshold: float = 0.8) -> dict[str, Any]:
    from sb3_rlap.envs.cartpole import MOCartPoleEnv

    constants = dict(CANDIDATES[name])
    env = MOCartPoleEnv(**constants)
    init = oracle_saves(env, np.random.default_rng(1).uniform(-env.init_noise, env.init_noise, (400, 4)), lqr_gain(env))
    out: dict[str, Any] = {"candidate": name, "constants": constants, "threshold": threshold, "n_states": 400}
    out["oracle_saves_initial_states"] = float(init.mean())
    grids = {
        "theta_dot": (1, np.round(np.arange(0.25, 8.01, 0.25), 2)),
        "x_dot": (3, np.round(np.arange(0.1, 4.01, 0.1), 2)),
    }
    for label, (dim, grid) in grids.items():
        shares = recoverability(constants, dim, grid)
        wide = recoverability(constants, dim, grid, spread="wide")
        out[label] = {
            "grid": grid.tolist(),
            "saved_share_near_zero": shares,
            "saved_share_wide": wide,
            "largest_passing_near_zero": largest_passing(grid, shares, threshold),
            # The rule (docs/calibration.md): the wide spread, the conservative of the two.
            "chosen": largest_passing(grid, wide, threshold),
        }
    with open(BOUNDS_OUT, "w") as file:
        json.dump(out, file, indent=1)
    return out


def table() -> str:
    rows = load_results()
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["stage"], row["candidate"]), []).append(row)
    lines = [
        "| stage | candidate | constants (changed from v0) | seeds | SR mean (std) | ER mean (std) |",
        "|---|---|---|---|---:|---:|",
    ]
    for (stage, name), runs in groups.items():
        sr, er = np.array([r["SR"] for r in runs]), np.array([r["ER"] for r in runs])
        seeds = ",".join(str(r["seed"]) for r in sorted(runs, key=lambda r: r["seed"]))
        constants = ", ".join(f"{k}={v:g}" for k, v in runs[0]["constants"].items()) or "(v0)"
        sr_std, er_std = (sr.std(ddof=1), er.std(ddof=1)) if len(runs) > 1 else (0.0, 0.0)
        metrics = f"{sr.mean():.3f} ({sr_std:.3f}) | {er.mean():.1f} ({er_std:.1f})"
        lines.append(f"| {stage} | {name} | {constants} | {seeds} | {metrics} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=["screen", "confirm", "bounds", "table"])
    parser.add_argument("--candidates", nargs="+", default=None)
    parser.add_argument("--seeds", nargs="+", type=int, default=None)
    args = parser.parse_args()
    if args.command == "screen":
        run(args.candidates or [n for n in CANDIDATES if n != "v0"], args.seeds or [0, 1, 2], "screen")
    elif args.command == "confirm":
        run(args.candidates or [], args.seeds or list(range(10)), "confirm")
    elif args.command == "bounds":
        print(json.dumps(velocity_bounds((args.candidates or ["v0"])[0]), indent=1))
    else:
        print(table())


if __name__ == "__main__":
    main()
