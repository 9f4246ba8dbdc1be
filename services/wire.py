"""Node values ↔ wire messages, and per-stream publishers that number their messages.

The loops send the hot-path messages as bytes packed straight from their values
(``*_bytes``: :mod:`teleop_wire.packers`, no model per message); the ``*_msg`` functions
build the same messages as models (:func:`teleop_wire.header.construct`, no pydantic
re-validation: the values come from our own nodes and every receiver checks them). Every
stream has its own ``seq`` starting at 1 and its sender's id.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from services.nodes.samples import PoseSample
from teleop_core.control import PoseTwist
from teleop_core.control.joint_impedance import JointImpedance
from teleop_wire import (
    SCHEMA_VERSION,
    JointState,
    JointStateFlags,
    MessageBase,
    PeerCommand,
    PeerPose,
    SafetyState,
    TorqueCommand,
    TorqueMode,
    encode,
)
from teleop_wire.header import construct
from teleop_wire.packers import JointStatePacker, PeerPosePacker, TorqueCommandPacker

__all__ = ["StreamPublisher", "joint_state_bytes", "joint_state_msg", "pose_bytes", "pose_msg",
           "sample_of", "torque_bytes", "torque_msg"]

_ZERO6 = np.zeros(6)


class StreamPublisher:
    """Numbers, stamps, encodes and puts the messages of one stream."""

    def __init__(self, publisher, sender_id: str) -> None:
        self._pub = publisher
        self.sender_id = sender_id
        self.seq = 0
        self._packers: dict[tuple, Any] = {}

    def packer(self, kind: type, *args) -> Any:
        """This stream's packer of ``kind`` (:mod:`teleop_wire.packers`), made once."""
        key = (kind, *args)
        packer = self._packers.get(key)
        if packer is None:
            packer = self._packers[key] = kind(self.sender_id, *args)
        return packer

    def next_header(self, tick: int) -> tuple[int, int, int]:
        """``(seq, tick, stamp_ns)`` of the next message (as :meth:`header`)."""
        self.seq += 1
        return self.seq, int(tick), time.monotonic_ns()

    def header(self, tick: int) -> dict:
        """The header fields of the next message (a model's; :meth:`next_header` packs)."""
        seq, tick, stamp_ns = self.next_header(tick)
        return {"schema_version": SCHEMA_VERSION, "sender_id": self.sender_id, "seq": seq,
                "tick": tick, "stamp_ns": stamp_ns}

    def put(self, msg: MessageBase | bytes) -> None:
        """Send a message: a model (encoded here) or the bytes of a packer."""
        self._pub.put(msg if type(msg) is bytes else encode(msg))

    def wait_matched(self, timeout: float) -> bool:
        """Start-up: until the stream's subscriber is reachable (presence is not enough: a
        token can be seen before the peer's subscription has propagated)."""
        return self._pub.wait_matched(timeout)


def joint_state_msg(pub: StreamPublisher, state, clutch: bool = False,
                    tick: int | None = None, estop: bool = False) -> JointState:
    """``tick``: the site's tick (realtime: on the shared epoch), default the arm's own;
    ``estop``: the hardware's emergency stop is latched."""
    fields = pub.header(state.tick if tick is None else tick)
    fields.update(q=np.array(state.q), qd=np.array(state.qd), wrench=np.array(state.wrench),
                  flags=JointStateFlags(_flags(state, clutch, estop)))
    return construct(JointState, fields)


_WRENCH_VALID, _CLUTCH, _ESTOP = (int(f) for f in (
    JointStateFlags.WRENCH_VALID, JointStateFlags.CLUTCH, JointStateFlags.ESTOP))


def _flags(state, clutch: bool, estop: bool) -> int:
    """The JointStateFlags bits of a state (plain ints: the enum's operators are slow)."""
    return ((_WRENCH_VALID if state.wrench.any() else 0) | (_CLUTCH if clutch else 0)
            | (_ESTOP if estop else 0))


