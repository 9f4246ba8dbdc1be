"""The per-process computations of one tick, free of any transport.

Each service process wraps exactly one node around the Zenoh transport; the one-process
reference loop (:mod:`services.local`) wires the same nodes through in-memory delay lines.
Because both run the same code on the same values (float64 survives the binary codec
exactly), a lockstep networked run reproduces the reference bit for bit.
"""

from services.nodes.master_control import MasterControlNode
from services.nodes.samples import ControllerOutput, PoseSample
from services.nodes.slave_control import SlaveControlNode

__all__ = ["ControllerOutput", "MasterControlNode", "PoseSample", "SlaveControlNode"]
