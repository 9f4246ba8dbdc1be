"""Controller gains as validated models (eqs. 18-19, 29-30) and the stability relation.

All gain matrices of the paper are diagonal; they are given here as their diagonals, one
field per physical block so that units are explicit. The Lyapunov proof (eqs. 46-63) needs

    K_pm = α K_ps,   K_vm = α K_vs,   K_elb = α K_pselb,   α > 0.

:class:`CouplingGains` derives the master gains from the slave gains and ``alpha`` by
default; master gains given explicitly must satisfy the relation unless
``allow_unstable_gains`` is set, which is then a deliberate, visible choice.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

__all__ = ["CartesianGains", "CouplingGains"]

Vec3Pos = Annotated[tuple[PositiveFloat, PositiveFloat, PositiveFloat], Field()]
Vec3NonNeg = Annotated[
    tuple[Annotated[float, Field(ge=0.0)], Annotated[float, Field(ge=0.0)],
          Annotated[float, Field(ge=0.0)]],
    Field(),
]


class CartesianGains(BaseModel):
    """Diagonal Cartesian stiffness and damping: position block, then the δε̂ block.

    The orientation stiffness multiplies δε̂ (dimensionless, ≈ θ/2 for small angles), so a
    stiffness of ``k`` N·m gives a restoring torque of about ``k θ / 2`` N·m.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    stiffness_n_per_m: Vec3Pos = (2000.0, 2000.0, 2000.0)
    stiffness_nm: Vec3Pos = (200.0, 200.0, 200.0)
    damping_n_s_per_m: Vec3NonNeg = (40.0, 40.0, 40.0)
    damping_nm_s: Vec3NonNeg = (3.0, 3.0, 3.0)

    @property
    def kp(self) -> np.ndarray:
        """Diagonal of K_p (6,)."""
        return np.array(self.stiffness_n_per_m + self.stiffness_nm)

    @property
    def kv(self) -> np.ndarray:
        """Diagonal of K_v (6,)."""
        return np.array(self.damping_n_s_per_m + self.damping_nm_s)

    def scaled(self, alpha: float) -> CartesianGains:
        """These gains multiplied by ``alpha``."""
        return CartesianGains(
            stiffness_n_per_m=tuple(alpha * k for k in self.stiffness_n_per_m),
            stiffness_nm=tuple(alpha * k for k in self.stiffness_nm),
            damping_n_s_per_m=tuple(alpha * k for k in self.damping_n_s_per_m),
            damping_nm_s=tuple(alpha * k for k in self.damping_nm_s),
        )


class CouplingGains(BaseModel):
    """Gains of both stiffness controllers and of the slave's redundancy term (eq. 28)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    alpha: PositiveFloat = 0.25
    slave: CartesianGains = CartesianGains()
    master: CartesianGains | None = None
    elbow_stiffness_n_per_m: Vec3NonNeg = (0.0, 400.0, 0.0)
    joint_damping_nm_s_per_rad: Annotated[float, Field(ge=0.0)] = 0.5
    allow_unstable_gains: bool = False

    @model_validator(mode="after")
    def _check_stability_relation(self) -> CouplingGains:
        if self.master is None or self.allow_unstable_gains:
            return self
        expected = self.slave.scaled(self.alpha)
        for name in ("kp", "kv"):
            got, want = getattr(self.master, name), getattr(expected, name)
            if not np.allclose(got, want, rtol=1e-9, atol=0.0):
                raise ValueError(
                    f"master: gains violate the stability relation K_{name[1]}m = alpha "
                    f"K_{name[1]}s (eqs. 55-63): got {got.tolist()}, expected "
                    f"{want.tolist()} for alpha={self.alpha}; set allow_unstable_gains=true "
                    f"to run with them anyway"
                )
        return self

    @property
    def master_gains(self) -> CartesianGains:
        """K_pm, K_vm: given, or α times the slave gains."""
        return self.master if self.master is not None else self.slave.scaled(self.alpha)

    @property
    def k_elb(self) -> np.ndarray:
        """Diagonal of K_pselb (3,), positive semi-definite (a zero entry frees that axis)."""
        return np.array(self.elbow_stiffness_n_per_m)
