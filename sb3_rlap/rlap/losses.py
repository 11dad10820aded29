"""Losses are checked before their optimizer step, so that a NaN or inf never reaches the networks."""

from __future__ import annotations

import math

import torch as th


class NonFiniteLossError(RuntimeError, ValueError):
    """A loss became NaN or inf; raised before the optimizer step. (A ``ValueError`` too, so that
    rl-zoo3's tuning prunes such a trial instead of stopping the worker.)"""


def checked(name: str, loss: th.Tensor) -> float:
    """``loss`` as a float, raising :class:`NonFiniteLossError` if it is NaN or inf.

    :param name: what the loss is, for the message
    :param loss: a scalar loss
    """
    value = loss.item()
    if not math.isfinite(value):
        raise NonFiniteLossError(
            f"RLAP {name} is {value}: training stopped before the optimizer step so the networks are not "
            f"corrupted. Check the env for NaN/inf observations or rewards, or lower the learning rates."
        )
    return value
