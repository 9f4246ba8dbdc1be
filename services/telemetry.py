"""Telemetry: each service's part of the per-tick records, published in batches.

A batch is a message of the wire protocol's framing (docs/protocol.md §1, "Telemetry
batches"): the common 64-byte header (type 9; ``sender_id`` ``<cell>/<service>``, ``seq``
numbering the service's batches from 1, ``tick`` its first row's tick, ``stamp_ns``), then
``u32 JSON length | JSON header | raw array bytes``, then the CRC-32 trailer of every
message. The JSON header names the service, the row count, each field's dtype and row
shape, and carries
events (state transitions), and on the last batch the loop statistics and rejection
counters; every batch carries the service's ``live`` counters (process CPU, rejections,
resyncs, lockstep timeouts: what ``teleop status`` shows). Decoding validates everything
(known field names, whitelisted dtypes, sizes) and raises ``ValueError``; receivers drop and
count what does not decode.

The recorder and ``teleop demo`` subscribe to ``<side>/telemetry`` of every service and
assemble :class:`~teleop_records.records.Records` from the batches (:class:`RecordAssembler`).
"""

from __future__ import annotations

import json
import math
import struct
import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from sim_hw.motions import PHASES
from teleop_records.records import Records, Transition, record_fields
from teleop_wire import SCHEMA_VERSION, DecodeError
from teleop_wire.binary import HEADER, HEADER_SIZE, MAGIC, TYPE_TELEMETRY, read_header

__all__ = [
    "LOOP_FIELD",
    "RELAY_STREAM",
    "SERVICE_FIELDS",
    "RecordAssembler",
    "TelemetryBatch",
    "TelemetryWriter",
    "decode_batch",
    "phase_code",
]

_CRC = struct.Struct("<I")
_LEN = struct.Struct("<I")
_BODY = HEADER_SIZE + _LEN.size  # where the JSON header starts
_DTYPES = {"float64", "int64", "int8"}
_MAX_HEADER = 1 << 16

#: Which service fills which record fields.
SERVICE_FIELDS: dict[str, tuple[str, ...]] = {
    "master-hw": ("q_m", "qd_m", "hand_wrench_m", "target_m", "grip", "phase_code"),
    "master": ("tau_m", "x_m", "eps_m", "state_m", "gain_m", "age_m", "passivity_m"),
    "slave": ("tau_s", "x_s", "eps_s", "e_s", "state_s", "gain_s", "age_s", "passivity_s"),
    "slave-hw": ("q_s", "qd_s", "wrench_s"),
}


#: Per-tick loop timing ``[period_ns, compute_ns]`` that every service adds to its rows;
#: kept beside the records (it differs run to run), logged by the recorder.
LOOP_FIELD = "loop_ns"

#: Where ``run_cell``'s orchestrator re-publishes every telemetry batch for the recorder it
#: started (side ``system``; ``recorder.telemetry = "relay"``). Four chunks, so that the
#: ``*/telemetry/*`` subscriptions of the services' own batches never match it.
RELAY_STREAM = "telemetry/relay/all"

#: Fields that hold integers: those of integer dtype in the records, the phase code and the
#: loop timing; every other field is float64.
INT_FIELDS = frozenset(
    {k for k, (_, dtype) in record_fields(0, 0).items() if np.dtype(dtype).kind == "i"}
    | {"phase_code", LOOP_FIELD}
)


@dataclass
class TelemetryBatch:
    service: str
    start_tick: int
    arrays: dict[str, np.ndarray]
    events: list[dict] = field(default_factory=list)
    final: dict | None = None
    #: The service's counters when the batch was sent (``ServiceRuntime.live``), or None.
    live: dict | None = None
    #: The common header's fields: ``<cell>/<service>``, the batch's number (from 1) and
    #: the sender's monotonic clock when it was sent.
    sender_id: str = ""
    seq: int = 1
    stamp_ns: int = 0

    @property
    def n(self) -> int:
        return 0 if not self.arrays else len(next(iter(self.arrays.values())))

    def encode(self) -> bytes:
        header = {
            "service": self.service,
            "n": self.n,
            "fields": [[k, str(v.dtype), list(v.shape[1:])] for k, v in self.arrays.items()],
            "events": self.events,
            "final": self.final,
            "live": self.live,
        }
        h = json.dumps(header).encode()
        sid = (self.sender_id or self.service).encode()
        head = HEADER.pack(MAGIC, SCHEMA_VERSION, TYPE_TELEMETRY, len(sid), bytes(3), self.seq,
                           self.start_tick, self.stamp_ns, sid)
        body = b"".join(np.ascontiguousarray(v).tobytes() for v in self.arrays.values())
        data = b"".join((head, _LEN.pack(len(h)), h, body))
        return data + _CRC.pack(zlib.crc32(data))


