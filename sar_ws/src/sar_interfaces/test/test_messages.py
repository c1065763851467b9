"""sar_common.messages helpers that build message fields."""

import numpy as np
from geometry_msgs.msg import Point

from sar_common.messages import xy_to_points


def test_xy_to_points_equals_the_constructed_points():
    xy = np.array([[0.5, -1.25], [3.0, 2.0], [-7.125, 0.0]])
    pts = xy_to_points(xy)
    assert pts == [Point(x=float(x), y=float(y), z=0.0) for x, y in xy]
    assert all(type(p.x) is float and p.z == 0.0 for p in pts)


def test_xy_to_points_takes_pairs_and_empty_input():
    assert xy_to_points([(1, 2)]) == [Point(x=1.0, y=2.0)]
    assert xy_to_points(np.zeros((0, 2))) == []
