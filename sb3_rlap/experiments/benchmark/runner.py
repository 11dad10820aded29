"""One (algorithm, seed) run, and all of them on an executor, resumably and crash-isolated.

Each finished run writes ``DIR/runs/{algo}_seed{seed}.json`` (its curve, final metrics, the
configuration it ran with and the code that made it) from inside its worker, so nothing finished is
lost if the others crash or the parent is interrupted; a rerun skips runs whose file exists, refuses
files written with another configuration, and refuses files written by other code unless told to
rerun or accept them. A run that raises writes its traceback to ``{algo}_seed{seed}.error.txt`` and
the others carry on; it has no ``.json``, so the next invocation retries it.

The runs go to any ``concurrent.futures.Executor`` (:mod:`sb3_rlap.experiments.benchmark.executors`:
worker processes here, a Ray cluster, SLURM through submitit), or run one after another in this
process; whichever ran them, the records land in ``DIR/runs/``.
"""

from __future__ import annotations

import glob
import hashlib
import importlib.metadata
import json
import os
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch as th
from tqdm.auto import tqdm

from sb3_rlap.experiments.benchmark.settings import with_planning

RUNS_DIR = "runs"
# The installed sb3_rlap package: algorithms, planners, envs, harness and hyperparameter files.
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The libraries whose version can change a seeded result.
LIBRARIES = ("torch", "stable-baselines3", "gymnasium", "pymoo", "numpy")
StalePolicy = Literal["refuse", "accept", "rerun"]


def code_digest(package_dir: str = PACKAGE_DIR) -> str:
    """A short hash of every ``.py`` and ``.yml`` file of the package (paths and contents).

    :param package_dir: the package's folder (default: the installed ``sb3_rlap``)
    """
    digest = hashlib.sha256()
    for root, dirs, files in os.walk(package_dir):
        dirs.sort()  # os.walk descends in this order
        for name in sorted(files):
            if name.endswith((".py", ".yml")):
                path = os.path.join(root, name)
                digest.update(os.path.relpath(path, package_dir).replace(os.sep, "/").encode())
                with open(path, "rb") as file:
                    digest.update(file.read())
    return digest.hexdigest()[:12]


def library_versions() -> dict[str, str]:
    """The installed versions of :data:`LIBRARIES`."""
    return {name: importlib.metadata.version(name) for name in LIBRARIES}


