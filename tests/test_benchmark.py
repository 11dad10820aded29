"""The benchmark command: statistics (Welch, rliable), table marks, hyperparameter resolution, evaluation,
the code digest, resume, crash isolation and a tiny end-to-end run (kept cheap: a few hundred steps, a
tiny planner)."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats as scipy_stats

import sb3_rlap
from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.benchmark import main
from sb3_rlap.experiments.benchmark.evaluation import evaluate, max_discounted_return
from sb3_rlap.experiments.benchmark.report import build_summary, render_table
from sb3_rlap.experiments.benchmark.robust_stats import aggregate, benchmark_statistics, verdict
from sb3_rlap.experiments.benchmark.runner import PACKAGE_DIR, code_digest, library_versions
from sb3_rlap.experiments.benchmark.settings import parse_set, resolve_hyperparams
from sb3_rlap.experiments.benchmark.stats import cohens_d, compare, mark, mean_std, welch

ENV = "sb3_rlap/MOCartPole-v0"
CHEAP_PLANNER = ["--set", "planner_kwargs={n_generations: 3, population_size: 8}"]
REPS = 100  # bootstrap resamples: enough to test the statistics, cheap


# ------------------------------------------------------------------------------------------ statistics
def test_welch_matches_hand_computation_and_scipy() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 6.0, 8.0, 10.0]
    t, p = welch(a, b)
    # By hand: means 3 and 6, variances 2.5 and 10, Welch-Satterthwaite df = 2.5^2 / (0.5^2/4 + 2^2/4).
    se = math.sqrt(2.5 / 5 + 10 / 5)
    df = (2.5 / 5 + 10 / 5) ** 2 / ((2.5 / 5) ** 2 / 4 + (10 / 5) ** 2 / 4)
    assert t == pytest.approx(-3 / se)
    assert p == pytest.approx(2 * scipy_stats.t.sf(3 / se, df))
    assert p == pytest.approx(0.10753119493062728)  # scipy's Welch value; Student's t-test gives 0.0943
    assert mark(t, p) == "="


def test_marks_on_clear_cases() -> None:
    high, low = [10.0, 11.0, 12.0, 10.5, 11.5], [1.0, 2.0, 1.5, 0.5, 2.5]
    assert compare(high, low).mark == "+"  # the reference is significantly better
    assert compare(low, high).mark == "-"
    assert compare(high, [10.2, 11.8, 11.1, 10.9, 11.0]).mark == "="
    assert compare([1.0, 1.0, 1.0], [0.0, 0.0, 0.0]).mark == "+"  # no spread at all: scipy alone says NaN
    assert compare([0.0, 0.0], [0.0, 0.0]).p == 1.0
    assert compare([1.0], [0.0, 1.0]).mark == ""  # undefined with one run
    # Failures: lower is better, so fewer failures of the reference is a "+".
    assert compare(low, high, higher_is_better=False).mark == "+"


def test_cohens_d_is_the_difference_over_the_pooled_std() -> None:
    a, b = [1.0, 2.0, 3.0], [3.0, 4.0, 5.0]  # both sample stds 1
    assert cohens_d(a, b) == pytest.approx(-2.0)
    assert compare(b, a).d == pytest.approx(2.0)
    assert cohens_d([1.0, 1.0], [1.0, 1.0]) == 0.0 and math.isnan(cohens_d([1.0], [2.0, 3.0]))


def test_rliable_statistics_are_seeded_and_match_their_definitions() -> None:
    rng = np.random.default_rng(0)
    finals = {
        "ddpg": {"ER": list(rng.normal(40, 5, 12)), "SR": list(rng.uniform(0, 0.5, 12))},
        "rlap_mop": {"ER": list(rng.normal(100, 5, 10)), "SR": [*rng.uniform(0.5, 1, 9), None]},
    }
    result = benchmark_statistics(finals, {"ddpg": "rlap_mop"}, max_er=200.0, reps=REPS)
    assert result == benchmark_statistics(finals, {"ddpg": "rlap_mop"}, max_er=200.0, reps=REPS)  # seeded
    state = np.random.get_state()[1].copy()
    benchmark_statistics(finals, {"ddpg": "rlap_mop"}, max_er=200.0, reps=REPS)
    assert (np.random.get_state()[1] == state).all()  # NumPy's global generator is left as it was
    # The IQM is the 25 % trimmed mean; a run without SR drops out of the pair (9 runs for RLAP-MOP).
    er = result["iqm"]["ddpg"]["ER"]
    assert er["iqm"] == pytest.approx(scipy_stats.trim_mean(finals["ddpg"]["ER"], 0.25))
    assert er["ci"][0] < er["iqm"] < er["ci"][1]
    assert result["iqm"]["ddpg"]["ER_fraction"]["iqm"] == pytest.approx(er["iqm"] / 200)
    assert result["iqm"]["rlap_mop"]["ER"]["iqm"] == pytest.approx(
        scipy_stats.trim_mean(finals["rlap_mop"]["ER"][:9], 0.25)
    )
    # Separated samples: RLAP-MOP beats DDPG on every pair of seeds.
    improvement = result["probability_of_improvement"]["ddpg"]
    assert improvement["vs"] == "rlap_mop" and improvement["ER"]["p"] == 1.0 and improvement["ER"]["verdict"] == "+"
    profile = result["performance_profile"]
    assert profile["taus"][0] == 0.0 and profile["taus"][-1] == 1.0
    assert profile["profiles"]["ddpg"]["fraction"][0] == 1.0 and profile["profiles"]["ddpg"]["fraction"][-1] == 0.0
    assert (verdict([0.4, 0.6]), verdict([0.51, 0.7]), verdict([0.1, 0.49])) == ("=", "+", "-")


def test_rliable_aggregate_takes_benchmarks_with_different_seed_counts() -> None:
    rng = np.random.default_rng(1)
    settings = {
        "a": {"ddpg": rng.uniform(0.0, 0.2, 30), "rlap_mop": rng.uniform(0.3, 0.5, 30)},
        "b": {"ddpg": rng.uniform(0.0, 0.2, 10), "rlap_mop": rng.uniform(0.0, 0.2, 10), "td3": rng.uniform(size=10)},
    }
    result = aggregate(settings, {"ddpg": "rlap_mop", "td3": "rlap_mop_td3"}, reps=REPS)
    assert set(result["iqm"]) == {"ddpg", "rlap_mop"}  # td3 is not in every benchmark
    pooled = np.concatenate([settings["a"]["ddpg"], settings["b"]["ddpg"]])
    assert result["iqm"]["ddpg"]["iqm"] == pytest.approx(scipy_stats.trim_mean(pooled, 0.25))
    # The mean over benchmarks: 1 on "a", about one half on "b".
    improvement = result["probability_of_improvement"]["ddpg"]
    assert 0.6 < improvement["p"] < 0.9 and improvement["ci"][0] <= improvement["p"] <= improvement["ci"][1]


def test_mean_std_is_the_papers_sample_std() -> None:
    mean, std = mean_std([1.0, 1.0, 1.0, 1.0, 0.9])  # the paper's SR 0.98 (0.045)
    assert (mean, std) == (pytest.approx(0.98), pytest.approx(0.0447, abs=1e-4))
    mean, std = mean_std([2.0, math.nan])  # one run: no spread to report
    assert mean == 2.0 and math.isnan(std)


def _record(algo: str, seed: int, er: float, sr: float) -> dict:
    row = {"step": 100, "ER": er, "SR": sr, "return": er, "length": 50.0, "return_obj0": er / 2, "return_obj1": er / 2}
    return {
        "config": {"algo": algo, "seed": seed},
        "curve": [{**row, "step": 0, "ER": 0.0}, row],
        "final": row,
        "wall_seconds": 3.0,
        "train_seconds": 2.0,
        "eval_seconds": 1.0,
    }


def test_table_marks_against_rlap_mop() -> None:
    er = {
        "ddpg": [40.0, 42.0, 41.0, 43.0],
        "rlap_sop": [150.0, 152.0, 151.0, 151.0],
        "rlap_mop": [99.0, 101.0, 100.0, 100.0],
    }
    sr = {"ddpg": [0.5, 0.6, 0.4, 0.5], "rlap_sop": [0.5, 0.55, 0.45, 0.5], "rlap_mop": [0.5, 0.6, 0.5, 0.4]}
    records = {f"{a}_seed{s}": _record(a, s, er[a][s], sr[a][s]) for a in er for s in range(4)}
    settings = {"env_id": ENV, "timesteps": 100, "seeds": [0, 1, 2, 3], "eval_episodes": 20, "max_er": 200.0}
    summary = build_summary(
        records, ["ddpg", "rlap_sop", "rlap_mop"], [0, 1, 2, 3], {**settings, "bootstrap_reps": REPS}
    )
    assert summary["comparisons"]["ER"]["ddpg"]["mark"] == "+"
    assert summary["comparisons"]["ER"]["rlap_sop"]["mark"] == "-"
    assert summary["comparisons"]["SR"]["ddpg"]["mark"] == "="
    welch, robust = render_table(summary).split("## rliable")
    rows = {line.split("|")[1].strip(): line for line in welch.splitlines() if line.startswith("| ")}
    assert "41.5 (1.29) +" in rows["DDPG"] and "0.5 (0.0816) =" in rows["DDPG"]
    assert "151 (0.816) -" in rows["RLAP-SOP"]
    assert "100 (0.816) |" in rows["RLAP-MOP"] and "0.5 (0.00408)" in rows["RLAP-MOP"]  # ER / max, no mark
    # rliable's table: DDPG's four ERs all below RLAP-MOP's, RLAP-SOP's all above.
    robust = {line.split("|")[1].strip(): line for line in robust.splitlines() if line.startswith("| ")}
    assert "| 41.5 [" in robust["DDPG"] and "| 1 [1, 1] + |" in robust["DDPG"]
    assert "| 0 [0, 0] - |" in robust["RLAP-SOP"]


def test_table_has_palpation_v2s_second_success_rate() -> None:
    """An env whose info has ``is_success_held`` gets both SR columns, each tested; others get neither."""
    held = {"ddpg": [0.0, 0.1, 0.0, 0.1], "rlap_mop": [0.9, 0.8, 0.9, 1.0]}
    plain = {f"{algo}_seed{seed}": _record(algo, seed, 10.0 + seed, 0.5) for algo in held for seed in range(4)}
    records = {}
    for name, record in plain.items():
        algo, seed = name.split("_seed")
        final = {**record["final"], "SR_held": held[algo][int(seed)]}
        records[name] = {**record, "curve": [final], "final": final}
    settings = {"env_id": ENV, "timesteps": 100, "seeds": [0, 1, 2, 3], "eval_episodes": 20, "bootstrap_reps": REPS}
    summary = build_summary(records, ["ddpg", "rlap_mop"], [0, 1, 2, 3], settings)
    assert summary["comparisons"]["SR_held"]["ddpg"]["mark"] == "+"
    table = render_table(summary).split("## rliable")[0]
    assert "| SR | p (SR) | SR held | p (SR held) |" in table
    rows = {line.split("|")[1].strip(): line for line in table.splitlines() if line.startswith("| ")}
    assert "| 0.05 (0.0577) + |" in rows["DDPG"]
    assert "SR held" not in render_table(build_summary(plain, ["ddpg", "rlap_mop"], [0, 1, 2, 3], settings))


# ------------------------------------------------------------------------------------- hyperparameters
def test_set_goes_to_the_algorithms_that_take_it(tmp_path) -> None:
    overrides = parse_set(
        ["planner_kwargs={n_candidates: 3}", "reward_transform=none", "batch_size=32", "msd_coef=0", "tau=1e-2"]
    )
    assert overrides["tau"] == 0.01 and overrides["reward_transform"] == "none"
    params, _ = resolve_hyperparams(["ddpg", "rlap_sop", "rlap_mop"], ENV, None, overrides, critic_lr=2.5e-5)
    assert params["rlap_mop"]["planner_kwargs"] == {"n_candidates": 3} and "planner_kwargs" not in params["ddpg"]
    assert params["rlap_sop"]["reward_transform"] == "none" and "reward_transform" not in params["ddpg"]
    assert "msd_coef" not in params["ddpg"] and params["ddpg"]["batch_size"] == 32
    assert all(p["learning_rate"] == 2.5e-5 for p in params.values())
    with pytest.raises(ValueError, match="no selected algorithm"):
        resolve_hyperparams(["ddpg"], ENV, None, {"planner_kwargs": {"n_generations": 3}})
    with pytest.raises(ValueError, match="--seeds"):
        parse_set(["seed=3"])
    # A shared file: each algorithm takes what it accepts; a per-algorithm file: the others keep the package's.
    shared = tmp_path / "shared.yml"
    shared.write_text("default:\n  n_timesteps: 500\n  batch_size: 16\n  planner_kwargs: {n_candidates: 2}\n")
    params, _ = resolve_hyperparams(["ddpg", "rlap_mop"], ENV, str(shared))
    assert params["ddpg"] == {"n_timesteps": 500, "batch_size": 16}
    assert params["rlap_mop"]["planner_kwargs"] == {"n_candidates": 2}
    per_algo = tmp_path / "per_algo.yml"
    per_algo.write_text("rlap_mop:\n  sb3_rlap/MOCartPole-v0:\n    n_timesteps: 700\n")
    params, sources = resolve_hyperparams(["ddpg", "rlap_mop"], ENV, str(per_algo))
    assert params["rlap_mop"] == {"n_timesteps": 700, "planning": "paper"} and params["ddpg"]["n_timesteps"] == 6000
    assert sources["ddpg"].endswith("ddpg.yml")


# ------------------------------------------------------------------------------------------ evaluation
def test_max_er_and_evaluation_leave_training_alone() -> None:
    env = gym.make(ENV)
    assert max_discounted_return(env) == pytest.approx(2 * (1 - 0.99**200) / 0.01)  # 173.2
    model = RLAP_MOP(
        "MlpPolicy", env, seed=0, planner_kwargs=dict(population_size=8, n_generations=2, n_candidates=2), device="cpu"
    )
    envs, seeds = [gym.make(ENV) for _ in range(2)], [10_000, 10_001]
    rng_state = model.planner_rng.bit_generator.state
    inference_state = model.inference_planner_rng.bit_generator.state
    planned = evaluate(model, envs, seeds, plan=True)
    assert model.inference_planner_rng.bit_generator.state != inference_state  # the falling pole was planned for
    assert model.total_planned_steps == 0 and len(model.planned_pairs) == 0
    assert model.planner_rng.bit_generator.state == rng_state  # training's stream is untouched
    bare, again = evaluate(model, envs, seeds), evaluate(model, envs, seeds)
    assert bare == again  # the same start states, a deterministic policy
    assert set(bare) == {"ER", "SR", "return", "length", "return_obj0", "return_obj1"} == set(planned)
    assert bare["return"] == pytest.approx(bare["return_obj0"] + bare["return_obj1"])


# --------------------------------------------------------------------------------------- code digest
def test_the_digest_covers_the_whole_package(tmp_path) -> None:
    assert os.path.samefile(PACKAGE_DIR, os.path.dirname(sb3_rlap.__file__))
    copy = tmp_path / "sb3_rlap"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    digest = code_digest(str(copy))
    assert digest == code_digest(PACKAGE_DIR)
    (copy / "rlap" / "rlap.py").write_text((copy / "rlap" / "rlap.py").read_text() + "\n# an edit\n")
    edited = code_digest(str(copy))
    assert edited != digest  # the algorithm code, not only the harness
    with open(copy / "hyperparams" / "rlap_mop.yml", "a") as file:
        file.write("\n")
    after_yaml = code_digest(str(copy))
    assert after_yaml not in (digest, edited)  # and the hyperparameter files
    (copy / "notes.txt").write_text("not code")
    (copy / "rlap" / "cache.pyc").write_bytes(b"\0")
    assert code_digest(str(copy)) == after_yaml
    assert set(library_versions()) == {"torch", "stable-baselines3", "gymnasium", "pymoo", "numpy"}


# ----------------------------------------------------------------------------------------- the command
def test_crash_in_one_run_keeps_the_others_and_a_rerun_retries_it(tmp_path, capsys) -> None:
    out = tmp_path / "crash"
    argv = ["--env", ENV, "--algos", "ddpg", "rlap_mop", "--seeds", "1", "--timesteps", "100"]
    argv += ["--eval-episodes", "2", "--jobs", "1", "--bootstrap-reps", str(REPS), "--out", str(out), *CHEAP_PLANNER]
    assert (
        main([*argv, "--set", "planner_kwargs={n_candidates: 1000}"]) == 1
    )  # valid for DDPG (not its key), invalid for MOP
    assert "FAILED rlap_mop_seed0" in capsys.readouterr().err
    assert "n_candidates" in (out / "runs" / "rlap_mop_seed0.error.txt").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["algorithms"]["ddpg"]["seeds"] == [0] and summary["algorithms"]["rlap_mop"]["failed_seeds"] == [0]
    assert "rlap_mop_seed0" in (out / "table.md").read_text()
    ddpg_mtime = os.path.getmtime(out / "runs" / "ddpg_seed0.json")
    assert main(argv) == 0  # the failed run is retried, the finished one is not
    assert os.path.getmtime(out / "runs" / "ddpg_seed0.json") == ddpg_mtime
    assert (out / "runs" / "rlap_mop_seed0.json").exists() and not (out / "runs" / "rlap_mop_seed0.error.txt").exists()


def test_a_run_killed_while_writing_is_rerun_on_resume(tmp_path) -> None:
    out = tmp_path / "killed"
    argv = ["--env", ENV, "--algos", "ddpg", "--seeds", "1", "--timesteps", "100", "--eval-freq", "100"]
    argv += ["--eval-episodes", "2", "--jobs", "1", "--bootstrap-reps", str(REPS), "--out", str(out)]
    assert main(argv) == 0
    record = json.loads((out / "runs" / "ddpg_seed0.json").read_text())
    # Killed between writing its record and renaming it: a partial temporary file and no .json.
    (out / "runs" / "ddpg_seed0.json").unlink()
    (out / "runs" / "ddpg_seed0.json.tmp4242").write_text('{"config": ')
    assert main(argv) == 0
    assert json.loads((out / "runs" / "ddpg_seed0.json").read_text())["curve"] == record["curve"]
    assert not list((out / "runs").glob("*.tmp*"))


def test_a_run_names_its_planning_mode_and_one_stored_without_it_ran_the_papers(tmp_path, capsys) -> None:
    resolved, _ = resolve_hyperparams(["ddpg", "rlap_mop"], ENV)
    assert resolved["rlap_mop"]["planning"] == "paper" and "planning" not in resolved["ddpg"]  # the default, named
    out = tmp_path / "unnamed"
    argv = ["--env", ENV, "--algos", "rlap_mop", "--seeds", "1", "--timesteps", "100", "--eval-freq", "100"]
    argv += ["--eval-episodes", "2", "--jobs", "1", "--bootstrap-reps", str(REPS), "--out", str(out), *CHEAP_PLANNER]
    assert main(argv) == 0
    path = out / "runs" / "rlap_mop_seed0.json"
    record = json.loads(path.read_text())
    assert record["config"]["hyperparams"].pop("planning") == "paper"
    path.write_text(json.dumps(record))  # as runs were recorded before the benchmark named the mode
    capsys.readouterr()
    assert main([*argv, "--set", "planning=paper"]) == 0  # the same run: reused
    assert "0 run(s) finished, 1 skipped" in capsys.readouterr().out
    assert main([*argv, "--set", "planning=auto"]) == 2  # another mode is another setting
    assert "hyperparams differ" in capsys.readouterr().err


def test_end_to_end_writes_the_report_and_resumes(tmp_path, capsys) -> None:
    out = tmp_path / "bench"
    argv = ["--env", ENV, "--algos", "ddpg", "rlap_mop", "--seeds", "2", "--timesteps", "300", "--eval-freq", "150"]
    argv += ["--eval-episodes", "3", "--jobs", "2", "--eval-plan", "--bootstrap-reps", str(REPS), "--out", str(out)]
    argv += CHEAP_PLANNER
    assert main(argv) == 0

    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {"settings", "algorithms", "comparisons", "failed"}
    assert summary["settings"]["version"] == sb3_rlap.__version__
    assert summary["settings"]["command"].startswith("sb3-rlap benchmark --env") and summary["settings"]["max_er"]
    for algo in ("ddpg", "rlap_mop"):
        entry = summary["algorithms"][algo]
        assert entry["seeds"] == [0, 1] and len(entry["final"]["ER"]) == 2 and len(entry["final"]["SR"]) == 2
        assert all(seconds > 0 for seconds in entry["final"]["wall_seconds"])
        for seed, row in entry["per_seed"].items():  # training-time safety: episodes ended by a bound
            record = json.loads((out / "runs" / f"{algo}_seed{seed}.json").read_text())
            assert row["training_failures"] == record["train_stats"]["training_failures"] >= 1  # 300 steps
            assert row["failures_per_1000_steps"] == pytest.approx(1000 * row["training_failures"] / 300)
            assert row["training_failures"] <= row["training_episodes"]
    assert summary["comparisons"]["ER"]["ddpg"]["mark"] in ("+", "=", "-")  # not "" (undefined)
    assert "d" in summary["comparisons"]["ER"]["ddpg"] and summary["comparisons"]["failures_per_1000_steps"]["ddpg"]
    assert summary["algorithms"]["rlap_mop"]["hyperparams"]["planner_kwargs"]["n_generations"] == 3
    assert summary["settings"]["code"] == code_digest() and summary["settings"]["executor"] == "local"
    robust = summary["rliable"]
    assert robust["bootstrap"]["reps"] == REPS and set(robust["iqm"]) == {"ddpg", "rlap_mop"}
    assert robust["probability_of_improvement"]["ddpg"]["ER"]["verdict"] in ("+", "=", "-")

    with open(out / "curves.csv") as file:
        rows = list(csv.DictReader(file))
    assert {"algorithm", "seed", "step", "ER", "SR", "return", "length", "return_obj0", "return_obj1"} <= set(rows[0])
    assert "ER_plan" in rows[0]
    assert sorted({int(r["step"]) for r in rows}) == [0, 150, 300] and len(rows) == 2 * 2 * 3
    assert np.isfinite([float(r["ER"]) for r in rows]).all()

    table = (out / "table.md").read_text()
    ddpg_row = next(line for line in table.splitlines() if line.startswith("| DDPG"))
    assert ddpg_row.count(" = ") + ddpg_row.count(" + ") + ddpg_row.count(" - ") >= 2  # ER and SR marks
    assert "ER / max" in table and "ER (plan)" in table and "d (ER)" in table and "failures / 1000 steps" in table
    assert "## rliable" in table and "P(RLAP-MOP > it), ER" in table
    for figure in ("curves.png", "rliable.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / figure).stat().st_size > 1000
    assert (out / "command.txt").read_text().strip() == summary["settings"]["command"]

    # A second invocation runs nothing; a different budget in the same folder is refused.
    mtimes = {name: os.path.getmtime(out / "runs" / name) for name in os.listdir(out / "runs")}
    capsys.readouterr()
    assert main(argv) == 0
    assert "0 run(s) finished, 4 skipped" in capsys.readouterr().out
    assert {name: os.path.getmtime(out / "runs" / name) for name in os.listdir(out / "runs")} == mtimes
    assert main([*argv, "--timesteps", "400"]) == 2

    # A run written by other code is refused, naming it and the ways on; --accept-stale reuses it (and says so
    # in summary.json), --rerun-stale runs it again.
    record = json.loads((out / "runs" / "ddpg_seed1.json").read_text())
    assert record["code"] == code_digest() and record["versions"] == library_versions()
    (out / "runs" / "ddpg_seed1.json").write_text(json.dumps({**record, "code": "0123456789ab"}))
    capsys.readouterr()
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert "1 finished run(s)" in error and "ddpg_seed1 (code 0123456789ab)" in error
    assert "--rerun-stale" in error and "--accept-stale" in error
    assert main([*argv, "--accept-stale"]) == 0
    accepted = json.loads((out / "summary.json").read_text())["settings"]["accepted_stale_runs"]
    assert accepted == {"ddpg_seed1": {"code": "0123456789ab", "versions": library_versions()}}
    assert main([*argv, "--rerun-stale"]) == 0
    rerun = json.loads((out / "runs" / "ddpg_seed1.json").read_text())
    assert rerun["code"] != "0123456789ab" and rerun["curve"] == record["curve"]  # seeded: the same run again
    assert os.path.getmtime(out / "runs" / "ddpg_seed0.json") == mtimes["ddpg_seed0.json"]
    assert json.loads((out / "summary.json").read_text())["settings"]["accepted_stale_runs"] == {}
