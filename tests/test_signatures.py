"""Explicit constructors: every public algorithm lists its real arguments, typed, each documented once."""

from __future__ import annotations

import inspect
import re

import pytest
from stable_baselines3.common.base_class import BaseAlgorithm

import sb3_rlap
from sb3_rlap import RLAP_MOP

PUBLIC = [getattr(sb3_rlap, name) for name in sb3_rlap.__all__]
ALGORITHMS = [cls for cls in PUBLIC if isinstance(cls, type) and issubclass(cls, BaseAlgorithm)]


def _parameters(function) -> dict[str, inspect.Parameter]:
    params = dict(inspect.signature(function).parameters)
    params.pop("self", None)
    return params


def _sb3_algorithm(cls: type) -> type:
    """The SB3 algorithm a class is built on (the first SB3 class in its MRO)."""
    return next(klass for klass in cls.__mro__ if klass.__module__.startswith("stable_baselines3"))


def _declared(cls: type) -> dict[str, inspect.Parameter]:
    """Every named argument the classes after ``cls`` in its MRO take, each from the nearest that names it."""
    declared: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__[1:]:
        if "__init__" in vars(klass):
            for name, param in _parameters(klass.__init__).items():
                if param.kind not in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
                    declared.setdefault(name, param)
        if klass is _sb3_algorithm(cls):
            return declared
    raise AssertionError(f"{cls.__name__} has no SB3 algorithm")


@pytest.mark.parametrize("cls", ALGORITHMS, ids=lambda cls: cls.__name__)
def test_every_argument_is_named_typed_and_as_its_owner_declares_it(cls: type) -> None:
    params = _parameters(cls.__init__)
    assert not [p for p in params.values() if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    assert all(p.annotation is not inspect.Parameter.empty for p in params.values())
    declared = _declared(cls)
    assert params.keys() == declared.keys()  # nothing a base takes is missing, nothing is extra
    assert {name: p.default for name, p in params.items()} == {name: p.default for name, p in declared.items()}
    base = _parameters(_sb3_algorithm(cls).__init__)
    assert list(params)[: len(base) - 1] == list(base)[:-1]  # SB3's arguments first, in SB3's order


@pytest.mark.parametrize("cls", ALGORITHMS, ids=lambda cls: cls.__name__)
def test_every_argument_is_documented_once(cls: type) -> None:
    """Ours once (SB3 documents its own in each of its classes, so by SB3 where we add nothing to say)."""
    for name in _parameters(cls.__init__):
        documenting = [klass for klass in cls.__mro__ if re.search(rf":param {name}:", klass.__doc__ or "")]
        ours = [klass.__name__ for klass in documenting if klass.__module__.startswith("sb3_rlap")]
        assert len(ours) == 1 or (not ours and documenting), f"{cls.__name__}'s {name} is documented in {ours}"


def test_rlap_mop_signature_shows_ddpgs_rlaps_and_mops_arguments() -> None:
    params = inspect.signature(RLAP_MOP).parameters
    assert {"learning_rate", "danger_fraction", "selection", "planner_class", "actor_learning_rate"} <= set(params)
    assert params["learning_rate"].default == 1e-3 and params["selection"].default == "q_then_primary"
    assert params["danger_fraction"].kind is inspect.Parameter.KEYWORD_ONLY


@pytest.mark.parametrize("cls", ALGORITHMS, ids=lambda cls: cls.__name__)
def test_the_benchmark_finds_every_key(cls: type) -> None:
    from sb3_rlap.experiments.benchmark.settings import _init_parameters

    assert _init_parameters(cls) == set(_parameters(cls.__init__)) - {"policy", "env", "_init_setup_model"}
