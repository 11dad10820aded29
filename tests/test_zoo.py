"""rl-zoo3 integration: real ``sb3-rlap train/enjoy`` runs in subprocesses (tiny budgets), tuning on a
shared Optuna storage, TensorBoard scalars, and the hyperparameter files and samplers."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import optuna
import pytest
import yaml
from filelock import FileLock

from sb3_rlap import RLAP_MOP, DDPGBaseline
from sb3_rlap.experiments.benchmark.settings import accepted_keys
from sb3_rlap.experiments.hyperparams import HYPERPARAMS_DIR
from sb3_rlap.experiments.registry import REGISTRY, algorithms, benchmark_algorithms, sampler_of, zoo_algorithms
from sb3_rlap.experiments.samplers import convert_rlap_params
from sb3_rlap.experiments.zoo import (
    create_sqlite_study,
    default_config_file,
    prepare_study,
    register_with_rl_zoo3,
    with_default_config,
)
from sb3_rlap.rlap import RLAP

CARTPOLE = "sb3_rlap/MOCartPole-v0"
MO_CARTPOLE = "sb3_rlap/mo-cartpole-v0"
REPO_ROOT = Path(__file__).resolve().parent.parent
RUN_DIR = "sb3_rlap-MOCartPole-v0_1"  # rl-zoo3's folder for the first run (the env id with '/' replaced)
# Keys rl-zoo3 consumes itself before calling the constructor.
ZOO_KEYS = {
    "n_timesteps",
    "policy",
    "env_wrapper",
    "vec_env_wrapper",
    "noise_type",
    "noise_std",
    "n_envs",
    "normalize",
    "frame_stack",
    "env_kwargs",
    "monitor_kwargs",
    "callback",
}
# One pytest-xdist worker for the module (with --dist loadgroup): the trained models are shared fixtures.
pytestmark = pytest.mark.xdist_group("zoo")


def _command(module: str, args: list[str]) -> list[str]:
    return [sys.executable, "-m", module, *args]


def _run_all(commands: dict[str, tuple[list[str], Path]], timeout: float = 170) -> dict[str, str]:
    """Run ``{key: (command, cwd)}`` side by side (the start-up, mostly imports, overlaps); return stdouts.

    The working directory is not the repo: the package's files must be found anyway.
    """
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    started = {}
    try:
        for key, (command, cwd) in commands.items():
            # Output to files, not pipes: a chatty process cannot block on a full pipe while we wait on another.
            with open(cwd / f"{key}.out", "w") as out, open(cwd / f"{key}.err", "w") as err:
                started[key] = (command, cwd, subprocess.Popen(command, cwd=cwd, env=env, stdout=out, stderr=err))
        outputs = {}
        for key, (command, cwd, process) in started.items():
            returncode = process.wait(timeout=timeout)
            outputs[key] = (cwd / f"{key}.out").read_text()
            stderr = (cwd / f"{key}.err").read_text()
            assert returncode == 0, f"{' '.join(command)} failed:\n{outputs[key][-3000:]}\n{stderr[-3000:]}"
        return outputs
    finally:
        for _, _, process in started.values():
            if process.poll() is None:
                process.kill()
                process.wait()


def _run(module: str, args: list[str], cwd: Path) -> str:
    return _run_all({"run": (_command(module, args), cwd)})["run"]


ALGOS = tuple(zoo_algorithms())  # every algorithm the registry gives rl-zoo3
PAPER_ALGOS = ("rlap_mop", "rlap_sop", "ddpg")  # with the paper's two learning rates in their YAML


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, str]]:
    """Each algorithm trained once, side by side: ``{algo: (folder, stdout)}``.

    Under pytest-xdist the runs are shared by the workers (a folder of this session, under a file
    lock), so ``-n 2`` does not train twice. The RLAP-MOP run also logs to TensorBoard and evaluates.
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = tmp_path_factory.getbasetemp().parent / "zoo_trained"  # this session's, shared by its workers
        root.mkdir(exist_ok=True)
    else:
        root = tmp_path_factory.mktemp("zoo_trained")
    with FileLock(str(root / "lock")):
        done = root / "stdouts.json"
        if not done.exists():
            commands = {}
            for algo in ALGOS:
                folder = root / algo
                folder.mkdir()
                extra = ["--eval-freq", "-1"]
                if algo == "rlap_mop":
                    extra = ["-tb", str(folder / "tb"), "--eval-freq", "250", "--eval-episodes", "2"]
                args = ["--algo", algo, "--env", CARTPOLE, "-n", "500", "-f", str(folder / "logs"), "--seed", "0"]
                commands[algo] = (_command("sb3_rlap.experiments.train", [*args, "--num-threads", "1", *extra]), folder)
            done.write_text(json.dumps(_run_all(commands)))
        stdouts = json.loads(done.read_text())
    return {algo: (root / algo, stdouts[algo]) for algo in ALGOS}


