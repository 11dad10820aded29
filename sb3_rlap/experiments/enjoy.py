"""``python -m sb3_rlap.experiments.enjoy ARGS`` is ``sb3-rlap enjoy ARGS``: rl-zoo3's enjoy with RLAP registered."""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Run rl-zoo3's enjoy command line (plus ``--plan``) on ``argv``.

    :param argv: rl-zoo3 ``enjoy`` arguments (default: ``sys.argv[1:]``)
    :return: the exit status
    """
    from sb3_rlap.experiments.cli import main as cli_main

    return cli_main(["enjoy", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
