"""A tool pose with its twist: the value each side publishes for its peer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core._validate import as_array, as_unit_quaternion

__all__ = ["PoseTwist"]


@dataclass(frozen=True)
class PoseTwist:
    """Tool position (m), Euler parameters (scalar-last), linear (m/s) and angular (rad/s,
    base frame) velocity."""

    position_m: np.ndarray
    eps: np.ndarray
    linear_m_per_s: np.ndarray
    angular_rad_per_s: np.ndarray

    @staticmethod
    def checked(position_m: ArrayLike, eps: ArrayLike, linear_m_per_s: ArrayLike,
                angular_rad_per_s: ArrayLike) -> PoseTwist:
        """Build from untrusted input: shapes, finiteness and a unit quaternion enforced."""
        return PoseTwist(
            as_array("position_m", position_m, (3,)),
            as_unit_quaternion("eps", eps),
            as_array("linear_m_per_s", linear_m_per_s, (3,)),
            as_array("angular_rad_per_s", angular_rad_per_s, (3,)),
        )