# ------------------------------------------------------------------------------ train, enjoy, load
@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGOS)
def test_train_saves_a_model_the_algorithm_loads(trained: dict, algo: str) -> None:
    folder, stdout = trained[algo]
    # No --conf-file: our package's file, found from another working directory.
    assert f"Loading hyperparameters from: {os.path.join(HYPERPARAMS_DIR, algo + '.yml')}" in stdout
    path = folder / "logs" / algo / RUN_DIR / "sb3_rlap-MOCartPole-v0.zip"
    cls = algorithms()[algo]
    model = cls.load(path, device="cpu")
    assert type(model) is cls
    assert model.num_timesteps == 500
    if algo in PAPER_ALGOS:
        assert model.actor_learning_rate == pytest.approx(2.5e-5)  # the paper's two learning rates reached it
    assert isinstance(model, RLAP) == (algo != "ddpg")


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGOS)
def test_enjoy_runs_the_trained_model(trained: dict, algo: str) -> None:
    folder, _ = trained[algo]
    args = ["--algo", algo, "--env", CARTPOLE, "-f", str(folder / "logs"), "--no-render", "-n", "100"]
    args += ["--num-threads", "1"]
    if algo == "rlap_mop":  # once through `python -m sb3_rlap.experiments.enjoy` in its own process
        stdout = _run("sb3_rlap.experiments.enjoy", args, folder)
    else:  # the same rl-zoo3 enjoy in this process: a process start costs more than the run
        from sb3_rlap.experiments.enjoy import main

        with contextlib.redirect_stdout(io.StringIO()) as buffer:
            assert main(args) == 0
        stdout = buffer.getvalue()
    assert f"{RUN_DIR}/sb3_rlap-MOCartPole-v0.zip" in stdout  # rl-zoo3's "Loading <model>", then 100 steps


@pytest.mark.slow
def test_enjoy_with_planning_runs_in_process(trained: dict) -> None:
    import rl_zoo3

    from sb3_rlap.experiments.cli import main

    folder, _ = trained["rlap_mop"]
    original = RLAP.predict
    args = ["--algo", "rlap_mop", "--env", CARTPOLE, "-f", str(folder / "logs"), "--no-render", "-n", "100"]
    assert main(["enjoy", "--plan", *args, "--verbose", "0"]) == 0
    assert RLAP.predict is original and rl_zoo3.ALGOS["rlap_mop"] is RLAP_MOP  # nothing left patched
    assert main(["enjoy", "--plan", *args[:1], "ddpg", *args[2:]]) == 2  # --plan needs a planner


def test_planning_class_plans_only_its_models() -> None:
    from sb3_rlap.experiments.cli import planning_class

    kwargs = dict(
        planner_kwargs=dict(population_size=8, n_generations=2),
        buffer_size=100,
        policy_kwargs=dict(net_arch=[8]),
        seed=0,
    )
    planning, plain = (
        planning_class(RLAP_MOP)("MlpPolicy", CARTPOLE, **kwargs),
        RLAP_MOP("MlpPolicy", CARTPOLE, **kwargs),
    )
    assert isinstance(planning, RLAP_MOP) and planning_class(RLAP_MOP) is type(planning)  # one class per algorithm
    calls = []
    for model in (planning, plain):
        plan = model.planner.plan
        model.planner.plan = lambda *args, plan=plan, **kwargs: calls.append(1) or plan(*args, **kwargs)  # a spy
    danger = np.array([[0.29, 0.0, 0.0, 0.0]], dtype=np.float32)  # |theta| > 0.8 * 0.3
    plain.predict(danger, deterministic=True)
    assert calls == []
    planning.predict(danger, deterministic=True)
    assert calls == [1]
    planning.predict(danger, deterministic=True, plan=False)
    assert calls == [1]


