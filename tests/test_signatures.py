"""Explicit constructors: every public algorithm lists its real arguments, typed, each documented once where it is
owned and shown whole in the class's own docstring."""

from __future__ import annotations

import inspect

import pytest
from stable_baselines3.common.base_class import BaseAlgorithm

import sb3_rlap
from sb3_rlap import RLAP_MOP
from sb3_rlap.common.composition import cited, documented_arguments, parameter_docs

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
def test_every_argument_is_documented_once_where_it_is_owned(cls: type) -> None:
    """Ours once: by the one class of this package that owns it, else by SB3; SB3 documents its own in each of
    its classes, and where a mixin of ours changes what an SB3 argument means (``learning_rate``), ours counts."""
    for name in _parameters(cls.__init__):
        documenting = [klass for klass in cls.__mro__[1:] if name in parameter_docs(klass.__doc__)]
        ours = [klass.__name__ for klass in documenting if klass.__module__.startswith("sb3_rlap")]
        assert len(ours) == 1 or (not ours and documenting), f"{cls.__name__}'s {name} is documented in {ours}"


@pytest.mark.parametrize("cls", ALGORITHMS, ids=lambda cls: cls.__name__)
def test_the_docstring_shows_every_argument_as_its_owner_writes_it(cls: type) -> None:
    # help(cls), the API pages and IDEs read cls.__doc__: one entry per argument, in the signature's order, each
    # the owner's own words.
    own = parameter_docs(cls.__doc__)
    assert list(own) == list(_parameters(cls.__init__))
    for name, text in own.items():
        owner = next(klass for klass in cls.__mro__[1:] if name in parameter_docs(klass.__doc__))
        assert text == cited(owner, parameter_docs(owner.__doc__)[name]), f"{cls.__name__}'s {name} is not its owner's"
    assert "critic's" in own["learning_rate"] and ("planning" in own or cls is sb3_rlap.DDPGBaseline)


def test_an_argument_nobody_documents_is_refused() -> None:
    class Undocumented:
        def __init__(self, mystery: int) -> None: ...

    with pytest.raises(TypeError, match="mystery is documented by none"):
        documented_arguments(Undocumented)


def test_rlap_mop_signature_shows_ddpgs_rlaps_and_mops_arguments() -> None:
    params = inspect.signature(RLAP_MOP).parameters
    assert {"learning_rate", "danger_fraction", "planner", "planner_kwargs", "actor_learning_rate"} <= set(params)
    assert params["learning_rate"].default == 1e-3 and params["planner"].default == "pymoo"
    assert params["danger_fraction"].kind is inspect.Parameter.KEYWORD_ONLY


@pytest.mark.parametrize("cls", ALGORITHMS, ids=lambda cls: cls.__name__)
def test_the_benchmark_finds_every_key(cls: type) -> None:
    from sb3_rlap.experiments.benchmark.settings import _init_parameters

    assert _init_parameters(cls) == set(_parameters(cls.__init__)) - {"policy", "env", "_init_setup_model"}
