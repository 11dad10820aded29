"""One (algorithm, seed) run, and all of them in worker processes, resumably and crash-isolated.

Each finished run writes ``DIR/runs/{algo}_seed{seed}.json`` (its curve, final metrics and the
configuration it ran with) from inside its worker, so nothing finished is lost if the others crash
or the parent is interrupted; a rerun skips runs whose file exists (and refuses files written with
another configuration). A run that raises writes its traceback to ``{algo}_seed{seed}.error.txt``
and the others carry on; it has no ``.json``, so the next invocation retries it.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import time
import traceback
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from tqdm.auto import tqdm

RUNS_DIR = "runs"
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def code_digest() -> str:
    """A short hash of the package's code and YAML, stored in every run: results are reproducible by the code
    that made them, so a resumed benchmark can say which finished runs another version of the code wrote."""
    digest = hashlib.sha256()
    for root, _, files in sorted(os.walk(PACKAGE_DIR)):
        for name in sorted(files):
            if name.endswith((".py", ".yml")):
                path = os.path.join(root, name)
                digest.update(os.path.relpath(path, PACKAGE_DIR).encode())
                with open(path, "rb") as file:
                    digest.update(file.read())
    return digest.hexdigest()[:12]


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs; picklable, so it crosses to a spawned worker.

    :param algo: algorithm name (a key of ``ALGO_ORDER``)
    :param seed: the training seed
    :param env_id: Gymnasium id of the env
    :param hyperparams: the rl-zoo3-style entry (after overrides), as in the YAML
    :param timesteps: training steps
    :param eval_freq: environment steps between evaluations
    :param eval_episodes: episodes (fixed start states) per evaluation
    :param eval_plan: also evaluate with planning at inference
    :param out_dir: the benchmark's output folder
    :param audit_freq: steps per window of the planner audit on RLAP runs (0: no audit)
    """

    algo: str
    seed: int
    env_id: str
    hyperparams: dict[str, Any] = field(hash=False)
    timesteps: int
    eval_freq: int
    eval_episodes: int
    eval_plan: bool
    out_dir: str
    audit_freq: int = 0

    @property
    def name(self) -> str:
        return f"{self.algo}_seed{self.seed}"

    @property
    def result_path(self) -> str:
        return os.path.join(self.out_dir, RUNS_DIR, f"{self.name}.json")

    @property
    def error_path(self) -> str:
        return os.path.join(self.out_dir, RUNS_DIR, f"{self.name}.error.txt")

    def config(self) -> dict[str, Any]:
        """What determines the run's result (compared on resume), JSON-normalised."""
        config = {
            "algo": self.algo,
            "seed": self.seed,
            "env_id": self.env_id,
            "hyperparams": self.hyperparams,
            "timesteps": self.timesteps,
            "eval_freq": self.eval_freq,
            "eval_episodes": self.eval_episodes,
            "eval_plan": self.eval_plan,
        }
        if self.audit_freq:  # absent when off, so records written before the audit existed still match
            config["audit_freq"] = self.audit_freq
        return json.loads(json.dumps(config, default=str))


def _write_json(path: str, data: dict[str, Any]) -> None:
    """Write atomically, so an interrupted write never looks like a finished run."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as file:
        json.dump(data, file, indent=1, default=str)
    os.replace(tmp, path)


def make_env_factory(env_id: str, env_wrapper: Callable[[gym.Env], gym.Env] | None) -> Callable[[], gym.Env]:
    """A factory for the env as the YAML describes it (Gymnasium id plus optional ``env_wrapper``)."""

    def make() -> gym.Env:
        import sb3_rlap  # noqa: F401  (registers the package's envs in a fresh worker)

        env = gym.make(env_id)
        return env_wrapper(env) if env_wrapper is not None else env

    return make


def train_and_evaluate(spec: RunSpec) -> dict[str, Any]:
    """Train ``spec.algo`` with ``spec.seed``, evaluating along the way; raises on failure.

    :return: the run record (``config``, ``curve``, ``final``, timings, ``train_stats``)
    """
    from stable_baselines3.common.callbacks import CallbackList

    import sb3_rlap
    from sb3_rlap.common.planner_audit import PlannerAuditCallback, summarize
    from sb3_rlap.experiments.benchmark.evaluation import BenchmarkEvalCallback
    from sb3_rlap.experiments.hyperparams import benchmark_algorithms, model_kwargs
    from sb3_rlap.rlap import RLAP

    start = time.perf_counter()
    make_env = make_env_factory(spec.env_id, None)
    probe = make_env()
    action_dim = int(np.prod(probe.action_space.shape or ()))
    probe.close()
    kwargs, extra = model_kwargs(spec.hyperparams, action_dim)
    make_env = make_env_factory(spec.env_id, extra.get("env_wrapper"))
    n_envs = int(extra.get("n_envs", 1))
    if n_envs == 1:
        env: Any = make_env()
    else:
        from stable_baselines3.common.env_util import make_vec_env

        env = make_vec_env(make_env, n_envs=n_envs, seed=spec.seed)
    # Small MLPs run faster on the CPU, and several workers should not share one GPU by accident.
    kwargs.setdefault("device", "cpu")
    kwargs["verbose"] = 0
    model = benchmark_algorithms()[spec.algo](extra.get("policy", "MlpPolicy"), env, seed=spec.seed, **kwargs)
    callback = BenchmarkEvalCallback(
        make_env, spec.eval_freq, spec.eval_episodes, spec.timesteps, eval_plan=spec.eval_plan
    )
    audit = PlannerAuditCallback(spec.audit_freq) if spec.audit_freq and isinstance(model, RLAP) else None
    model.learn(spec.timesteps, callback=callback if audit is None else CallbackList([callback, audit]))
    env.close()
    wall = time.perf_counter() - start
    train_stats: dict[str, Any] = {
        "num_timesteps": int(model.num_timesteps),
        "episodes": int(model._episode_num),
        # SB3's Monitor record of the last (up to) 100 training episodes, exploration and planning included.
        "last_episodes_mean_length": float(np.mean([info["l"] for info in model.ep_info_buffer or [{"l": np.nan}]])),
        **callback.training_safety(),
    }
    if isinstance(model, RLAP):
        train_stats.update(
            planned_steps=int(model.total_planned_steps),
            planned_fraction=model.total_planned_steps / max(model.num_timesteps, 1),
            final_msd_coef=float(model.current_msd_coef),
            planner_fallbacks=int(model.planner_fallbacks),
            reward_targets=model.reward_targets,
            # The reward model's fit on held-back transitions at the end of training (rlap/fit_*).
            **{key.removeprefix("rlap/"): value for key, value in model.fit_quality().items()},
        )
    if audit is not None:
        train_stats.update({key.replace("/", "_"): value for key, value in summarize(audit.history).items()})
    return {
        "config": spec.config(),
        "version": sb3_rlap.__version__,
        "code": code_digest(),
        "curve": callback.curve,
        "final": dict(callback.curve[-1]),
        "wall_seconds": wall,
        "eval_seconds": callback.eval_seconds,
        "train_seconds": wall - callback.eval_seconds,
        "train_stats": train_stats,
    }


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Run ``spec`` and record the outcome on disk; never raises for a failing run.

    :return: ``{"status": "ok", "record": ...}`` or ``{"status": "error", "error": traceback}``
    """
    os.makedirs(os.path.dirname(spec.result_path), exist_ok=True)
    try:
        record = train_and_evaluate(spec)
    except Exception:
        error = traceback.format_exc()
        with open(spec.error_path, "w") as file:
            file.write(f"{spec.name}\n{json.dumps(spec.config(), default=str)}\n\n{error}")
        return {"status": "error", "error": error}
    _write_json(spec.result_path, record)
    if os.path.exists(spec.error_path):  # an earlier attempt's traceback no longer applies
        os.remove(spec.error_path)
    return {"status": "ok", "record": record}