# ------------------------------------------------------------------------------------- TensorBoard
@pytest.mark.slow
def test_tensorboard_has_rlap_and_eval_scalars(trained: dict) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    folder, _ = trained["rlap_mop"]
    event_files = sorted((folder / "tb").rglob("events.out.tfevents.*"))
    assert event_files, f"no event file under {folder / 'tb'}"
    accumulator = EventAccumulator(str(event_files[0].parent))
    accumulator.Reload()
    tags = set(accumulator.Tags()["scalars"])
    assert {"rlap/planned_fraction", "rlap/planner_ms", "rlap/msd_coef"} <= tags, tags
    assert {"train/critic_loss", "rollout/ep_rew_mean"} <= tags, tags  # SB3's, beside ours
    assert {"eval/mean_reward", "eval/success_rate"} <= tags, tags  # EvalCallback reads info["is_success"]


# ---------------------------------------------------------------------------------- Optuna tuning
@pytest.mark.slow
def test_two_workers_share_one_study(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 's.db'}"
    base = ["--algo", "rlap_mop", "--env", CARTPOLE, "-optimize", "--n-trials", "2", "--n-timesteps", "300"]
    base += ["--storage", storage, "--study-name", "S", "-f", str(tmp_path / "logs"), "--no-optim-plots"]
    base += ["--num-threads", "1", "--pruner", "none", "--eval-episodes", "2"]
    base += ["-params", "learning_starts:250"]  # not tuned: fewer learning steps per trial keep the test short
    complete = optuna.trial.TrialState.COMPLETE
    # Different seeds: workers with the same sampler seed would propose the same parameters.
    _run("sb3_rlap.experiments.train", [*base, "--seed", "0"], tmp_path)
    study = optuna.load_study(study_name="S", storage=storage)
    assert len(study.get_trials(states=(complete,))) == 2
    _run("sb3_rlap.experiments.train", [*base, "--seed", "1"], tmp_path)
    study = optuna.load_study(study_name="S", storage=storage)
    assert optuna.get_all_study_names(storage) == ["S"]
    assert len(study.get_trials(states=(complete,))) >= 4
    assert {"population_size", "n_generations", "n_candidates", "actor_learning_rate"} <= set(study.best_params)


def _create_when_all_are_ready(storage: str, barrier: Any, failures: Any) -> None:
    """A worker's start: wait for the others, then create the study, as ``sb3-rlap train -optimize`` does."""
    barrier.wait()
    try:
        create_sqlite_study(storage, "S")
    except Exception as error:
        failures.put(f"{type(error).__name__}: {error}")
        sys.exit(1)


def test_workers_started_at_once_on_a_fresh_sqlite_file_all_create_the_study(tmp_path: Path) -> None:
    # Without the retry, 9 of 10 such starts lost a worker ("table studies already exists", or a duplicate
    # alembic_version row) on the machine this was written on.
    import multiprocessing

    context = multiprocessing.get_context("fork")  # no re-import: the four reach the barrier within a second
    for repetition in range(10):
        storage = f"sqlite:///{tmp_path / f's{repetition}.db'}"
        barrier, failures = context.Barrier(4), context.Queue()
        workers = [
            context.Process(target=_create_when_all_are_ready, args=(storage, barrier, failures)) for _ in "abcd"
        ]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join(timeout=120)
        exit_codes = [worker.exitcode for worker in workers]
        assert exit_codes == [0] * 4, f"start {repetition}: {exit_codes}, {failures.get(timeout=10)}"
        assert optuna.get_all_study_names(storage) == ["S"]
        assert optuna.load_study(study_name="S", storage=storage).direction == optuna.study.StudyDirection.MAXIMIZE


