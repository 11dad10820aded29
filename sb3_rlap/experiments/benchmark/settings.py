"""Which hyperparameters each algorithm of a benchmark runs with.

Sources, later ones winning: the hyperparameter file (default: this package's ``{algo}.yml``, the
paper's settings), then ``--set KEY=VALUE``, then ``--critic-lr`` / ``--actor-lr``.

A ``--hyperparams FILE`` comes in one of two forms:

- *per algorithm*: its top-level keys include algorithm names (``ddpg``, ``rlap_sop``, ``rlap_mop``, ...),
  each holding entries in the package's format (env id or ``default`` -> hyperparameters); an
  algorithm the file does not name keeps the package's file;
- *shared*: the package's format itself (env id or ``default`` -> hyperparameters), used for every
  algorithm; each algorithm takes only the keys its constructor accepts (so ``planner_kwargs`` reaches
  the RLAP algorithms only and never reaches DDPG).

``--set`` works like the shared file: a key goes to every selected algorithm that accepts it (DDPG
accepts SB3 DDPG's arguments and ``actor_learning_rate``; the RLAP variants every RLAP argument),
and a key that no selected algorithm accepts is an error rather than a silent no-op.
"""

from __future__ import annotations

import inspect
from functools import cache
from typing import Any

import yaml

from sb3_rlap.experiments.registry import REGISTRY, benchmark_algorithms

# The registry's algorithms in its order (that of the tables and figures), their labels and t-test pairs.
ALGO_ORDER = tuple(REGISTRY)
PAPER_ALGOS = ("ddpg", "rlap_sop", "rlap_mop")
ALGO_LABELS = {name: entry.label for name, entry in REGISTRY.items()}
REFERENCE_ALGO = "rlap_mop"  # the paper's t-tests compare every method with RLAP-MOP
# ... and each SB3 base (and its RLAP-SOP) with RLAP-MOP on that base.
REFERENCE_OF = {name: entry.reference for name, entry in REGISTRY.items() if entry.reference is not None}

# rl-zoo3 keys that ``model_kwargs`` turns into arguments (or that the runner reads): every algorithm takes them.
ZOO_KEYS = frozenset({"n_timesteps", "policy", "env_wrapper", "n_envs", "noise_type", "noise_std", "policy_kwargs"})
# Arguments the benchmark sets itself: naming them in --set would be ambiguous.
RESERVED_KEYS = {"seed": "--seeds", "n_timesteps": "--timesteps", "env": "--env", "policy": "the hyperparameter file"}


