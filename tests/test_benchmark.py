"""The benchmark command: statistics, table marks, hyperparameter resolution, evaluation, resume,
crash isolation and a tiny end-to-end run (kept cheap: a few hundred steps, a tiny planner)."""

from __future__ import annotations

import csv
import json
import math
import os

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats as scipy_stats

import sb3_rlap
from sb3_rlap import RLAP_MOP
from sb3_rlap.experiments.benchmark import main
from sb3_rlap.experiments.benchmark.evaluation import evaluate, max_discounted_return
from sb3_rlap.experiments.benchmark.report import build_summary, render_table
from sb3_rlap.experiments.benchmark.runner import code_digest
from sb3_rlap.experiments.benchmark.settings import parse_set, resolve_hyperparams
from sb3_rlap.experiments.benchmark.stats import cohens_d, compare, mark, mean_std, welch

ENV = "sb3_rlap/MOCartPole-v0"
CHEAP_PLANNER = ["--set", "n_generations=3", "--set", "population_size=8"]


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
    summary = build_summary(records, ["ddpg", "rlap_sop", "rlap_mop"], [0, 1, 2, 3], settings)
    assert summary["comparisons"]["ER"]["ddpg"]["mark"] == "+"
    assert summary["comparisons"]["ER"]["rlap_sop"]["mark"] == "-"
    assert summary["comparisons"]["SR"]["ddpg"]["mark"] == "="
    rows = {line.split("|")[1].strip(): line for line in render_table(summary).splitlines() if line.startswith("| ")}
    assert "41.5 (1.29) +" in rows["DDPG"] and "0.5 (0.0816) =" in rows["DDPG"]
    assert "151 (0.816) -" in rows["RLAP-SOP"]
    assert "100 (0.816) |" in rows["RLAP-MOP"] and "0.5 (0.00408)" in rows["RLAP-MOP"]  # ER / max, no mark


# ------------------------------------------------------------------------------------- hyperparameters
def test_set_goes_to_the_algorithms_that_take_it(tmp_path) -> None:
    overrides = parse_set(["n_candidates=3", "reward_transform=none", "batch_size=32", "msd_coef=0", "tau=1e-2"])
    assert overrides["tau"] == 0.01 and overrides["reward_transform"] == "none"
    params, _ = resolve_hyperparams(["ddpg", "rlap_sop", "rlap_mop"], ENV, None, overrides, critic_lr=2.5e-5)
    assert params["rlap_mop"]["n_candidates"] == 3 and "n_candidates" not in params["rlap_sop"]
    assert params["rlap_sop"]["reward_transform"] == "none" and "reward_transform" not in params["ddpg"]
    assert "msd_coef" not in params["ddpg"] and params["ddpg"]["batch_size"] == 32
    assert all(p["learning_rate"] == 2.5e-5 for p in params.values())
    with pytest.raises(ValueError, match="no selected algorithm"):
        resolve_hyperparams(["ddpg"], ENV, None, {"n_generations": 3})
    with pytest.raises(ValueError, match="--seeds"):
        parse_set(["seed=3"])
    # A shared file: each algorithm takes what it accepts; a per-algorithm file: the others keep the package's.
    shared = tmp_path / "shared.yml"
    shared.write_text("default:\n  n_timesteps: 500\n  batch_size: 16\n  n_candidates: 2\n")
    params, _ = resolve_hyperparams(["ddpg", "rlap_mop"], ENV, str(shared))
    assert params["ddpg"] == {"n_timesteps": 500, "batch_size": 16}
    assert params["rlap_mop"]["n_candidates"] == 2
    per_algo = tmp_path / "per_algo.yml"
    per_algo.write_text("rlap_mop:\n  sb3_rlap/MOCartPole-v0:\n    n_timesteps: 700\n")
    params, sources = resolve_hyperparams(["ddpg", "rlap_mop"], ENV, str(per_algo))
    assert params["rlap_mop"] == {"n_timesteps": 700} and params["ddpg"]["n_timesteps"] == 6000
    assert sources["ddpg"].endswith("ddpg.yml")