def test_the_study_is_created_only_for_a_tuning_run_on_sqlite(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 's.db'}"
    prepare_study(["--algo", "rlap_mop", "--storage", storage, "--study-name", "S"])  # no -optimize: no study
    assert not (tmp_path / "s.db").exists()
    prepare_study(["-optimize", "--storage", f"{tmp_path / 'j.log'}", "--study-name", "S"])  # journal: rl-zoo3's
    assert not (tmp_path / "j.log").exists()
    prepare_study(["--optimize-hyperparameters", "--storage", storage, "--study-name", "S"])
    assert optuna.get_all_study_names(storage) == ["S"]
    prepare_study(["-optimize", "--storage", storage, "--study-name", "S"])  # a second worker loads it
    assert optuna.get_all_study_names(storage) == ["S"]


@pytest.mark.slow
def test_four_tuning_workers_started_together_all_run_their_trials(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 's.db'}"
    base = ["--algo", "rlap_mop", "--env", CARTPOLE, "-optimize", "--n-trials", "1", "--n-timesteps", "100"]
    base += ["--storage", storage, "--study-name", "S", "-f", str(tmp_path / "logs"), "--no-optim-plots"]
    base += ["--num-threads", "1", "--pruner", "none", "--eval-episodes", "1", "-params", "learning_starts:200"]
    commands = {}
    for seed in range(4):
        folder = tmp_path / str(seed)
        folder.mkdir()
        commands[f"worker{seed}"] = (_command("sb3_rlap.experiments.train", [*base, "--seed", str(seed)]), folder)
    _run_all(commands)  # every worker exits 0
    study = optuna.load_study(study_name="S", storage=storage)
    assert optuna.get_all_study_names(storage) == ["S"]
    assert len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))) == 4


@pytest.mark.parametrize("algo", ALGOS)
def test_samplers_give_arguments_the_algorithm_accepts(algo: str) -> None:
    cls = algorithms()[algo]
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(3):
        trial = study.ask()
        sampled = sampler_of(REGISTRY[algo])(trial, 1, 1, {"using_her_replay_buffer": False, "her_kwargs": {}})
        # The converter (used by --trial-id) maps the raw trial.params to the same arguments.
        converted = convert_rlap_params(trial.params)
        assert {k: v for k, v in converted.items() if k not in ("noise_type", "noise_std")} == {
            k: v for k, v in sampled.items() if k != "action_noise"
        }
        model = cls("MlpPolicy", CARTPOLE, buffer_size=100, device="cpu", **sampled)
        if algo.startswith("rlap_mop"):
            assert 1 <= model.planner.n_candidates <= model.planner.population_size
        if algo != "ddpg":
            assert model.planner.population_size == sampled["planner_kwargs"]["population_size"]
        assert model.actor_learning_rate == sampled["actor_learning_rate"]
        study.tell(trial, 0.0)


# ------------------------------------------------------------------------------------ registration
def test_registration_reaches_every_rl_zoo3_module() -> None:
    register_with_rl_zoo3()
    register_with_rl_zoo3()  # idempotent
    import rl_zoo3
    import rl_zoo3.exp_manager
    import rl_zoo3.hyperparams_opt
    import rl_zoo3.train

    for module in (rl_zoo3, rl_zoo3.train, rl_zoo3.exp_manager):
        assert module.ALGOS["ddpg"] is DDPGBaseline
        for name, entry in zoo_algorithms().items():
            assert module.ALGOS[name] is entry.cls
    for name, entry in zoo_algorithms().items():
        assert rl_zoo3.exp_manager.HYPERPARAMS_SAMPLER[name] is sampler_of(entry)
        assert rl_zoo3.exp_manager.HYPERPARAMS_CONVERTER[name] is convert_rlap_params
    assert CARTPOLE in gym.registry
    # rl-zoo3's own classes are left as they are: the hyperparameter files go in as arguments.
    assert rl_zoo3.exp_manager.ExperimentManager.__init__.__module__ == "rl_zoo3.exp_manager"