def decode_batch(buf: bytes) -> TelemetryBatch:
    """Parse and validate a batch; ``ValueError`` with the reason otherwise."""
    buf = bytes(buf)
    if len(buf) < _BODY + _CRC.size or buf[:2] != MAGIC:
        raise ValueError("telemetry: bad magic or too short")
    if buf[2] != SCHEMA_VERSION or buf[3] != TYPE_TELEMETRY:
        raise ValueError(f"telemetry: version {buf[2]} / type {buf[3]}, expected "
                         f"{SCHEMA_VERSION} / {TYPE_TELEMETRY}")
    if zlib.crc32(buf[:-4]) != _CRC.unpack_from(buf, len(buf) - 4)[0]:
        raise ValueError("telemetry: checksum mismatch")
    buf = buf[:-4]
    try:
        head = read_header(buf)
    except DecodeError as exc:
        raise ValueError(f"telemetry: bad common header ({exc})") from None
    (hlen,) = _LEN.unpack_from(buf, HEADER_SIZE)
    if hlen > _MAX_HEADER or _BODY + hlen > len(buf):
        raise ValueError("telemetry: bad header length")
    try:
        h = json.loads(buf[_BODY:_BODY + hlen])
        service, start, n = str(h["service"]), head["tick"], int(h["n"])
        specs = [(str(k), str(dt), tuple(int(x) for x in shape)) for k, dt, shape in h["fields"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"telemetry: bad header ({exc})") from None
    allowed = SERVICE_FIELDS.get(service)
    if allowed is None or not 0 <= n <= 100_000:
        raise ValueError("telemetry: unknown service or bad counts")
    if head["sender_id"].rsplit("/", 1)[-1] != service:
        raise ValueError(f"telemetry: sender {head['sender_id']!r} is not {service!r}")
    arrays, offset = {}, _BODY + hlen
    for name, dtype, shape in specs:
        if (name not in allowed and name != LOOP_FIELD) or dtype not in _DTYPES or len(shape) > 1:
            raise ValueError(f"telemetry: unexpected field {name!r} {dtype}")
        size = n * math.prod(shape) * np.dtype(dtype).itemsize
        if offset + size > len(buf):
            raise ValueError("telemetry: truncated body")
        arr = np.frombuffer(buf, dtype=dtype, count=size // np.dtype(dtype).itemsize,
                            offset=offset).reshape((n, *shape))
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise ValueError(f"telemetry: non-finite values in {name}")
        arrays[name] = arr
        offset += size
    if offset != len(buf):
        raise ValueError("telemetry: trailing bytes")
    events = h.get("events") or []
    final, live = h.get("final"), h.get("live")
    if not isinstance(events, list) or not (final is None or isinstance(final, dict)):
        raise ValueError("telemetry: bad events or final block")
    if live is not None and not (isinstance(live, dict) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in live.values())):
        raise ValueError("telemetry: bad live block")
    return TelemetryBatch(service, start, arrays, events, final, live, head["sender_id"],
                          head["seq"], head["stamp_ns"])


