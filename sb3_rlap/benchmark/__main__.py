"""``python -m sb3_rlap.benchmark``."""

from __future__ import annotations

from sb3_rlap.benchmark.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
