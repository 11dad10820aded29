"""The paper's comparison (Tables 1-2, Figs. 2 and 4) as one command: ``sb3-rlap benchmark``.

Modules: ``settings`` (hyperparameters per algorithm), ``evaluation`` (metrics and the eval
callback), ``runner`` (one run, resume, crash isolation, the code digest), ``executors`` (worker
processes, Ray, SLURM), ``stats`` (mean (std), Welch t-test marks), ``robust_stats`` (rliable's IQMs,
probabilities of improvement, performance profiles), ``report`` (summary.json, curves.csv, table.md,
curves.png, rliable.png), ``rliable_report`` (rliable's statistics of finished benchmarks), ``cli``.
"""

from __future__ import annotations

from sb3_rlap.experiments.benchmark.cli import build_parser, main

__all__ = ["build_parser", "main"]
