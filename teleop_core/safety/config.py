"""The safety machine's configuration: watchdog, fade and ramp timings, hysteresis, the
engage and re-index tolerances, the slave's hold impedance.

Timings are in ticks (1 tick = 1 ms at the default 1 kHz); distances are in the common
frame (the slave's base frame, docs/mapping.md), in metres (``*_m``) or as the norm of the
vector part of the relative Euler parameters δε̂ of eq. (15) (``*_eps``, dimensionless,
≈ half the angle in radians for small angles).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt, model_validator

__all__ = ["SafetyConfig"]


class SafetyConfig(BaseModel):
    """Watchdog, ramps, hysteresis and tolerances (see the module docstring for units).

    * ``stale_ticks``: a peer pose older than this is stale (the watchdog).
    * ``fade_ticks``: the master's coupling fades from its gain to 0 over this (FADE,
      CLUTCH), slowly at first (``g0 (1 − (n/fade_ticks)²)``). 100: a 60 ms stall in contact
      (40 ticks of FADE) then keeps 84 % of the gain and the pushing operator's handle moves
      0.3-0.4 mm, within the re-index tolerance, so the push comes back (docs/faults.md §6).
    * ``ramp_ticks``: the coupling ramps from 0 to full over this at an engagement; a resumed
      master's gain climbs back at the same rate.
    * ``confirm_ticks``: an engaged master fades if the slave has not engaged by then.
    * ``recover_ticks``: the peer must be fresh for this many consecutive ticks before the
      master leaves FADE or the slave leaves HOLD (hysteresis). 20, as long as the watchdog
      waits before declaring it stale: twice the 9-10 fresh ticks seen between two HOLDs of
      one cluster of realtime delivery stalls, which it merges into one; it delays a
      re-engagement by 20 ms, well inside the 300 ms in which a short stall's push must be
      back (the library's stall scenarios: back after 203 ms).
    * ``engage_tolerance_m``/``_eps``: the slave engages only within this of the master (of
      zero error, or of the error it had when it entered HOLD).
    * ``reindex_tolerance_m``/``_eps``: after an outage the master keeps its mapping, and
      its coupling comes back from its current gain, unless its mapped pose moved more than
      this since it left ENGAGED; then it re-indexes onto the slave and ramps from 0. A kept
      mapping's step at re-engagement is this motion (plus the slave's drift in HOLD), so
      1 mm is the library's jump bound (``step_mm``), and 0.005 of δε̂ ≈ 0.6° is about 1 mm
      at 10 cm from the wrist. At most the engage tolerance, or the slave would refuse a
      kept mapping. In contact a 30-60 ms stall moves the handle 0.3-0.4 mm (kept), in free
      space the operator moves it 10-13 mm (re-indexed), in the 500 ms blackout 3 cm.
    * ``hold_bandwidth_rad_per_s``, ``hold_damping_ratio``: the slave's hold is a joint
      impedance of bandwidth ω and damping ratio ζ scaled by the diagonal of its inertia
      matrix at the hold configuration (``K_i = ω² M_ii``, ``D_i = 2ζω M_ii``), so that the
      light wrist joints are as well damped as the heavy shoulder and no gain exceeds what
      an explicit 1 kHz loop can stabilise.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    stale_ticks: PositiveInt = 20
    fade_ticks: PositiveInt = 100
    ramp_ticks: PositiveInt = 200
    confirm_ticks: PositiveInt = 500
    recover_ticks: int = Field(default=20, ge=1, le=1000)
    auto_engage: bool = True
    engage_tolerance_m: PositiveFloat = 0.005
    engage_tolerance_eps: PositiveFloat = 0.02
    reindex_tolerance_m: float = Field(default=0.001, gt=0.0, le=0.05)
    reindex_tolerance_eps: float = Field(default=0.005, gt=0.0, le=0.2)
    hold_bandwidth_rad_per_s: PositiveFloat = 20.0
    hold_damping_ratio: float = Field(default=0.8, ge=0.0)

    @model_validator(mode="after")
    def _reindex_within_engage(self) -> SafetyConfig:
        for unit in ("m", "eps"):
            reindex = getattr(self, f"reindex_tolerance_{unit}")
            engage = getattr(self, f"engage_tolerance_{unit}")
            if reindex > engage:
                raise ValueError(
                    f"reindex_tolerance_{unit}: {reindex} is more than engage_tolerance_"
                    f"{unit} ({engage}); the slave would not re-engage on a kept mapping")
        return self
