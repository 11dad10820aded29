"""The ``sb3-rlap`` command: rl-zoo3's ``train`` and ``enjoy`` with RLAP registered, and ``benchmark``.

``sb3-rlap train ...`` and ``sb3-rlap enjoy ...`` take every rl-zoo3 flag (they *are* rl-zoo3's
``train()`` and ``enjoy()``, after :func:`sb3_rlap.experiments.zoo.register_with_rl_zoo3`); ``enjoy`` adds
``--plan``: act with the planner in the dangerous region (the paper's Fig. 5). ``sb3-rlap benchmark``
runs :mod:`sb3_rlap.experiments.benchmark`.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

USAGE = """usage: sb3-rlap {train,enjoy,benchmark} [ARGS...]

RLAP-SOP / RLAP-MOP (Pan et al. 2019) for Stable-Baselines3.

commands:
  train      rl-zoo3's train with rlap_mop, rlap_sop, rlap_mop_td3, rlap_mop_sac and ddpg (the paper's
             DDPG baseline) registered
             and this package's hyperparams/*.yml as default (sb3-rlap train -h: every rl-zoo3 flag)
  enjoy      rl-zoo3's enjoy for those algorithms; --plan acts with the planner near the bounds
  benchmark  the paper's comparison (sb3-rlap benchmark -h)

examples:
  sb3-rlap train --algo rlap_mop --env sb3_rlap/MOCartPole-v0 -f logs
  sb3-rlap enjoy --algo rlap_mop --env sb3_rlap/MOCartPole-v0 -f logs --no-render
"""


@contextlib.contextmanager
def _argv(prog: str, args: Sequence[str]) -> Iterator[None]:
    """Run rl-zoo3's parsers (which read ``sys.argv``) on ``args``, restoring ``sys.argv`` after."""
    saved = sys.argv
    sys.argv = [prog, *args]
    try:
        yield
    finally:
        sys.argv = saved


@contextlib.contextmanager
def _planning_at_inference() -> Iterator[None]:
    """Make ``predict`` of every RLAP model plan in the dangerous region."""
    from sb3_rlap.rlap import RLAP

    original = RLAP.predict

    def predict(self: RLAP, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("plan", True)
        return original(self, *args, **kwargs)

    RLAP.predict = predict  # type: ignore[method-assign]
    try:
        yield
    finally:
        RLAP.predict = original  # type: ignore[method-assign]


def _zoo_command(name: str, args: list[str]) -> int:
    from sb3_rlap.experiments.zoo import register_with_rl_zoo3

    register_with_rl_zoo3()
    plan = name == "enjoy" and "--plan" in args
    if plan:
        args = [arg for arg in args if arg != "--plan"]
    if name == "train":
        from rl_zoo3.train import train as run
    else:
        try:
            from rl_zoo3.enjoy import enjoy as run
        except ModuleNotFoundError as error:
            # rl-zoo3 2.9's enjoy imports `requests` (its hub download) without declaring it.
            raise ModuleNotFoundError(f"rl-zoo3's enjoy needs {error.name!r}: pip install {error.name}") from error
    with _argv(f"sb3-rlap {name}", args), _planning_at_inference() if plan else contextlib.nullcontext():
        run()
    return 0


def _benchmark(args: list[str]) -> int:
    from sb3_rlap.experiments.benchmark import main as benchmark_main

    result = benchmark_main(args)
    return int(result) if isinstance(result, int) else 0


COMMANDS: dict[str, Callable[[list[str]], int]] = {
    "train": lambda args: _zoo_command("train", args),
    "enjoy": lambda args: _zoo_command("enjoy", args),
    "benchmark": _benchmark,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sb3-rlap COMMAND ARGS...``.

    :param argv: the arguments after the program name (default: ``sys.argv[1:]``)
    :return: the exit status
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE, file=sys.stdout if args else sys.stderr)
        return 0 if args else 2
    if args[0] == "--version":
        from sb3_rlap import __version__

        print(f"sb3-rlap {__version__}")
        return 0
    command = COMMANDS.get(args[0])
    if command is None:
        print(f"sb3-rlap: unknown command {args[0]!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    return command(args[1:])


if __name__ == "__main__":
    sys.exit(main())
