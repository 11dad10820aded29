"""rl-zoo3 integration: the registry's algorithms (:mod:`sb3_rlap.experiments.registry`) as rl-zoo3 algorithms.

``sb3-rlap train`` / ``sb3-rlap enjoy`` call :func:`register_with_rl_zoo3` and then run rl-zoo3's own
``train()`` / ``enjoy()``, so every rl-zoo3 flag works; ``train`` passes this package's hyperparameter
file as rl-zoo3's ``--conf-file`` when none is given (:func:`with_default_config`). Scripts that drive
rl-zoo3 themselves do the same::

    import sys

    from sb3_rlap.experiments.zoo import register_with_rl_zoo3, with_default_config

    register_with_rl_zoo3()
    from rl_zoo3.train import train

    sys.argv[1:] = with_default_config(sys.argv[1:])  # e.g. --algo rlap_mop --env sb3_rlap/MOCartPole-v0
    train()

What registration changes in rl-zoo3 (for the running process only; rl-zoo3 has no plugin entry point
for algorithms, so its own tables are the only way in):

- ``rl_zoo3.ALGOS`` (the dict that ``rl_zoo3.train``, ``rl_zoo3.exp_manager`` and ``rl_zoo3.enjoy``
  share) gains the registry's algorithms (``rlap_mop``, ``rlap_sop``, ``rlap_mop_td3``, ...) and
  ``ddpg`` = :class:`sb3_rlap.DDPGBaseline`, which *replaces* SB3's ``DDPG``: the paper's baseline needs
  separate actor and critic learning rates, which SB3's ``DDPG`` cannot take (pass ``override_ddpg=False``
  to keep SB3's);
- ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER`` / ``HYPERPARAMS_CONVERTER`` gain their Optuna samplers
  (:mod:`sb3_rlap.experiments.samplers`) and converters;
- the ``sb3_rlap/*`` Gymnasium envs are registered (importing ``sb3_rlap`` does that too, so
  ``--gym-packages sb3_rlap`` also works).

``sb3-rlap train -optimize`` with a ``sqlite:///`` storage also creates the study before rl-zoo3 loads it
(:func:`prepare_study`), so that workers started at once do not race to create the file's tables.
"""

from __future__ import annotations

import argparse
import random
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import yaml

from sb3_rlap.envs import register_envs
from sb3_rlap.experiments.registry import REGISTRY, sampler_of, zoo_algorithms
from sb3_rlap.experiments.samplers import convert_rlap_params


# ---------------------------------------------------------------------------------- default configs
def _zoo_hyperparams_dir() -> Path:
    """Where rl-zoo3 looks for its own ``hyperparams/`` (the same rule as its ``ExperimentManager``)."""
    import rl_zoo3.exp_manager

    package = Path(rl_zoo3.exp_manager.__file__).parent
    return package / "hyperparams" if (package / "hyperparams").is_dir() else package.parent / "hyperparams"


def _has_entry(path: str | Path, env_id: str) -> bool:
    try:
        with open(path) as file:
            entries = yaml.safe_load(file) or {}
    except OSError:
        return False
    return env_id in entries


def default_config_file(algo: str, env_id: str) -> str | None:
    """The hyperparameter file that ``sb3-rlap train`` reads without ``--conf-file``.

    :param algo: rl-zoo3 algorithm name
    :param env_id: Gymnasium env id
    :return: this package's ``{algo}.yml`` for the registry's algorithms (for ``ddpg``, ``td3`` and ``sac``,
        rl-zoo3's own file where only that one has an entry for ``env_id``); ``None`` for other algorithms
    """
    entry = REGISTRY.get(algo)
    if entry is None:
        return None
    if not _has_entry(entry.hyperparams_file, env_id):
        zoo = _zoo_hyperparams_dir() / f"{algo}.yml"
        if _has_entry(zoo, env_id):
            return str(zoo)
    return entry.hyperparams_file


def algo_and_env(args: Sequence[str]) -> tuple[str, str, str | None]:
    """``--algo``, ``--env`` and ``--conf-file`` of rl-zoo3 ``train`` / ``enjoy`` arguments, with rl-zoo3's
    defaults (``ppo``, ``CartPole-v1``, none)."""
    parser = argparse.ArgumentParser(add_help=False)  # the three flags as rl-zoo3's parsers declare them
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file")
    known, _ = parser.parse_known_args(list(args))
    return known.algo, known.env, known.conf_file


