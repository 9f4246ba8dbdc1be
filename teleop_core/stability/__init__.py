"""Stability measures of the paper: the Liapunov function (eqs. 46, 59-63), the mean
eigenvalue of the linearised slave (eqs. 34-35) and the describing-function limit-cycle
check of the single master joint with the preload function (Fig. 5, eqs. 64-65).

Gains are accepted as 1-D arrays (the diagonal, as in eqs. 18-19 and 29-30) or full matrices.
"""

from teleop_core.stability.describing import (
    LimitCycleResult,
    coulomb_describing_function,
    limit_cycle_check,
    plf_describing_function,
    preload_describing_function,
)
from teleop_core.stability.eigen import linearised_slave, mean_eigenvalue
from teleop_core.stability.lyapunov import LyapunovTerms, lyapunov, lyapunov_rate

__all__ = [
    "LimitCycleResult",
    "LyapunovTerms",
    "coulomb_describing_function",
    "limit_cycle_check",
    "linearised_slave",
    "lyapunov",
    "lyapunov_rate",
    "mean_eigenvalue",
    "plf_describing_function",
    "preload_describing_function",
]
