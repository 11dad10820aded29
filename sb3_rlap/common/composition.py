"""How an algorithm class is put together from mixins and an SB3 algorithm: constructors that pass their
arguments on by name, docstrings that document each argument where it is owned, and the rule that the SB3
algorithm comes after every mixin."""

from __future__ import annotations

import inspect
import re
from typing import Any, TypeVar

from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

T = TypeVar("T")


def constructor_arguments(frame_locals: dict[str, Any]) -> dict[str, Any]:
    """A constructor's arguments, by name, from its ``locals()`` taken as its first statement, for
    ``super().__init__(**constructor_arguments(locals()))``: an explicit signature passed on whole.

    :param frame_locals: ``locals()`` of an ``__init__`` before it assigns anything
    """
    return {name: value for name, value in frame_locals.items() if name not in ("self", "__class__")}


def check_mixins_first(cls: type, component: type, example: str) -> None:
    """Refuse a class whose method resolution order puts an SB3 algorithm before a class of ``component``.

    Such a class builds, but the SB3 algorithm's ``__init__`` then receives the component's arguments and
    fails on the first of them (``DDPG.__init__() got an unexpected keyword argument ...``), and its methods
    shadow the component's.

    :param cls: the class being defined
    :param component: the mixin whose subclasses and parts (its bases up to ``OffPolicyAlgorithm``) must come first
    :param example: the rule with a correct class statement, for the message
    :raises TypeError: with the order the bases must take
    """
    parts = set(component.__mro__) - set(OffPolicyAlgorithm.__mro__)
    mro = cls.__mro__
    ours = [i for i, klass in enumerate(mro) if klass in parts or issubclass(klass, component)]
    theirs = [i for i, klass in enumerate(mro) if issubclass(klass, OffPolicyAlgorithm) and i not in ours]
    if ours and theirs and theirs[0] < ours[-1]:
        shadowed = mro[next(i for i in ours if i > theirs[0])]
        bases = [base for base in cls.__bases__ if issubclass(base, component) or base in parts]
        bases += [base for base in cls.__bases__ if base not in bases]
        raise TypeError(
            f"{cls.__name__} lists its bases so that the SB3 algorithm {mro[theirs[0]].__name__} comes before "
            f"{shadowed.__name__}, whose arguments it would then receive. Put the SB3 algorithm after every "
            f"{component.__name__} class: class {cls.__name__}({', '.join(base.__name__ for base in bases)}) "
            f"({example})."
        )


_PARAM = re.compile(r"^(?P<indent>\s*):param (?P<name>\w+):(?P<text>.*)$")
_FOREIGN_REFERENCE = re.compile(r":ref:`([^`<]+)`")


def parameter_docs(doc: str | None) -> dict[str, str]:
    """The ``:param name: text`` entries of a docstring, their continuation lines joined with newlines."""
    entries: dict[str, list[str]] = {}
    current: list[str] | None = None
    indent = 0
    for line in inspect.cleandoc(doc or "").splitlines():
        match = _PARAM.match(line)
        if match:
            current = entries.setdefault(match["name"], [match["text"].strip()])
            indent = len(match["indent"])
        elif current is not None and line.strip() and len(line) - len(line.lstrip()) > indent:
            current.append(line.strip())
        else:
            current = None
    return {name: "\n    ".join(lines) for name, lines in entries.items()}


def cited(owner: type, text: str) -> str:
    """``owner``'s documentation of an argument as this package's docstrings show it: another project's
    cross-references (``:ref:`label```) name labels of that project's documentation, so they become plain names."""
    if owner.__module__.startswith("sb3_rlap"):
        return text
    return _FOREIGN_REFERENCE.sub(rf"``\1`` in {owner.__module__.split('.')[0]}'s documentation", text)


def documented_arguments(cls: type[T]) -> type[T]:
    """Class decorator: append to ``cls``'s docstring one ``:param:`` entry per argument of its constructor, in
    the signature's order, each written where the argument is owned: the nearest class in the method resolution
    order that documents it (a mixin of this package before the SB3 algorithm, then SB3's own classes), so
    ``help(cls)``, the API pages and IDEs show the whole contract with every entry written once.

    :raises TypeError: an argument no class documents
    """
    sources = [(klass, parameter_docs(klass.__doc__)) for klass in cls.__mro__[1:]]
    entries = []
    for name in inspect.signature(cls.__init__).parameters:
        if name == "self":
            continue
        owners = [(klass, docs[name]) for klass, docs in sources if name in docs]
        if not owners:
            raise TypeError(f"{cls.__name__}'s argument {name} is documented by none of its bases: add its :param:")
        entries.append(f":param {name}: {cited(*owners[0])}")
    cls.__doc__ = inspect.cleandoc(cls.__doc__ or "") + "\n\n" + "\n".join(entries) + "\n"
    return cls