# ------------------------------------------------------------------------------------------ evaluation
def test_max_er_and_evaluation_leave_training_alone() -> None:
    env = gym.make(ENV)
    assert max_discounted_return(env) == pytest.approx(2 * (1 - 0.99**200) / 0.01)  # 173.2
    model = RLAP_MOP("MlpPolicy", env, seed=0, population_size=8, n_generations=2, n_candidates=2, device="cpu")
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


# ----------------------------------------------------------------------------------------- the command
def test_crash_in_one_run_keeps_the_others_and_a_rerun_retries_it(tmp_path, capsys) -> None:
    out = tmp_path / "crash"
    argv = ["--env", ENV, "--algos", "ddpg", "rlap_mop", "--seeds", "1", "--timesteps", "100"]
    argv += ["--eval-episodes", "2", "--jobs", "1", "--out", str(out), *CHEAP_PLANNER]
    assert main([*argv, "--set", "n_candidates=1000"]) == 1  # valid for DDPG (not its key), invalid for MOP
    assert "FAILED rlap_mop_seed0" in capsys.readouterr().err
    assert "n_candidates" in (out / "runs" / "rlap_mop_seed0.error.txt").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["algorithms"]["ddpg"]["seeds"] == [0] and summary["algorithms"]["rlap_mop"]["failed_seeds"] == [0]
    assert "rlap_mop_seed0" in (out / "table.md").read_text()
    ddpg_mtime = os.path.getmtime(out / "runs" / "ddpg_seed0.json")
    assert main(argv) == 0  # the failed run is retried, the finished one is not
    assert os.path.getmtime(out / "runs" / "ddpg_seed0.json") == ddpg_mtime
    assert (out / "runs" / "rlap_mop_seed0.json").exists() and not (out / "runs" / "rlap_mop_seed0.error.txt").exists()


def test_end_to_end_writes_the_report_and_resumes(tmp_path, capsys) -> None:
    out = tmp_path / "bench"
    argv = ["--env", ENV, "--algos", "ddpg", "rlap_mop", "--seeds", "2", "--timesteps", "300", "--eval-freq", "150"]
    argv += ["--eval-episodes", "3", "--jobs", "2", "--eval-plan", "--out", str(out), *CHEAP_PLANNER]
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
    assert summary["comparisons"]["ER"]["ddpg"]["mark"] in "+=-"
    assert "d" in summary["comparisons"]["ER"]["ddpg"] and summary["comparisons"]["failures_per_1000_steps"]["ddpg"]
    assert summary["algorithms"]["rlap_mop"]["hyperparams"]["n_generations"] == 3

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
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / "curves.png").stat().st_size > 1000
    assert (out / "command.txt").read_text().strip() == summary["settings"]["command"]

    # A second invocation runs nothing; a different budget in the same folder is refused.
    mtimes = {name: os.path.getmtime(out / "runs" / name) for name in os.listdir(out / "runs")}
    capsys.readouterr()
    assert main(argv) == 0
    assert "0 run(s) finished, 4 skipped" in capsys.readouterr().out
    assert {name: os.path.getmtime(out / "runs" / name) for name in os.listdir(out / "runs")} == mtimes
    assert main([*argv, "--timesteps", "400"]) == 2

    # A run written by other code is reused, and the user is told which one and how to rerun it.
    record = json.loads((out / "runs" / "ddpg_seed1.json").read_text())
    assert record["code"] == code_digest()
    (out / "runs" / "ddpg_seed1.json").write_text(json.dumps({**record, "code": "0123456789ab"}))
    with pytest.warns(UserWarning, match=r"1 finished run\(s\) .* other sb3_rlap code .*: ddpg_seed1\. .*delete"):
        assert main(argv) == 0
