"""``python -m sb3_rlap.experiments.benchmark``."""

from __future__ import annotations

from sb3_rlap.experiments.benchmark.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
