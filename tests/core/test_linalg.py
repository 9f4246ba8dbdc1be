"""The hot-path cross products equal numpy's."""

import numpy as np

from teleop_core._linalg import cross3, cross_rows


def test_cross3_and_cross_rows_equal_numpy():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=1e-15, atol=1e-15)
        A, B = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
        np.testing.assert_allclose(cross_rows(A, B), np.cross(A, B), rtol=1e-15, atol=1e-15)
