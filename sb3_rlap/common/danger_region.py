"""The dangerous region: where RLAP's decision module hands the action to the planner."""

from __future__ import annotations

import numpy as np


def validate_state_bounds(state_bounds: np.ndarray | list, obs_dim: int) -> np.ndarray:
    """Check and return ``state_bounds`` as a float ``(2, obs_dim)`` array of low/high.

    :raises ValueError: wrong shape, NaN, ``low > high``, or no bounded dimension at all
    """
    bounds = np.asarray(state_bounds, dtype=np.float64)
    if bounds.shape != (2, obs_dim):
        raise ValueError(
            f"state_bounds must have shape (2, obs_dim) = (2, {obs_dim}) (row 0 low, row 1 high, +-inf for "
            f"unbounded dimensions), got shape {bounds.shape}"
        )
    if np.isnan(bounds).any():
        raise ValueError("state_bounds must not contain NaN; use -inf/+inf for unbounded dimensions")
    if (bounds[0] > bounds[1]).any():
        bad = np.flatnonzero(bounds[0] > bounds[1]).tolist()
        raise ValueError(f"state_bounds low > high in dimensions {bad}: row 0 must hold the lows, row 1 the highs")
    if not np.isfinite(bounds).all(axis=0).any():
        raise ValueError(
            "state_bounds has no bounded dimension, so the planner could never be called: give finite low/high "
            "for the dimensions whose crossing ends the episode"
        )
    return bounds


class DangerRegion:
    """``|s_i - c_i| > fraction * half_width_i`` for some bounded dimension ``i`` (SPEC section 1).

    Dimensions with an infinite low or high never trigger planning.

    :param state_bounds: ``(2, obs_dim)`` low/high, checked by :func:`validate_state_bounds`
    :param fraction: the danger fraction in ``(0, 1]``
    :param obs_dim: the observation size the bounds must match (default: theirs)
    """

    def __init__(self, state_bounds: np.ndarray | list, fraction: float, obs_dim: int | None = None) -> None:
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"danger_fraction must be in (0, 1], got {fraction}")
        bounds = validate_state_bounds(state_bounds, np.shape(state_bounds)[-1] if obs_dim is None else obs_dim)
        self.bounds = bounds
        self.bounded = np.isfinite(bounds).all(axis=0)
        low, high = np.where(self.bounded, bounds, 0.0)
        self.center = (low + high) / 2.0
        self.threshold = np.where(self.bounded, fraction * (high - low) / 2.0, np.inf)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Boolean mask ``(n_envs,)``: which raw observations ``(n_envs, obs_dim)`` are in danger.

        An observation with NaN or inf anywhere counts as in danger, so that it reaches the
        planner's fallback (and its count) instead of slipping through as safe.
        """
        obs = np.asarray(obs, dtype=np.float64)
        return (np.abs(obs - self.center) > self.threshold).any(axis=-1) | ~np.isfinite(obs).all(axis=-1)
