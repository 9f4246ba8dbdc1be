"""The three hot-path messages: JointState, TorqueCommand and PeerPose (DESIGN "One control tick").

Each is a frozen pydantic model: construct it with keyword arguments and it is validated
(shapes, finiteness, sanity bounds, unit quaternion) by the same checks the decoder applies.
Vectors come back as read-only ``<f8`` numpy arrays. Units are in the field names; wrenches
are ``[force (N); torque (N·m)]`` in the arm's base frame; twists ``[v; ω]`` with ω in the
base frame; quaternions scalar-last ``[ε1, ε2, ε3, ε4]`` (not normalised here: receivers
normalise with ``_validate.as_unit_quaternion`` before use).

Vectors are stored as read-only little-endian float64 numpy arrays (``dtype('<f8')``), so
that the codec can write them with ``tobytes`` and the decoder can hand out views of the
received buffer. The field types check the shape; finiteness and bounds are checked by the
message's own validator (:mod:`teleop_wire.checks`), which the decoder shares.

Pass other sanity bounds with ``Model.model_validate(data, context={"limits": limits})``.
"""

from __future__ import annotations

from functools import cache
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import Field, GetCoreSchemaHandler, ValidationInfo, field_validator, model_validator
from pydantic_core import core_schema

from teleop_core.safety.states import SafetyState
from teleop_wire.checks import (
    DEFAULT_LIMITS,
    SanityLimits,
    Segments,
    check_block,
    check_dof,
    check_echo,
    check_energy,
    check_flags,
    check_unit_quaternion,
)
from teleop_wire.header import (
    MAX_SEQ,
    MAX_STAMP_NS,
    JointStateFlags,
    MessageBase,
    PeerCommand,
    TorqueMode,
    all_bits,
)

__all__ = ["F8", "FloatVector", "JointState", "PeerPose", "TorqueCommand", "Vector3", "Vector4",
           "Vector6"]

#: The wire dtype of every float array.
F8 = np.dtype("<f8")


class _Float64Vector:
    """pydantic annotation: a 1-D float64 vector, optionally of a fixed length."""

    def __init__(self, length: int | None = None) -> None:
        self.length = length

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler,
                                     ) -> core_schema.CoreSchema:
        return core_schema.no_info_plain_validator_function(
            self.validate,
            serialization=core_schema.plain_serializer_function_ser_schema(
                _to_list, when_used="json"
            ),
        )

    def validate(self, value: Any) -> np.ndarray:
        if isinstance(value, str | bytes):
            raise ValueError("expected a sequence of numbers, got a string")
        try:
            arr = np.array(value, dtype=F8, copy=True)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"not a numeric vector ({exc})") from None
        if arr.ndim != 1:
            raise ValueError(f"expected a 1-D vector, got shape {arr.shape}")
        if self.length is not None and arr.shape[0] != self.length:
            raise ValueError(f"expected length {self.length}, got {arr.shape[0]}")
        arr.flags.writeable = False
        return arr


def _to_list(arr: np.ndarray) -> list[float]:
    return np.asarray(arr, dtype=np.float64).tolist()


#: A float64 vector of any length (dof-sized arrays; the model checks the length).
FloatVector = Annotated[np.ndarray, _Float64Vector()]
Vector3 = Annotated[np.ndarray, _Float64Vector(3)]
Vector4 = Annotated[np.ndarray, _Float64Vector(4)]
Vector6 = Annotated[np.ndarray, _Float64Vector(6)]

_ZERO6 = np.zeros(6, dtype=F8)
_ZERO6.flags.writeable = False

JOINT_STATE_FLAG_BITS = all_bits(JointStateFlags)
PEER_COMMAND_BITS = all_bits(PeerCommand)

#: Float block of a PeerPose, in wire order.
PEER_POSE_SEGMENTS: Segments = (
    ("position_m", 0, 3),
    ("eps", 3, 7),
    ("linear_velocity_m_per_s", 7, 10),
    ("angular_velocity_rad_per_s", 10, 13),
    ("wrench", 13, 19),
    ("energy_in_j", 19, 20),
)


@cache
def joint_state_segments(dof: int) -> Segments:
    """Float block of a JointState with ``dof`` joints, in wire order."""
    return (("q", 0, dof), ("qd", dof, 2 * dof), ("wrench", 2 * dof, 2 * dof + 6))


@cache
def torque_command_segments(dof: int, impedance: bool = False) -> Segments:
    """Float block of a TorqueCommand with ``dof`` joints (and its impedance block)."""
    if not impedance:
        return (("tau", 0, dof),)
    n = dof
    return (("tau", 0, n), ("impedance.q_ref", n, 2 * n), ("impedance.qd_ref", 2 * n, 3 * n),
            ("impedance.stiffness_factor", 3 * n, 9 * n),
            ("impedance.damping_factor", 9 * n, 15 * n))


#: Length of a TorqueCommand's impedance block per joint: q_ref, qd_ref, two 6 × n factors.
IMPEDANCE_FLOATS_PER_JOINT = 14


def _limits(info: ValidationInfo) -> SanityLimits:
    context = info.context
    if context and "limits" in context:
        return context["limits"]
    return DEFAULT_LIMITS


