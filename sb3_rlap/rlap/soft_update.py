"""Polyak averaging of target networks in two fused steps (SB3's ``polyak_update`` loops over the tensors)."""

from __future__ import annotations

import torch as th


class SoftUpdate:
    """Polyak averaging of target networks, as SB3's ``polyak_update`` (bitwise the same result), on
    parameter lists gathered once and with one fused multiply and one fused add for all of them.

    :param pairs: ``(network, target network)`` pairs
    """

    def __init__(self, *pairs: tuple[th.nn.Module, th.nn.Module]) -> None:
        self.sources: list[th.Tensor] = [p for source, _ in pairs for p in source.parameters()]
        self.targets: list[th.Tensor] = [p for _, target in pairs for p in target.parameters()]
        if len(self.sources) != len(self.targets):
            raise ValueError("a network and its target must have the same parameters")

    @th.no_grad()
    def __call__(self, tau: float) -> None:
        th._foreach_mul_(self.targets, 1.0 - tau)
        th._foreach_add_(self.targets, self.sources, alpha=tau)
