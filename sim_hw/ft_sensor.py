"""The slave's wrist force/torque sensor (the paper's JR3): contact wrench + noise + filter.

Measured quantity: the wrench **exerted by the environment on the tool** (everything distal
to the sensor: link 7 and its tool tip), ``[F; M]`` in the **base frame**, moments about the
**tool point** (the origin of link 7's frame, the tool frame of ``teleop_core``'s
``slave_arm()``). Pushing the tool against a wall in front of the arm (+x) reads F_x < 0.
Gravity and inertia of the tool are not in the reading (an ideally tared sensor).

Per physics step the contact forces of that step are summed over pybullet's contact points
(normal + both lateral friction components). ``getContactPoints`` is queried *unfiltered*:
when filtered by body pybullet swaps A and B and flips the normal but not the friction
directions; unfiltered, the force on body A is ``f_n n_B + f_1 d_1 + f_2 d_2`` in every case
(checked). The raw wrench is averaged over the physics steps of a control period, then
seeded Gaussian noise is added and an optional first-order low-pass applied, once per
control period. The noise sequence depends only on the seed and the number of samples since
the last reset: runs are reproducible.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["FTSensor", "FTSensorConfig", "contact_wrench", "sensed_contacts"]

#: Noise samples drawn at once (one generator call per this many control periods).
NOISE_BLOCK = 256


class FTSensorConfig(BaseModel):
    """Noise and filtering of the wrist sensor (JR3-like defaults)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    noise_std_n: float = Field(0.05, ge=0.0)
    noise_std_nm: float = Field(0.0025, ge=0.0)
    seed: int = 0
    lowpass_cutoff_hz: float | None = Field(None, gt=0.0)


class FTSensor:
    """Noise + low-pass of the sampled contact wrench (pure numpy, deterministic)."""

    def __init__(self, config: FTSensorConfig, sample_period_s: float) -> None:
        self.config = config
        self._std = np.array([config.noise_std_n] * 3 + [config.noise_std_nm] * 3)
        fc = config.lowpass_cutoff_hz
        self._alpha = 1.0 if fc is None else 1.0 - math.exp(-2.0 * math.pi * fc * sample_period_s)
        self.reset()

    def reset(self) -> None:
        """Restart the noise sequence from the seed and empty the filter."""
        self._rng = np.random.default_rng(self.config.seed)
        self._noise = np.empty((0, 6))
        self._next = 0
        self._y: np.ndarray | None = None

    def measure(self, raw_wrench: np.ndarray) -> np.ndarray:
        """One sample: ``raw`` + noise, through the low-pass (first sample initialises it).
        The noise is drawn ``NOISE_BLOCK`` samples at a time: the generator's stream is the
        same as one draw of 6 per sample, so the sequence does not depend on the block."""
        if self._next == len(self._noise):
            self._noise = self._std * self._rng.standard_normal((NOISE_BLOCK, 6))
            self._next = 0
        x = raw_wrench + self._noise[self._next]
        self._next += 1
        self._y = x if self._y is None else self._y + self._alpha * (x - self._y)
        return self._y.copy()


def sensed_contacts(contacts, body: int, links: frozenset[int]) -> list[tuple[float, tuple]]:
    """The contact points of ``contacts`` (``getContactPoints()``, unfiltered) that touch
    ``links`` of ``body`` from another body, each with the sign that makes its force the
    force on ``body``: ``[(sign, point), ...]``, empty without contact."""
    out = []
    for pt in contacts:
        if pt[1] == body and pt[3] in links and pt[2] != body:
            out.append((1.0, pt))
        elif pt[2] == body and pt[4] in links and pt[1] != body:
            out.append((-1.0, pt))
    return out


def contact_wrench(sensed: list[tuple[float, tuple]], point) -> np.ndarray:
    """Wrench ``[F; M]`` of the ``sensed`` contacts (:func:`sensed_contacts`), moments about
    ``point`` (3,): per contact ``f = sign (f_n n_B + f_1 d_1 + f_2 d_2)`` at its position on
    the sensed body, ``M = Σ (p − point) × f``. Plain float arithmetic on pybullet's tuples
    (the operations and their order are numpy's: the same bits, without an array per
    contact)."""
    fx = fy = fz = mx = my = mz = 0.0
    px, py, pz = point[0], point[1], point[2]
    for sign, pt in sensed:
        pos = pt[5] if sign > 0.0 else pt[6]
        n, d1, d2 = pt[7], pt[11], pt[13]
        fn, f1, f2 = pt[9], pt[10], pt[12]
        x = sign * (fn * n[0] + f1 * d1[0] + f2 * d2[0])
        y = sign * (fn * n[1] + f1 * d1[1] + f2 * d2[1])
        z = sign * (fn * n[2] + f1 * d1[2] + f2 * d2[2])
        rx, ry, rz = pos[0] - px, pos[1] - py, pos[2] - pz
        fx += x
        fy += y
        fz += z
        mx += ry * z - rz * y
        my += rz * x - rx * z
        mz += rx * y - ry * x
    return np.array([fx, fy, fz, mx, my, mz])
