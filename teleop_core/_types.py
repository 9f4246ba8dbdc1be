"""Array type aliases for annotations (numpy's typing; no runtime behaviour)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["ArrayLike", "FloatArray"]

#: A float64 array of any shape (the shapes are in the docstrings, as in docs/conventions.md).
FloatArray = npt.NDArray[np.float64]
#: Anything ``np.asarray(x, dtype=float)`` accepts: a public function's array input.
ArrayLike = npt.ArrayLike