class JointState(MessageBase):
    """hw → controller, every tick: joint positions and velocities and the wrist wrench."""

    TYPE_ID: ClassVar[int] = 1

    #: Joint positions (rad), one per joint, 1..16 joints.
    q: FloatVector
    #: Joint velocities (rad/s), same length as ``q``.
    qd: FloatVector
    #: Measured wrist wrench [fx, fy, fz, tx, ty, tz] (N, N·m), base frame; zeros if none.
    wrench: Vector6 = Field(default=_ZERO6)
    flags: JointStateFlags = JointStateFlags.NONE

    @field_validator("flags")
    @classmethod
    def _flag_bits(cls, value: JointStateFlags) -> JointStateFlags:
        check_flags("flags", int(value), JOINT_STATE_FLAG_BITS)
        return value

    @model_validator(mode="after")
    def _values(self, info: ValidationInfo) -> JointState:
        dof = self.q.shape[0]
        check_dof("q", dof)
        if self.qd.shape != (dof,):
            raise ValueError(f"qd: expected length {dof} (as q), got {self.qd.shape[0]}")
        block = np.concatenate((self.q, self.qd, self.wrench))
        check_block(block, _limits(info).joint_state_bounds(dof), joint_state_segments(dof))
        return self

    @property
    def dof(self) -> int:
        return int(self.q.shape[0])


class TorqueCommand(MessageBase):
    """controller → hw, every tick: joint torques and what the hardware must do with them."""

    TYPE_ID: ClassVar[int] = 2

    #: Joint torques (N·m), one per joint, 1..16 joints; ignored unless mode is TORQUE or
    #: IMPEDANCE.
    tau: FloatVector
    mode: TorqueMode
    #: IMPEDANCE only (else None): ``[q_ref (n), qd_ref (n), S_K (6 × n, row-major), S_D
    #: (6 × n)]``, the law's linearisation K_q = S_Kᵀ S_K, D_q = S_Dᵀ S_D about (q_ref, qd_ref)
    #: (teleop_core.control.joint_impedance).
    impedance: FloatVector | None = None

    @model_validator(mode="after")
    def _values(self, info: ValidationInfo) -> TorqueCommand:
        dof = self.tau.shape[0]
        check_dof("tau", dof)
        held = self.mode == TorqueMode.IMPEDANCE
        if held != (self.impedance is not None):
            raise ValueError("impedance: given exactly when mode is IMPEDANCE")
        block = self.tau
        if self.impedance is not None:  # held (checked above)
            if self.impedance.shape != (IMPEDANCE_FLOATS_PER_JOINT * dof,):
                raise ValueError(f"impedance: expected {IMPEDANCE_FLOATS_PER_JOINT * dof} "
                                 f"values for {dof} joints, got {self.impedance.shape[0]}")
            block = np.concatenate((self.tau, self.impedance))
        bounds = _limits(info).torque_command_bounds(dof, held)
        check_block(block, bounds, torque_command_segments(dof, held))
        return self

    @property
    def dof(self) -> int:
        return int(self.tau.shape[0])


class PeerPose(MessageBase):
    """controller → peer controller across sites, every tick (the only hot cross-site stream).

    ``echo_seq``/``echo_stamp_ns`` return the ``seq`` and ``stamp_ns`` of the peer's pose this
    side last used (both 0 if none yet), so the peer measures the round trip on its own
    clock: ``rtt = now_ns - echo_stamp_ns`` (DESIGN: no clock sync between machines).
    """

    TYPE_ID: ClassVar[int] = 3

    position_m: Vector3
    #: Orientation, Euler parameters scalar-last, unit within the sanity tolerance.
    eps: Vector4
    linear_velocity_m_per_s: Vector3
    #: Angular velocity in the base frame.
    angular_velocity_rad_per_s: Vector3
    #: Measured wrench (slave side); zeros on the master side.
    wrench: Vector6 = Field(default=_ZERO6)
    #: Energy that entered the coupling at the sender's port since it started (J, >= 0,
    #: non-decreasing): the passivity observer's input (teleop_core.control.passivity).
    energy_in_j: float = 0.0
    echo_seq: int = Field(default=0, ge=0, le=MAX_SEQ)
    echo_stamp_ns: int = Field(default=0, ge=0, le=MAX_STAMP_NS)
    state: SafetyState
    command: PeerCommand = PeerCommand.NONE

    @field_validator("command")
    @classmethod
    def _command_bits(cls, value: PeerCommand) -> PeerCommand:
        check_flags("command", int(value), PEER_COMMAND_BITS)
        return value

    @model_validator(mode="after")
    def _values(self, info: ValidationInfo) -> PeerPose:
        limits = _limits(info)
        block = np.concatenate(
            (
                self.position_m,
                self.eps,
                self.linear_velocity_m_per_s,
                self.angular_velocity_rad_per_s,
                self.wrench,
                (self.energy_in_j,),
            )
        )
        check_block(block, limits.peer_pose_bounds(), PEER_POSE_SEGMENTS)
        check_energy(self.energy_in_j)
        check_unit_quaternion("eps", self.eps, limits.unit_quaternion_tolerance)
        check_echo(self.echo_seq, self.echo_stamp_ns)
        return self