class TelemetryWriter:
    """Buffers one service's rows and publishes a batch every ``batch_ticks`` ticks.

    Rows go into arrays allocated once (a row costs one slice assignment per field), so a
    flush is only the encoding and one put; a batch's rows are consecutive ticks (a gap
    starts a new batch); the services of a cell flush at staggered
    ticks (``phase``, a fraction of a batch), so that their batches never meet in one
    tick of the machine (on the 2-core reference they did, and every 100th tick of every
    loop was late).
    """

    def __init__(self, service: str, put, batch_ticks: int = 100, phase: float = 0.0,
                 live=None, sender_id: str | None = None) -> None:
        self.service = service
        self.sender_id = sender_id or service
        self.seq = 0
        self._put = put
        self._live = live  # () -> dict of numbers, sent with every batch
        self.batch_ticks = batch_ticks
        self._names = (*SERVICE_FIELDS[service], LOOP_FIELD)
        self._buffers: dict[str, np.ndarray] | None = None
        self._n = 0
        self._limit = max(1, batch_ticks - int(phase * batch_ticks) % batch_ticks)
        self._start = 0
        self._events: list[dict] = []

    def add(self, tick: int, **values) -> None:
        """One row, of ``tick``. A batch holds consecutive ticks (row i is tick
        ``start_tick + i``), so a tick that does not follow the last row (a realtime loop
        skipped some) first sends the rows so far."""
        if self._n and tick != self._start + self._n:
            self.flush()
        if self._n == 0:
            self._start = tick
            if self._buffers is None:
                self._buffers = self._allocate(values)
        i = self._n
        for name, buf in self._buffers.items():
            buf[i] = values[name]
        self._n = i + 1
        if self._n >= self._limit:
            self.flush()

    def _allocate(self, values: dict) -> dict[str, np.ndarray]:
        out = {}
        for name in self._names:
            first = np.asarray(values[name])
            dtype = first.dtype if name in INT_FIELDS else np.float64
            out[name] = np.empty((self.batch_ticks, *first.shape), dtype=dtype)
        return out

    def event(self, tick: int, side: str, change: str) -> None:
        self._events.append({"tick": tick, "side": side, "change": change})

    def flush(self, final: dict | None = None) -> None:
        n = self._n
        arrays = {} if self._buffers is None or n == 0 else {
            k: v[:n] for k, v in self._buffers.items()}
        live = None if self._live is None else self._live()
        self.seq += 1
        self._put(TelemetryBatch(self.service, self._start, arrays, self._events, final,
                                 live, self.sender_id, self.seq,
                                 time.monotonic_ns()).encode())
        self._n = 0
        self._limit = self.batch_ticks
        self._events = []


class RecordAssembler:
    """Collects batches of all four services into :class:`Records` of ``n`` ticks."""

    def __init__(self, n: int, dof_m: int, dof_s: int) -> None:
        self.records = Records(n, dof_m, dof_s)
        self._phase = np.zeros(n, dtype=np.int64)
        self.filled = {name: np.zeros(n, dtype=bool) for name in SERVICE_FIELDS}
        self.loop_ns = {name: np.zeros((n, 2), dtype=np.int64) for name in SERVICE_FIELDS}
        self.finals: dict[str, dict] = {}
        self.rejected = 0

    def add(self, batch: TelemetryBatch) -> None:
        stop = min(batch.start_tick + batch.n, self.records.n)
        rows = slice(batch.start_tick, stop)
        count = stop - batch.start_tick
        for name, arr in batch.arrays.items():
            if name == LOOP_FIELD:
                target = self.loop_ns[batch.service]
            elif name == "phase_code":
                target = self._phase
            else:
                target = self.records.arrays[name]
            target[rows] = arr[:count]
        if count > 0:
            self.filled[batch.service][rows] = True
            self.records.arrays["tick"][rows] = np.arange(batch.start_tick, stop)
        for ev in batch.events:
            self.records.transitions.append(Transition(int(ev["tick"]), ev["side"], ev["change"]))
        if batch.final is not None:
            self.finals[batch.service] = batch.final

    def phase_labels(self, start: int, stop: int) -> np.ndarray:
        """Phase names of ticks ``start..stop`` (filled by master-hw)."""
        return np.array(PHASES, dtype=object)[self._phase[start:stop]]

    def complete(self) -> bool:
        return all(f.all() for f in self.filled.values())

    def finish(self) -> Records:
        self.records.phase[:] = np.array(PHASES, dtype=object)[self._phase]
        self.records.present[:] = np.logical_and.reduce(list(self.filled.values()))
        self.records.transitions.sort(key=lambda t: (t.tick, t.side != "master"))
        return self.records


def phase_code(phase: str) -> int:
    return PHASES.index(phase)

