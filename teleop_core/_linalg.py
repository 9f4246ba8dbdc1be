"""Small fixed-size linear algebra for the hot path.

``np.cross`` costs about 15 µs a call on this project's reference machine (it is written
for broadcasting, not for 3-vectors); these explicit forms cost about 1-2 µs. They are
checked against ``np.cross`` in tests/core/test_linalg.py.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross3", "cross_rows"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` for two 3-vectors."""
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[0], b[1], b[2]
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_rows(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise ``A[i] × B[i]`` for (n, 3) arrays."""
    out = np.empty_like(A)
    out[:, 0] = A[:, 1] * B[:, 2] - A[:, 2] * B[:, 1]
    out[:, 1] = A[:, 2] * B[:, 0] - A[:, 0] * B[:, 2]
    out[:, 2] = A[:, 0] * B[:, 1] - A[:, 1] * B[:, 0]
    return out
