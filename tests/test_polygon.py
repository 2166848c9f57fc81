"""Simple-polygon validation: orientation, degenerate and self-intersecting input."""

from __future__ import annotations

import numpy as np
import pytest

from planner import InputError
from planner.problem.polygon import is_convex, point_in_polygon, polygon_area, validate_polygon

SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]


def test_counter_clockwise_and_closing_vertex_dropped():
    ccw = validate_polygon(SQUARE)
    np.testing.assert_array_equal(ccw, np.array(SQUARE))
    cw_closed = validate_polygon([*SQUARE[::-1], SQUARE[-1]])
    assert cw_closed.shape == (4, 2)
    assert polygon_area(cw_closed) == pytest.approx(1.0, abs=1e-12)


def test_area_convexity_and_containment():
    ell = validate_polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    assert polygon_area(ell) == pytest.approx(3.0, abs=1e-12)
    assert not is_convex(ell)
    assert is_convex(validate_polygon(SQUARE))
    assert point_in_polygon((0.5, 1.5), ell)
    assert not point_in_polygon((1.5, 1.5), ell)
    assert point_in_polygon((2.0, 0.5), ell)  # on the boundary counts as inside


@pytest.mark.parametrize(
    ("points", "words"),
    [
        ([(0, 0), (1, 1), (1, 0), (0, 1)], "self-intersecting polygon: edge 0-1 meets edge 2-3"),
        ([(0, 0), (2, 0), (2, 1), (1, 1), (1, -1), (0, 1)], "self-intersecting"),
        ([(0, 0), (1, 0), (1, 1), (1, 0.5)], "self-intersecting"),  # a spike back along an edge
        ([(0, 0), (1, 0)], "at least 3 distinct [x, y] vertices, got 2"),
        ([(0, 0), (1, 0), (0, 0)], "at least 3 distinct [x, y] vertices, got 2"),
        ([(0, 0), (1, 0), (2, 0)], "degenerate polygon: area 0"),
        ([(0, 0), (1, 0), (1, 0), (0, 1)], "vertices 1 and 2 coincide"),
        ([(0, 0), (0.001, 0), (0, 0.001)], "below 1e-06 m^2"),
        ([(0, 0), (1, float("nan")), (0, 1)], "finite"),
        ([0, 1, 2], "a list of [x, y] points"),
    ],
)
def test_rejected(points, words):
    with pytest.raises(InputError) as info:
        validate_polygon(points)
    assert words in str(info.value)
