"""The benchmark on real Ray and real submitit: the same per-seed results as the local worker pool, and a
failing run that leaves its traceback and stops nothing (a run killed mid-way: tests/test_benchmark.py).

Kept lean: DDPG's 2 seeds of 300 steps (plus RLAP-MOP runs that fail at construction); one local Ray.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sb3_rlap.experiments.benchmark import main
from sb3_rlap.experiments.benchmark.report import TIMING_KEYS

ray = pytest.importorskip("ray")
submitit = pytest.importorskip("submitit")

ENV = "sb3_rlap/MOCartPole-v0"
ARGV = ["--env", ENV, "--seeds", "2", "--timesteps", "300", "--eval-freq", "150", "--eval-episodes", "3"]
ARGV += ["--bootstrap-reps", "50"]
# One pytest-xdist worker for the module: the local pool's results are a shared fixture.
pytestmark = pytest.mark.xdist_group("executors")


def _per_seed(out: Path, algo: str = "ddpg") -> dict[str, dict]:
    """The per-seed rows of ``algo`` without their timings, and each run's curve."""
    summary = json.loads((out / "summary.json").read_text())
    rows = {
        seed: {key: value for key, value in row.items() if key not in TIMING_KEYS}
        for seed, row in summary["algorithms"][algo]["per_seed"].items()
    }
    curves = {seed: json.loads((out / "runs" / f"{algo}_seed{seed}.json").read_text())["curve"] for seed in rows}
    return {"rows": rows, "curves": curves}


@pytest.fixture(scope="module")
def local_pool(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """DDPG's two seeds on the default executor, two spawned worker processes."""
    out = tmp_path_factory.mktemp("local") / "bench"
    assert main([*ARGV, "--algos", "ddpg", "--jobs", "2", "--out", str(out)]) == 0
    return _per_seed(out)


@pytest.fixture
def local_ray():
    # Ray waits a fixed 30 s for its raylet; on a loaded 2-core machine that start can miss it, so it is retried.
    for attempt in range(3):
        try:
            ray.init(num_cpus=2, include_dashboard=False)
            break
        except Exception as error:
            ray.shutdown()
            if "timed out during startup" not in str(error) or attempt == 2:
                raise
    yield
    ray.shutdown()


def test_ray_gives_the_local_pools_results_and_isolates_a_failing_run(local_pool, local_ray, tmp_path, capsys) -> None:
    out = tmp_path / "bench"
    # n_candidates = 1000 is more than RLAP-MOP's population: its runs fail; DDPG does not take the key.
    argv = [
        *ARGV,
        "--algos",
        "ddpg",
        "rlap_mop",
        "--set",
        "planner_kwargs={n_candidates: 1000}",
        "--executor",
        "ray",
        "--out",
        str(out),
    ]
    assert main(argv) == 1
    assert _per_seed(out) == local_pool  # the same seeds, bit for bit, whichever executor ran them
    for seed in (0, 1):
        assert "n_candidates" in (out / "runs" / f"rlap_mop_seed{seed}.error.txt").read_text()
        assert not (out / "runs" / f"rlap_mop_seed{seed}.json").exists()
    assert "FAILED rlap_mop_seed0" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["executor"] == "ray" and summary["algorithms"]["rlap_mop"]["failed_seeds"] == [0, 1]
    assert ray.is_initialized()  # the caller's Ray is left running


def test_submitit_gives_the_local_pools_results(local_pool, tmp_path) -> None:
    out = tmp_path / "bench"
    argv = [*ARGV, "--algos", "ddpg", "--executor", "submitit-local", "--slurm-time", "30", "--out", str(out)]
    assert main(argv) == 0
    assert _per_seed(out) == local_pool
    assert len([job for job in (out / "submitit").iterdir() if job.name.isdigit()]) == 2  # a job folder per run