def _init_parameters(cls: type) -> set[str]:
    """Named parameters of ``cls.__init__``, following ``**kwargs`` up the class hierarchy."""
    names: set[str] = set()
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        params = inspect.signature(klass.__init__).parameters.values()  # type: ignore[misc]
        names |= {p.name for p in params if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
        if not any(p.kind == p.VAR_KEYWORD for p in params):
            break
    return names - {"self", "policy", "env", "_init_setup_model"}


@cache
def accepted_keys(algo: str) -> frozenset[str]:
    """The hyperparameter keys ``algo`` accepts (its constructor's arguments plus the rl-zoo3 keys).

    So ``--set planner=torch`` reaches the RLAP algorithms only, never a baseline.
    """
    return frozenset(_init_parameters(benchmark_algorithms()[algo]) | ZOO_KEYS)


def default_planning(algo: str) -> str | None:
    """The planning mode ``algo`` runs with when its hyperparameters name none: its constructor's default
    (``None`` for an algorithm without planning, or one not registered)."""
    cls = benchmark_algorithms().get(algo)
    parameter = None if cls is None else inspect.signature(cls.__init__).parameters.get("planning")
    return None if parameter is None else parameter.default


#: The planning mode of a stored run whose hyperparameters name none: runs were recorded without it while the
#: paper's was the default.
UNNAMED_PLANNING = "paper"


def with_planning(config: dict[str, Any]) -> dict[str, Any]:
    """A stored run's configuration with its planning mode named (:data:`UNNAMED_PLANNING` where it names none),
    to compare with the configuration of a run now, which always names it (:func:`resolve_hyperparams`)."""
    hyperparams = config.get("hyperparams")
    planned = default_planning(config.get("algo", "")) is not None
    if not isinstance(hyperparams, dict) or "planning" in hyperparams or not planned:
        return config
    return {**config, "hyperparams": {**hyperparams, "planning": UNNAMED_PLANNING}}


def parse_value(text: str) -> Any:
    """A ``--set`` value: YAML (``[0, 1]``, ``true``, ``none`` stays the string ``"none"``), and numbers
    such as ``1e-4`` that YAML 1.1 reads as strings become floats."""
    value = yaml.safe_load(text)
    if isinstance(value, str):
        for convert in (int, float):
            try:
                return convert(value)
            except ValueError:
                pass
    return value


def parse_set(items: list[str]) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` -> ``{KEY: parsed VALUE}`` (a repeated key: the last wins)."""
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set takes KEY=VALUE, got {item!r}")
        if key in RESERVED_KEYS:
            raise ValueError(f"--set {key}=... is not allowed: use {RESERVED_KEYS[key]}")
        overrides[key] = parse_value(text)
    return overrides


def _entry(entries: dict[str, Any], env_id: str, source: str) -> dict[str, Any]:
    """The entry for ``env_id`` (else ``default``), as ``load_hyperparams`` picks it."""
    if env_id in entries:
        return dict(entries[env_id])
    if "default" in entries:
        return dict(entries["default"])
    raise KeyError(f"{source} has no entry for {env_id!r} and no 'default' entry")


def base_hyperparams(algo: str, env_id: str, path: str | None) -> tuple[dict[str, Any], str]:
    """``algo``'s hyperparameters for ``env_id`` before any override, and where they came from.

    :param path: a ``--hyperparams`` file (per-algorithm or shared form, see the module's docstring),
        or ``None`` for the package's YAML
    :return: ``(hyperparameters, source)``, source like ``"path"`` or ``"path[rlap_mop]"``
    """
    package_file = REGISTRY[algo].hyperparams_file
    if path is None:
        with open(package_file) as file:
            return _entry(yaml.safe_load(file), env_id, package_file), package_file
    with open(path) as file:
        entries = yaml.safe_load(file) or {}
    if not isinstance(entries, dict):
        raise ValueError(f"{path} must hold a mapping (env id -> hyperparameters, or algorithm -> such a mapping)")
    if set(entries) & set(ALGO_ORDER):
        if algo not in entries:
            return base_hyperparams(algo, env_id, None)
        return _entry(entries[algo], env_id, f"{path}[{algo}]"), f"{path}[{algo}]"
    params = _entry(entries, env_id, path)
    return {key: value for key, value in params.items() if key in accepted_keys(algo)}, path


def resolve_hyperparams(
    algos: list[str],
    env_id: str,
    path: str | None = None,
    overrides: dict[str, Any] | None = None,
    critic_lr: float | None = None,
    actor_lr: float | None = None,
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Every selected algorithm's final hyperparameters.

    :param algos: algorithm names
    :param env_id: the Gymnasium id
    :param path: ``--hyperparams`` file or ``None``
    :param overrides: ``--set`` values
    :param critic_lr: ``--critic-lr`` (the ``learning_rate`` key)
    :param actor_lr: ``--actor-lr`` (the ``actor_learning_rate`` key)
    :return: ``({algo: hyperparameters}, {algo: source file})``, an RLAP algorithm's with its ``planning`` mode
        named (the constructor's default where no source names one)
    :raises ValueError: for a ``--set`` key that no selected algorithm accepts
    """
    overrides = dict(overrides or {})
    unused = sorted(key for key in overrides if not any(key in accepted_keys(algo) for algo in algos))
    if unused:
        raise ValueError(
            f"--set {', '.join(unused)}: no selected algorithm ({', '.join(algos)}) takes "
            f"{'this key' if len(unused) == 1 else 'these keys'}"
        )
    if critic_lr is not None:
        overrides["learning_rate"] = critic_lr
    if actor_lr is not None:
        overrides["actor_learning_rate"] = actor_lr
    resolved, sources = {}, {}
    for algo in algos:
        params, sources[algo] = base_hyperparams(algo, env_id, path)
        params.update({key: value for key, value in overrides.items() if key in accepted_keys(algo)})
        mode = default_planning(algo)
        if mode is not None:  # named, so that a run's record says which mode it ran whatever the default
            params.setdefault("planning", mode)
        resolved[algo] = params
    return resolved, sources
