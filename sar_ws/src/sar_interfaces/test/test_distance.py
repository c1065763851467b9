"""The exact distance transform is exact and the same on every call (OpenCV's is not)."""

import numpy as np
from scipy.ndimage import distance_transform_edt

from sar_common.distance import euclidean_distance


def test_exact_and_repeatable_on_the_shapes_opencv_gets_wrong():
    rng = np.random.default_rng(1)
    for _ in range(12):
        h, w = (int(v) for v in rng.integers(50, 400, 2))
        free = rng.random((h, w)) > rng.uniform(0.01, 0.5)
        first = euclidean_distance(free)
        assert first.dtype == np.float32
        np.testing.assert_array_equal(first, distance_transform_edt(free).astype(np.float32))
        for _ in range(3):
            np.testing.assert_array_equal(euclidean_distance(free), first)