def _init_worker() -> None:
    # One thread per worker: the workers are the parallelism; more threads only contend for cores.
    th.set_num_threads(1)


def load_finished(spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec``, or ``None`` if it has not finished.

    :raises ValueError: if the stored run was made with another configuration
    """
    if not os.path.exists(spec.result_path):
        return None
    with open(spec.result_path) as file:
        record = json.load(file)
    stored, current = record.get("config", {}), spec.config()
    if stored != current:
        differing = sorted(key for key in set(stored) | set(current) if stored.get(key) != current.get(key))
        raise ValueError(
            f"{spec.result_path} was made with other settings ({', '.join(differing)} differ): use another --out, "
            f"or delete the file to rerun it"
        )
    return record


@dataclass
class Outcome:
    """What a batch of runs ended with: records by run name, and tracebacks of the failed ones."""

    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)


def run_all(specs: list[RunSpec], jobs: int, progress: bool = True) -> Outcome:
    """Run every spec not finished yet, ``jobs`` at a time, with a progress bar over runs.

    ``jobs == 1`` runs in this process (no spawn start-up); otherwise spawned worker processes.
    A worker that dies outright (segfault, out of memory) fails the runs it took down with it;
    they have no ``.json``, so a rerun retries them.

    :raises ValueError: before running anything, if a stored run has other settings
    """
    outcome = Outcome()
    todo, stale = [], []
    code = code_digest()
    for spec in specs:
        record = load_finished(spec)
        if record is None:
            todo.append(spec)
        else:
            outcome.records[spec.name] = record
            outcome.skipped.append(spec.name)
            if record.get("code") != code:
                stale.append(spec.name)
    if stale:
        warnings.warn(
            f"{len(stale)} finished run(s) in {os.path.dirname(specs[0].result_path)} were written by other sb3_rlap "
            f"code than this one (code {code}): {', '.join(stale)}. They are reused as they are; delete their .json "
            "files to rerun them with this code.",
            UserWarning,
            stacklevel=2,
        )
    bar = tqdm(total=len(specs), initial=len(outcome.skipped), desc="runs", unit="run", disable=not progress)

    def collect(spec: RunSpec, result: dict[str, Any]) -> None:
        if result["status"] == "ok":
            outcome.records[spec.name] = result["record"]
        else:
            outcome.errors[spec.name] = result["error"]
        bar.set_postfix_str(f"{spec.name} {'ok' if result['status'] == 'ok' else 'FAILED'}", refresh=False)
        bar.update(1)

    if jobs <= 1 or len(todo) <= 1:
        threads = th.get_num_threads()
        _init_worker()
        try:
            for spec in todo:
                collect(spec, run_one(spec))
        finally:
            th.set_num_threads(threads)
    else:
        context = multiprocessing.get_context("spawn")  # fork after torch has started threads can hang
        with ProcessPoolExecutor(min(jobs, len(todo)), mp_context=context, initializer=_init_worker) as pool:
            futures = {pool.submit(run_one, spec): spec for spec in todo}
            for future in as_completed(futures):
                spec = futures[future]
                try:
                    result = future.result()
                except Exception:  # the worker process itself died
                    result = {"status": "error", "error": traceback.format_exc()}
                    with open(spec.error_path, "w") as file:
                        file.write(f"{spec.name}: the worker process died\n\n{result['error']}")
                collect(spec, result)
    bar.close()
    return outcome