def test_default_config_files() -> None:
    assert default_config_file("rlap_mop", CARTPOLE) == os.path.join(HYPERPARAMS_DIR, "rlap_mop.yml")
    assert default_config_file("ddpg", CARTPOLE) == os.path.join(HYPERPARAMS_DIR, "ddpg.yml")
    assert default_config_file("td3", CARTPOLE) == os.path.join(HYPERPARAMS_DIR, "td3.yml")
    # Our ddpg.yml has no Pendulum entry, rl-zoo3's has: plain DDPG envs keep their tuned settings.
    pendulum = default_config_file("ddpg", "Pendulum-v1")
    assert pendulum is not None and "rl_zoo3" in pendulum
    # Unknown MO env: our file, whose 'default' entry applies.
    assert default_config_file("rlap_sop", "mo-hopper-v5") == os.path.join(HYPERPARAMS_DIR, "rlap_sop.yml")
    assert default_config_file("ppo", CARTPOLE) is None
    # sb3-rlap train passes the file as rl-zoo3's --conf-file, unless one is given.
    ours = os.path.join(HYPERPARAMS_DIR, "rlap_sop_td3.yml")
    assert with_default_config(["--algo", "rlap_sop_td3", "--env", CARTPOLE]) == [
        *["--algo", "rlap_sop_td3", "--env", CARTPOLE],
        *["--conf-file", ours],
    ]
    assert with_default_config(["--algo", "rlap_mop", "-conf", "mine.yml"]) == [
        "--algo",
        "rlap_mop",
        "-conf",
        "mine.yml",
    ]
    assert with_default_config(["--env", CARTPOLE]) == ["--env", CARTPOLE]  # rl-zoo3's default algo, ppo


def test_cli_dispatch(capsys: pytest.CaptureFixture) -> None:
    from sb3_rlap.experiments.cli import main

    assert main(["--help"]) == 0
    assert "train" in capsys.readouterr().out
    assert main(["no-such-command"]) == 2
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])  # rl-zoo3's own parser, with our algorithms among its choices
    assert exit_info.value.code == 0
    assert "rlap_mop" in capsys.readouterr().out


# ------------------------------------------------------------------------------ hyperparameter files
def _entries() -> list[tuple[str, str]]:
    pairs = []
    for algo in sorted(benchmark_algorithms()):
        with open(os.path.join(HYPERPARAMS_DIR, f"{algo}.yml")) as file:
            pairs += [(algo, name) for name in yaml.safe_load(file)]
    return pairs


def _makeable(env_id: str) -> bool:
    try:
        gym.make(env_id).close()
    except Exception:  # an env still being written (palpation) is checked by signature instead
        return False
    return True


@pytest.mark.parametrize(("algo", "entry"), _entries())
def test_every_key_of_every_entry_is_accepted(algo: str, entry: str, tmp_path: Path) -> None:
    from rl_zoo3.exp_manager import ExperimentManager

    register_with_rl_zoo3()
    with open(os.path.join(HYPERPARAMS_DIR, f"{algo}.yml")) as file:
        hyperparams: dict[str, Any] = yaml.safe_load(file)[entry]
    cls = benchmark_algorithms()[algo]
    env_id = MO_CARTPOLE if entry == "default" else entry  # 'default' is for MO-Gymnasium envs
    if not _makeable(env_id):
        unknown = set(hyperparams) - accepted_keys(algo)
        assert not unknown, f"{algo}.yml [{entry}]: {cls.__name__} takes no {sorted(unknown)}"
        return
    # Through rl-zoo3's own preprocessing (schedules, policy_kwargs strings, noise, wrappers).
    config = tmp_path / f"{algo}.yml"
    config.write_text(yaml.safe_dump({env_id: hyperparams}))
    manager = ExperimentManager(
        argparse.Namespace(),
        algo,
        env_id,
        str(tmp_path / "logs"),
        eval_freq=-1,
        seed=0,
        verbose=0,
        config=str(config),
        device="cpu",
    )
    result = manager.setup_experiment()
    assert result is not None
    model = result[0]
    assert type(model) is cls
    for key, value in hyperparams.items():
        if key in ZOO_KEYS or key == "learning_rate" or isinstance(value, str | bool) or not hasattr(model, key):
            continue
        assert getattr(model, key) == value, f"{algo}.yml [{entry}]: {key}"
    # One step through rl-zoo3's env stack (Monitor and env_wrapper included) with the reward vector RLAP reads.
    env = model.get_env()
    env.reset()
    _, _, _, infos = env.step(np.array([env.action_space.sample()]))
    if isinstance(model, RLAP):
        assert np.shape(infos[0].get("vector_reward")) == (model.reward_dim,), f"{algo}.yml [{entry}]: no vector"
    env.close()
