"""teleop_core: the mathematics of the paper, pure numpy (and pydantic for schemas).

No Zenoh, no pybullet, no Rerun, no file I/O. Every other layer builds on this package.
Convention summary (see docs/conventions.md): quaternions scalar-last ``[ε1, ε2, ε3, ε4]``,
twists ``[v; ω]`` with ω in the base frame, SI units, frames in names (``T_base_tool``).
"""

__version__ = "0.1.0"
