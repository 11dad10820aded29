"""The actor's pass over the planned states, kept out of its normalisation layers' running statistics.

In training mode a BatchNorm layer normalises by the statistics of the batch it is given and folds them into
its running statistics. The imitation term's planned states are a few states near the bounds, not a sample of
the replay buffer: normalised together with the minibatch, they would shift its statistics (and the actor's
``-Q`` term with them); alone, they would teach the running statistics a distribution the actor never acts on.
So the actor sees them with those layers in evaluation mode: normalised by the running statistics, as at
inference, and leaving them as they are (a layer that keeps none normalises them by their own). This also lets
a single planned state through, which BatchNorm refuses in training mode.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from torch import nn

#: The layers that normalise by the batch and keep running statistics (a lazy one becomes its BatchNorm on its
#: first call, before any statistics are kept).
_NORM_WITH_RUNNING_STATS = (
    nn.BatchNorm1d,
    nn.BatchNorm2d,
    nn.BatchNorm3d,
    nn.SyncBatchNorm,
    nn.InstanceNorm1d,
    nn.InstanceNorm2d,
    nn.InstanceNorm3d,
)


def has_batch_statistics(module: nn.Module) -> bool:
    """Whether ``module`` holds a layer whose output or running statistics depend on the rest of the batch."""
    return any(isinstance(layer, _NORM_WITH_RUNNING_STATS) for layer in module.modules())


@contextlib.contextmanager
def batch_statistics_frozen(module: nn.Module) -> Iterator[None]:
    """Inside the block, ``module``'s BatchNorm (and InstanceNorm) layers are in evaluation mode: they normalise by
    their running statistics and do not update them. The other layers (e.g. dropout) keep their mode; the layers
    switched are switched back on leaving.

    :param module: the network (e.g. the actor)
    """
    layers = [layer for layer in module.modules() if isinstance(layer, _NORM_WITH_RUNNING_STATS) and layer.training]
    for layer in layers:
        layer.train(False)
    try:
        yield
    finally:
        for layer in layers:
            layer.train(True)
