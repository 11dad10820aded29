"""Warnings that name the user's line: the first frame outside this package and Stable-Baselines3."""

from __future__ import annotations

import inspect
import os
import warnings

import stable_baselines3

#: Frames in these folders are the library's; a warning skips them to reach the call that started the work
#: (``model.learn(...)`` in the user's script or test, or rl-zoo3's trainer).
LIBRARY_FOLDERS = tuple(
    folder + os.sep
    for folder in (
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
        os.path.dirname(os.path.abspath(stable_baselines3.__file__)),
    )
)


def _is_library(filename: str) -> bool:
    return os.path.abspath(filename).startswith(LIBRARY_FOLDERS)


def warn_at_caller(message: str, category: type[Warning] = RuntimeWarning) -> None:
    """``warnings.warn`` at the first frame outside ``sb3_rlap`` and ``stable_baselines3`` (Python 3.12's
    ``skip_file_prefixes``, for 3.10 and 3.11 too): the warning's file and line are the user's call, however
    deep in the library (and however the base algorithm's ``learn()`` chain is nested) it is raised.

    :param message: the warning's text
    :param category: the warning's class
    """
    here = inspect.currentframe()
    assert here is not None and here.f_back is not None  # CPython keeps frames
    frame = here.f_back
    level = 2  # warnings.warn's stacklevel of ``frame``: 1 would be this function
    while frame.f_back is not None and _is_library(frame.f_code.co_filename):
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)
