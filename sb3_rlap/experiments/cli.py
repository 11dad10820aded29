"""The ``sb3-rlap`` command: rl-zoo3's ``train`` and ``enjoy`` with RLAP registered, and ``benchmark``.

``sb3-rlap train ...`` and ``sb3-rlap enjoy ...`` take every rl-zoo3 flag (they *are* rl-zoo3's
``train()`` and ``enjoy()``, after :func:`sb3_rlap.experiments.zoo.register_with_rl_zoo3`); ``enjoy`` adds
``--plan``: act with the planner in the dangerous region (the paper's Fig. 5). ``sb3-rlap benchmark``
runs :mod:`sb3_rlap.experiments.benchmark`.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sb3_rlap.rlap import RLAP

USAGE = """usage: sb3-rlap {{train,enjoy,benchmark}} [ARGS...]

RLAP-SOP / RLAP-MOP (Pan et al. 2019) for Stable-Baselines3.

commands:
  train      rl-zoo3's train with these registered (ddpg: the paper's DDPG baseline):
               {algos}
             and this package's hyperparams/*.yml as default (sb3-rlap train -h: every rl-zoo3 flag)
  enjoy      rl-zoo3's enjoy for those algorithms; --plan acts with the planner near the bounds
  benchmark  the paper's comparison (sb3-rlap benchmark -h)

examples:
  sb3-rlap train --algo rlap_mop --env sb3_rlap/MOCartPole-v0 -f logs
  sb3-rlap enjoy --algo rlap_mop --env sb3_rlap/MOCartPole-v0 -f logs --no-render
"""


def usage() -> str:
    """The command's help, naming the registry's rl-zoo3 algorithms."""
    from sb3_rlap.experiments.registry import zoo_algorithms

    return USAGE.format(algos=", ".join(zoo_algorithms()))


@contextlib.contextmanager
def _argv(prog: str, args: Sequence[str]) -> Iterator[None]:
    """Run rl-zoo3's parsers (which read ``sys.argv``) on ``args``, restoring ``sys.argv`` after."""
    saved = sys.argv
    sys.argv = [prog, *args]
    try:
        yield
    finally:
        sys.argv = saved


@functools.cache
def planning_class(cls: type[RLAP]) -> type[RLAP]:
    """``cls`` whose ``predict`` plans in the dangerous region unless called with ``plan=False``.

    ``enjoy --plan`` has rl-zoo3 load the model as this class, so only that model plans.
    """

    def predict(self: RLAP, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("plan", True)
        return cls.predict(self, *args, **kwargs)

    return type(cls.__name__, (cls,), {"predict": predict, "__module__": cls.__module__, "__doc__": cls.__doc__})


@contextlib.contextmanager
def _entry(table: dict[str, Any], key: str, value: Any) -> Iterator[None]:
    """``table[key]`` is ``value`` inside the block, and what it was after."""
    saved = table[key]
    table[key] = value
    try:
        yield
    finally:
        table[key] = saved


def _zoo_command(name: str, args: list[str]) -> int:
    from sb3_rlap.experiments.zoo import algo_and_env, prepare_study, register_with_rl_zoo3, with_default_config
    from sb3_rlap.rlap import RLAP

    register_with_rl_zoo3()
    plan = name == "enjoy" and "--plan" in args
    if plan:
        args = [arg for arg in args if arg != "--plan"]
    if name == "train":
        from rl_zoo3.train import train as run

        args = with_default_config(args)
        prepare_study(args)
    else:
        try:
            from rl_zoo3.enjoy import enjoy as run
        except ModuleNotFoundError as error:
            # rl-zoo3 2.9's enjoy imports `requests` (its hub download) without declaring it.
            raise ModuleNotFoundError(f"rl-zoo3's enjoy needs {error.name!r}: pip install {error.name}") from error
    loaded_as: contextlib.AbstractContextManager[None] = contextlib.nullcontext()
    if plan:
        from rl_zoo3 import ALGOS

        algo = algo_and_env(args)[0]
        cls = ALGOS.get(algo)
        if not (isinstance(cls, type) and issubclass(cls, RLAP)):
            print(f"sb3-rlap enjoy: error: --plan needs an RLAP algorithm, not --algo {algo}", file=sys.stderr)
            return 2
        loaded_as = _entry(ALGOS, algo, planning_class(cls))  # rl-zoo3 loads the model as the planning class
    with _argv(f"sb3-rlap {name}", args), loaded_as:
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
        print(usage(), file=sys.stdout if args else sys.stderr)
        return 0 if args else 2
    if args[0] == "--version":
        from sb3_rlap import __version__

        print(f"sb3-rlap {__version__}")
        return 0
    command = COMMANDS.get(args[0])
    if command is None:
        print(f"sb3-rlap: unknown command {args[0]!r}\n\n{usage()}", file=sys.stderr)
        return 2
    return command(args[1:])


if __name__ == "__main__":
    sys.exit(main())
