"""``python -m sb3_rlap.experiments.train ARGS`` is ``sb3-rlap train ARGS``: rl-zoo3's train with RLAP registered."""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Run rl-zoo3's training command line on ``argv``.

    :param argv: rl-zoo3 ``train`` arguments (default: ``sys.argv[1:]``)
    :return: the exit status
    """
    from sb3_rlap.experiments.cli import main as cli_main

    return cli_main(["train", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
