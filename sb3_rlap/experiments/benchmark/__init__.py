"""The paper's comparison (Tables 1-2, Figs. 2 and 4) as one command: ``sb3-rlap benchmark``.

Modules: ``settings`` (hyperparameters per algorithm), ``evaluation`` (metrics and the eval
callback), ``runner`` (one run, worker processes, resume, crash isolation), ``stats`` (mean (std),
Welch t-test marks), ``report`` (summary.json, curves.csv, table.md, curves.png), ``cli``.
"""

from __future__ import annotations

from sb3_rlap.experiments.benchmark.cli import build_parser, main

__all__ = ["build_parser", "main"]