def joint_state_bytes(pub: StreamPublisher, state, clutch: bool = False,
                      tick: int | None = None, estop: bool = False) -> bytes:
    """The bytes of :func:`joint_state_msg`, packed without a model (the hot path)."""
    packer = pub.packer(JointStatePacker, state.q.shape[0])
    return packer.pack(*pub.next_header(state.tick if tick is None else tick), state.q,
                       state.qd, state.wrench, _flags(state, clutch, estop))


def torque_bytes(pub: StreamPublisher, tick: int, tau: np.ndarray,
                 impedance: JointImpedance | None = None) -> bytes:
    """The bytes of :func:`torque_msg` (mode TORQUE, or IMPEDANCE with ``impedance``),
    packed without a model (the hot path)."""
    held = impedance is not None
    packer = pub.packer(TorqueCommandPacker, tau.shape[0], held)
    mode = TorqueMode.IMPEDANCE if held else TorqueMode.TORQUE
    return packer.pack(*pub.next_header(tick), tau, mode,
                       impedance.as_vector() if held else None)


def pose_bytes(pub: StreamPublisher, sample: PoseSample, echo: PeerPose | None,
               command: PeerCommand = PeerCommand.NONE) -> bytes:
    """The bytes of :func:`pose_msg`, packed without a model (the hot path)."""
    p = sample.pose
    return pub.packer(PeerPosePacker).pack(
        *pub.next_header(sample.tick), p.position_m, p.eps, p.linear_m_per_s,
        p.angular_rad_per_s, sample.wrench, sample.energy_in_j,
        0 if echo is None else echo.seq, 0 if echo is None else echo.stamp_ns,
        sample.state, command)


def torque_msg(pub: StreamPublisher, tick: int, tau, mode=TorqueMode.TORQUE,
               impedance: JointImpedance | None = None) -> TorqueCommand:
    """With ``impedance`` the mode is IMPEDANCE: the hardware holds ``tau`` with it."""
    fields = pub.header(tick)
    if impedance is not None:
        mode = TorqueMode.IMPEDANCE
    fields.update(tau=np.asarray(tau, dtype=float), mode=mode,
                  impedance=None if impedance is None else impedance.as_vector())
    return construct(TorqueCommand, fields)


def pose_msg(pub: StreamPublisher, sample: PoseSample, echo: PeerPose | None,
             command: PeerCommand = PeerCommand.NONE) -> PeerPose:
    """The wire form of ``sample``; ``echo`` is the peer message this side last used."""
    fields = pub.header(sample.tick)
    p = sample.pose
    fields.update(
        position_m=p.position_m,
        eps=p.eps,
        linear_velocity_m_per_s=p.linear_m_per_s,
        angular_velocity_rad_per_s=p.angular_rad_per_s,
        wrench=sample.wrench,
        energy_in_j=sample.energy_in_j,
        echo_seq=0 if echo is None else echo.seq,
        echo_stamp_ns=0 if echo is None else echo.stamp_ns,
        state=sample.state,
        command=command,
    )
    return construct(PeerPose, fields)


def sample_of(msg: PeerPose, echo_tick: int = -1, tick: int | None = None) -> PoseSample:
    """The node value of a received :class:`PeerPose` (its eps normalised by the decoder's
    check to within 1e-3; re-normalised here when off by more than round-off, so that the law
    sees a unit quaternion and our own samples pass through bit for bit). ``tick`` replaces
    the sender's tick (realtime: the age on the receiver's clock, as ticks of its loop)."""
    eps = msg.eps
    n = float(np.sqrt(eps @ eps))
    if abs(n - 1.0) > 1e-12:
        eps = eps / n
    pose = PoseTwist(msg.position_m, eps, msg.linear_velocity_m_per_s,
                     msg.angular_velocity_rad_per_s)
    return PoseSample(
        msg.tick if tick is None else tick, pose, msg.wrench, SafetyState(msg.state),
        echo_tick, msg.energy_in_j,
    )
