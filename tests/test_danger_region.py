"""The dangerous region: which observations plan, with bounded and unbounded dimensions."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_rlap.common.danger_region import DangerRegion, validate_state_bounds

INF = np.inf
BOUNDS = np.array([[-0.3, -INF, -0.8, -INF], [0.3, INF, 0.8, INF]])


def test_bounded_dimensions_trigger_at_the_fraction():
    region = DangerRegion(BOUNDS, 0.8)
    obs = np.array(
        [
            [0.0, 0.0, 0.0, 0.0],  # centre
            [0.23, 0.0, 0.0, 0.0],  # theta just inside 0.24
            [0.25, 0.0, 0.0, 0.0],  # theta beyond 0.8 * 0.3
            [0.0, 0.0, -0.65, 0.0],  # x beyond 0.8 * 0.8
            [0.0, 1e6, 0.0, -1e6],  # unbounded dimensions never trigger
        ]
    )
    assert region(obs).tolist() == [False, False, True, True, False]


def test_asymmetric_bounds_use_their_centre():
    region = DangerRegion(np.array([[1.0, -INF], [3.0, INF]]), 0.5)  # centre 2, half-width 1
    assert region(np.array([[2.4, 0.0], [2.6, 0.0], [1.4, 0.0]])).tolist() == [False, True, True]


def test_half_bounded_dimension_is_unbounded():
    region = DangerRegion(np.array([[0.0, -1.0], [INF, 1.0]]), 0.9)
    assert region(np.array([[1e9, 0.0], [0.0, 0.95]])).tolist() == [False, True]


@pytest.mark.parametrize(
    ("bounds", "message"),
    [
        (np.zeros((3, 4)), "shape"),
        (np.array([[0.3, -INF, -0.8, -INF], [-0.3, INF, 0.8, INF]]), "low > high"),
        (np.array([[-INF] * 4, [INF] * 4]), "no bounded dimension"),
        (np.array([[np.nan, -INF, -0.8, -INF], [0.3, INF, 0.8, INF]]), "NaN"),
    ],
)
def test_bad_bounds_are_rejected(bounds, message):
    with pytest.raises(ValueError, match=message):
        validate_state_bounds(bounds, 4)


@pytest.mark.parametrize("fraction", [0.0, -0.1, 1.5])
def test_fraction_outside_unit_interval_is_rejected(fraction):
    with pytest.raises(ValueError, match="danger_fraction"):
        DangerRegion(BOUNDS, fraction)