def with_default_config(args: Sequence[str]) -> list[str]:
    """rl-zoo3 ``train`` arguments with ``--conf-file`` set to :func:`default_config_file` if none is given.

    :param args: rl-zoo3 ``train`` arguments
    :return: ``args``, plus ``--conf-file FILE`` for a registry algorithm without one
    """
    algo, env_id, conf_file = algo_and_env(args)
    config = None if conf_file else default_config_file(algo, env_id)
    return [*args, *(["--conf-file", config] if config else [])]


# ------------------------------------------------------------------------------------ tuning storage
#: The direction of rl-zoo3's studies (it maximises the mean evaluation reward).
ZOO_STUDY_DIRECTION: Literal["maximize"] = "maximize"


def create_sqlite_study(storage: str, study_name: str | None, attempts: int = 30) -> None:
    """Create the tables of the Optuna SQLite storage ``storage`` and, with ``study_name``, that study (loaded
    if it exists), retrying while other processes do the same.

    On a fresh file, each of several workers started at once creates the tables and the schema version: all but
    one fail (``sqlite3.OperationalError: table ... already exists``, or a duplicate ``alembic_version``; a
    commit that finds the file locked fails as Optuna's ``StorageInternalError``). A retry finds what the first
    one created. Once the study exists, rl-zoo3's own ``create_study`` only loads it.

    :param storage: a ``sqlite:///`` URL
    :param study_name: the study to create, or ``None``: the tables only (Optuna names a new study itself)
    :param attempts: tries before the last error is raised
    """
    import optuna
    from sqlalchemy.exc import IntegrityError, OperationalError

    jitter = random.Random()  # its own stream: the global one is the run's, seeded by rl-zoo3
    for attempt in range(attempts):
        try:
            rdb = optuna.storages.RDBStorage(storage)
            if study_name is not None:
                optuna.create_study(
                    storage=rdb, study_name=study_name, load_if_exists=True, direction=ZOO_STUDY_DIRECTION
                )
            return
        except (OperationalError, IntegrityError, optuna.exceptions.StorageInternalError):
            if attempt == attempts - 1:
                raise
            time.sleep(jitter.uniform(0.01, 0.1) * (1 + attempt))  # apart, so that the next try does not race


def prepare_study(args: Sequence[str]) -> None:
    """Before rl-zoo3 ``train`` runs on ``args``: with ``-optimize`` and a ``sqlite:///`` ``--storage``, create
    the storage and the ``--study-name`` study (:func:`create_sqlite_study`). Other storages are left to rl-zoo3.

    :param args: rl-zoo3 ``train`` arguments
    """
    parser = argparse.ArgumentParser(add_help=False)  # the flags as rl-zoo3's train declares them
    parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    parser.add_argument("--storage")
    parser.add_argument("--study-name")
    known, _ = parser.parse_known_args(list(args))
    if known.optimize_hyperparameters and known.storage and known.storage.startswith("sqlite:"):
        create_sqlite_study(known.storage, known.study_name)


# ------------------------------------------------------------------------------------ registration
def register_with_rl_zoo3(override_ddpg: bool = True) -> None:
    """Register the registry's algorithms (RLAP-SOP and RLAP-MOP on their bases, the DDPG baseline), their
    samplers, converters and envs.

    Idempotent; affects the running process only. See the module docstring for what changes.

    :param override_ddpg: register :class:`sb3_rlap.DDPGBaseline` as ``ddpg`` (replacing SB3's
        ``DDPG``, with its sampler); ``False`` leaves rl-zoo3's ``ddpg`` untouched
    """
    try:
        import rl_zoo3
        import rl_zoo3.hyperparams_opt
    except ImportError as error:
        raise ImportError(
            f"sb3_rlap's rl-zoo3 integration needs rl-zoo3 and optuna: pip install 'sb3_rlap[experiments]' ({error})"
        ) from error

    register_envs()
    ours = {name: entry for name, entry in zoo_algorithms().items() if override_ddpg or name != "ddpg"}
    # In place: rl-zoo3's modules bind these very dicts (``from rl_zoo3.utils import ALGOS``).
    rl_zoo3.ALGOS.update({name: entry.cls for name, entry in ours.items()})
    rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER.update(
        {name: sampler for name, entry in ours.items() if (sampler := sampler_of(entry)) is not None}
    )
    rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER.update({name: convert_rlap_params for name in ours})


__all__ = [
    "algo_and_env",
    "create_sqlite_study",
    "default_config_file",
    "prepare_study",
    "register_with_rl_zoo3",
    "with_default_config",
]
