"""The dangerous region: where RLAP's decision module hands the action to the planner."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: ``obs (n, obs_dim) -> (n, k)``: bounded features of the raw observation (the palpation's force, say).
FeatureFunction = Callable[[np.ndarray], np.ndarray]


def validate_state_bounds(
    state_bounds: np.ndarray | list, obs_dim: int, name: str = "state_bounds", require_bounded: bool = True
) -> np.ndarray:
    """Check and return ``state_bounds`` as a float ``(2, obs_dim)`` array of low/high.

    :param name: what the bounds are called in the errors (``feature_bounds`` for features)
    :param require_bounded: refuse bounds with no finite dimension
    :raises ValueError: wrong shape, NaN, ``low > high``, or no bounded dimension at all
    """
    bounds = np.asarray(state_bounds, dtype=np.float64)
    if bounds.shape != (2, obs_dim):
        raise ValueError(
            f"{name} must have shape (2, {'obs_dim' if name == 'state_bounds' else 'k'}) = (2, {obs_dim}) (row 0 low, "
            "row 1 high, +-inf for "
            f"unbounded dimensions), got shape {bounds.shape}"
        )
    if np.isnan(bounds).any():
        raise ValueError(f"{name} must not contain NaN; use -inf/+inf for unbounded dimensions")
    if (bounds[0] > bounds[1]).any():
        bad = np.flatnonzero(bounds[0] > bounds[1]).tolist()
        raise ValueError(f"{name} low > high in dimensions {bad}: row 0 must hold the lows, row 1 the highs")
    if require_bounded and not np.isfinite(bounds).all(axis=0).any():
        raise ValueError(
            "state_bounds has no bounded dimension, so the planner could never be called: give finite low/high "
            "for the dimensions whose crossing ends the episode"
        )
    return bounds


def check_features(features: FeatureFunction, feature_bounds: np.ndarray | list, obs_dim: int) -> np.ndarray:
    """Check a feature function against its bounds on two probe observations; return the bounds ``(2, k)``.

    :raises ValueError: bounds that are not ``(2, k)``, NaN, ``low > high``; a function that is not callable,
        raises, or does not return ``(n, k)`` for ``n`` observations
    """
    if not callable(features):
        raise ValueError(f"danger_features must be a function obs (n, {obs_dim}) -> (n, k), got {features!r}")
    bounds = np.asarray(feature_bounds, dtype=np.float64)
    if bounds.ndim != 2 or bounds.shape[0] != 2:
        raise ValueError(f"feature_bounds must have shape (2, k) (row 0 low, row 1 high), got shape {bounds.shape}")
    bounds = validate_state_bounds(bounds, bounds.shape[1], "feature_bounds", require_bounded=False)
    probe = np.zeros((2, obs_dim))
    try:
        values = np.asarray(features(probe))
    except Exception as error:
        raise ValueError(
            f"danger_features failed on a batch of observations of shape (2, {obs_dim}) ({type(error).__name__}: "
            f"{error}): it must take raw observations (n, obs_dim) and return (n, k), vectorised over n"
        ) from error
    if values.shape != (2, bounds.shape[1]):
        raise ValueError(
            f"danger_features returned shape {values.shape} for observations of shape (2, {obs_dim}); with "
            f"feature_bounds of shape {bounds.shape} it must return (2, {bounds.shape[1]})"
        )
    return bounds


class _BoundCheck:
    """``|v_i - c_i| > fraction * half_width_i`` for some bounded column ``i`` of ``v``."""

    def __init__(self, bounds: np.ndarray, fraction: float) -> None:
        bounded = np.isfinite(bounds).all(axis=0)
        low, high = np.where(bounded, bounds, 0.0)
        self.center = (low + high) / 2.0
        self.threshold = np.where(bounded, fraction * (high - low) / 2.0, np.inf)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        return (np.abs(values - self.center) > self.threshold).any(axis=-1)


class DangerRegion:
    """In danger: ``|s_i - c_i| > fraction * half_width_i`` for some bounded state dimension ``i``, or the
    same for some bounded feature ``f_j(s)`` (functions of the raw observation with their own bounds, as
    the palpation's force and normal distance: the quantities whose crossing ends the episode).

    Dimensions and features with an infinite low or high never trigger planning.

    :param state_bounds: ``(2, obs_dim)`` low/high, checked by :func:`validate_state_bounds`; may be ``None``
        where features are given
    :param fraction: the danger fraction in ``(0, 1]``
    :param obs_dim: the observation size the bounds must match (default: theirs)
    :param features: ``obs (n, obs_dim) -> (n, k)``, vectorised (see :func:`check_features`)
    :param feature_bounds: ``(2, k)`` low/high of the features
    """

    def __init__(
        self,
        state_bounds: np.ndarray | list | None,
        fraction: float,
        obs_dim: int | None = None,
        features: FeatureFunction | None = None,
        feature_bounds: np.ndarray | list | None = None,
    ) -> None:
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"danger_fraction must be in (0, 1], got {fraction}")
        if (features is None) != (feature_bounds is None):
            raise ValueError("danger_features and feature_bounds come together: pass both or neither")
        if obs_dim is None:
            obs_dim = int(np.shape(state_bounds)[-1])  # type: ignore[arg-type]
        self.features = features
        self.feature_bounds = None if features is None else check_features(features, feature_bounds, obs_dim)  # type: ignore[arg-type]
        has_features = self.feature_bounds is not None and np.isfinite(self.feature_bounds).all(axis=0).any()
        if state_bounds is None:
            if not has_features:
                raise ValueError(
                    "no bounds for the dangerous region: pass state_bounds (2, obs_dim), or danger_features with "
                    "finite feature_bounds"
                )
            state_bounds = np.full((2, obs_dim), np.inf) * np.array([[-1.0], [1.0]])
        self.bounds = validate_state_bounds(state_bounds, obs_dim, require_bounded=not has_features)
        self.bounded = np.isfinite(self.bounds).all(axis=0)
        self._state_check = _BoundCheck(self.bounds, fraction)
        self._feature_check = None if self.feature_bounds is None else _BoundCheck(self.feature_bounds, fraction)

    @property
    def center(self) -> np.ndarray:
        return self._state_check.center

    @property
    def threshold(self) -> np.ndarray:
        return self._state_check.threshold

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Boolean mask ``(n_envs,)``: which raw observations ``(n_envs, obs_dim)`` are in danger.

        An observation with NaN or inf anywhere (or a NaN feature) counts as in danger, so that it reaches
        the planner's fallback (and its count) instead of slipping through as safe.
        """
        obs = np.asarray(obs, dtype=np.float64)
        danger = self._state_check(obs) | ~np.isfinite(obs).all(axis=-1)
        if self._feature_check is not None:
            assert self.features is not None
            values = np.asarray(self.features(obs.reshape(-1, obs.shape[-1])), dtype=np.float64)
            danger |= (self._feature_check(values) | np.isnan(values).any(axis=-1)).reshape(danger.shape)
        return danger
