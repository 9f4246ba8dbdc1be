"""sim_hw: pybullet worlds that behave like the hardware of both sites.

Knows nothing of the network: services wrap these classes unchanged.
"""

from sim_hw.quiet import c_output_silenced

with c_output_silenced():  # its "pybullet build time" banner, printed on import
    import pybullet  # noqa: F401
