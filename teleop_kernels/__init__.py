"""Compiled twins of teleop_core's per-tick functions (numba), for the services' hot path.

teleop_core stays the readable numpy reference (and imports nothing but numpy and
pydantic); here the same formulas run as one compiled call per tick, agreeing with the
reference to round-off (tests/core/test_kernels.py). ``services.nodes.build`` builds controllers
that use them (:mod:`teleop_kernels.controllers`); the reference loop and every service use
the same factories, so lockstep stays bit for bit equal between them.
"""