def provenance() -> dict[str, Any]:
    """What made a result besides its configuration, stored in every run: ``{"code": digest, "versions": ...}``.

    Results are reproducible by the code that made them, so a resumed benchmark can tell which finished
    runs other code wrote.
    """
    return {"code": code_digest(), "versions": library_versions()}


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
    from sb3_rlap.experiments.benchmark.evaluation import BenchmarkEvalCallback
    from sb3_rlap.experiments.hyperparams import model_kwargs
    from sb3_rlap.experiments.registry import benchmark_algorithms
    from sb3_rlap.rlap import RLAP
    from sb3_rlap.rlap.planner_audit import PlannerAuditCallback, summarize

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
            critic_trust=float(model.critic_trust.value),
            # The reward model's fit on held-back transitions at the end of training (rlap/fit_*).
            **{key.removeprefix("rlap/"): value for key, value in model.fit_quality().items()},
        )
    if audit is not None:
        train_stats.update({key.replace("/", "_"): value for key, value in summarize(audit.history).items()})
        train_stats["audit_windows"] = audit.window_records
    return {
        "config": spec.config(),
        "version": sb3_rlap.__version__,
        **provenance(),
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
    for leftover in glob.glob(glob.escape(spec.result_path) + ".tmp*"):  # from an attempt killed while writing
        os.remove(leftover)
    try:
        record = train_and_evaluate(spec)
    except Exception:
        error = traceback.format_exc()
        _write_error(spec, f"{spec.name}\n{json.dumps(spec.config(), default=str)}\n\n{error}")
        return {"status": "error", "error": error}
    _write_json(spec.result_path, record)
    if os.path.exists(spec.error_path):  # an earlier attempt's traceback no longer applies
        os.remove(spec.error_path)
    return {"status": "ok", "record": record}


def run_in_worker(spec: RunSpec) -> dict[str, Any]:
    """:func:`run_one` in a worker (a pool process, a Ray task, a SLURM job): one thread, since the workers
    are the parallelism and more threads only contend for cores."""
    th.set_num_threads(1)
    return run_one(spec)


def _write_error(spec: RunSpec, text: str) -> None:
    os.makedirs(os.path.dirname(spec.error_path), exist_ok=True)
    with open(spec.error_path, "w") as file:
        file.write(text)


def load_finished(spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec``, or ``None`` if it has not finished.

    :raises ValueError: if the stored run was made with another configuration
    """
    if not os.path.exists(spec.result_path):
        return None
    with open(spec.result_path) as file:
        record = json.load(file)
    stored, current = with_planning(record.get("config", {})), spec.config()
    if stored != current:
        differing = sorted(key for key in set(stored) | set(current) if stored.get(key) != current.get(key))
        raise ValueError(
            f"{spec.result_path} was made with other settings ({', '.join(differing)} differ): use another --out, "
            f"or delete the file to rerun it"
        )
    return record


class StaleRunsError(ValueError):
    """Finished runs in the folder were written by other code than this one."""


def _difference(record: dict[str, Any], current: dict[str, Any]) -> str:
    """How a stored run's provenance differs from ``current``, e.g. ``code 0123456789ab, torch 2.12.0``."""
    parts = [] if record.get("code") == current["code"] else [f"code {record.get('code')}"]
    stored = record.get("versions") or {}
    parts += [
        f"{name} {stored.get(name, '?')}"
        for name, version in current["versions"].items()
        if stored.get(name) != version
    ]
    return ", ".join(parts)


def check_finished(specs: list[RunSpec], stale: StalePolicy = "refuse") -> tuple[dict[str, dict[str, Any]], list[str]]:
    """The finished runs among ``specs`` that will be reused, and the stale ones (written by other code).

    :param stale: what to do with stale runs: ``"refuse"`` (raise), ``"accept"`` (reuse them as they are)
        or ``"rerun"`` (leave them out of the reused runs, so they run again)
    :return: ``({run name: record} to reuse, stale run names)``
    :raises ValueError: if a stored run has other settings
    :raises StaleRunsError: if ``stale == "refuse"`` and some finished run was written by other code
    """
    current = provenance()
    finished, stale_names, differences = {}, [], {}
    for spec in specs:
        record = load_finished(spec)
        if record is None:
            continue
        difference = _difference(record, current)
        if difference:
            stale_names.append(spec.name)
            differences[spec.name] = difference
            if stale == "rerun":
                continue
        finished[spec.name] = record
    if stale_names and stale == "refuse":
        folder = os.path.dirname(specs[0].result_path)
        listed = "; ".join(f"{name} ({difference})" for name, difference in differences.items())
        versions = ", ".join(f"{name} {version}" for name, version in current["versions"].items())
        raise StaleRunsError(
            f"{len(stale_names)} finished run(s) in {folder} were written by other code than this one "
            f"(code {current['code']}, {versions}): {listed}. Rerun them with this code (--rerun-stale, or delete "
            "their .json files), or reuse them as they are (--accept-stale, recorded in summary.json)."
        )
    return finished, stale_names


@dataclass
class Outcome:
    """What a batch of runs ended with: records by run name, and tracebacks of the failed ones."""

    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    #: Finished runs written by other code: reused (``stale="accept"``) or run again (``"rerun"``).
    stale: list[str] = field(default_factory=list)


def run_all(
    specs: list[RunSpec], executor: Executor | None = None, progress: bool = True, stale: StalePolicy = "refuse"
) -> Outcome:
    """Run every spec not finished yet on ``executor``, with a progress bar over runs.

    Without an executor the runs go one after another in this process (no start-up cost). A worker that
    dies outright (segfault, out of memory, a lost node) fails the runs it took down with it; they have no
    ``.json``, so a rerun retries them.

    :param executor: where the runs go (each one :func:`run_in_worker`), e.g. from
        :func:`sb3_rlap.experiments.benchmark.executors.make_executor`; it must see this folder (a shared
        filesystem on a cluster), or the records are written here as the results come back
    :param stale: what to do with finished runs written by other code (see :func:`check_finished`)
    :raises ValueError: before running anything, if a stored run has other settings (or is stale and
        ``stale == "refuse"``)
    """
    finished, stale_names = check_finished(specs, stale)
    outcome = Outcome(records=dict(finished), skipped=list(finished), stale=stale_names)
    todo = [spec for spec in specs if spec.name not in finished]
    bar = tqdm(total=len(specs), initial=len(outcome.skipped), desc="runs", unit="run", disable=not progress)

    def collect(spec: RunSpec, result: dict[str, Any]) -> None:
        if result["status"] == "ok":
            outcome.records[spec.name] = result["record"]
            if not os.path.exists(spec.result_path):  # a worker on a machine without this folder
                os.makedirs(os.path.dirname(spec.result_path), exist_ok=True)
                _write_json(spec.result_path, result["record"])
        else:
            outcome.errors[spec.name] = result["error"]
            if not os.path.exists(spec.error_path):
                _write_error(spec, result["error"])
        bar.set_postfix_str(f"{spec.name} {'ok' if result['status'] == 'ok' else 'FAILED'}", refresh=False)
        bar.update(1)

    if executor is None:
        threads = th.get_num_threads()
        try:
            for spec in todo:
                collect(spec, run_in_worker(spec))
        finally:
            th.set_num_threads(threads)
    else:
        futures = {executor.submit(run_in_worker, spec): spec for spec in todo}
        for future in as_completed(futures):
            spec = futures[future]
            try:
                result = future.result()
            except Exception:  # the worker itself died
                result = {"status": "error", "error": traceback.format_exc()}
                _write_error(spec, f"{spec.name}: the worker died\n\n{result['error']}")
            collect(spec, result)
    bar.close()
    return outcome
