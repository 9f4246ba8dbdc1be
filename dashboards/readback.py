"""Read a teleop recording (.rrd) back into the run's records: the inverse of
:class:`dashboards.recorder.sink.RerunSink`.

The per-tick fields come back through Rerun's dataframe API (``rerun.chunk.RrdReader`` →
``ChunkStore.reader(index="tick")``, a DataFusion DataFrame, Rerun 0.41): one row per tick,
float64 as logged, so :func:`teleop_core.metrics.compute_metrics` and
``teleop_records.summary.build_summary`` give the same numbers from the file as from memory, bit
for bit. Event streams (transitions, rejections, gaps) are read from the chunks themselves,
which keep every row even when several share a tick.
"""

from __future__ import annotations

import json
import subprocess
import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from rerun.chunk import ChunkStore, RrdReader

from dashboards.recorder import paths
from dashboards.recorder.sinks import rerun_executable
from teleop_config.cell import CellConfig
from teleop_records.records import Records, Transition, record_fields

__all__ = ["Recording", "check_rrd_header", "load_recording", "records_from_table",
           "verify_rrd"]

_SCALARS = "Scalars:scalars"


@dataclass
class Recording:
    """Everything a report needs, read from one .rrd."""

    application_id: str
    recording_id: str
    records: Records
    rows: dict[str, int]
    has_blueprint: bool
    config_json: str | None = None
    lyapunov: tuple[np.ndarray, np.ndarray] | None = None
    loops: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)
    gaps: list[tuple[int, int]] = field(default_factory=list)
    rejections: list[dict] = field(default_factory=list)

    def config(self):
        """The run's ``teleop_config.cell.CellConfig``, if the recording holds it. A recording
        written before ``run.scenario`` became ``run.motion`` is read with the field renamed
        (a recording is data: it stays readable; a config file with the old name is refused)."""
        if self.config_json is None:
            return None
        data = json.loads(self.config_json)
        run = data.get("run")
        if isinstance(run, dict) and "scenario" in run and "motion" not in run:
            run["motion"] = run.pop("scenario")
        return CellConfig.model_validate(data)


def verify_rrd(path: str | Path, timeout_s: float = 120.0) -> tuple[bool, str]:
    """Run ``rerun rrd verify PATH``; returns (passed, combined output)."""
    proc = subprocess.run([rerun_executable(), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=timeout_s, check=False)
    return proc.returncode == 0, (proc.stdout + proc.stderr).strip()


def _matrix(column: pa.ChunkedArray, name: str) -> np.ndarray:
    """A list<double> column with equal-length rows → (n, width) float64."""
    arr = column.combine_chunks()
    if arr.null_count:
        raise ValueError(f"{name}: {arr.null_count} ticks have no value (incomplete rows)")
    lengths = pc.list_value_length(arr).to_numpy()
    width = int(lengths[0]) if lengths.size else 0
    if not np.all(lengths == width):
        raise ValueError(f"{name}: rows of unequal length")
    return arr.flatten().to_numpy(zero_copy_only=False).reshape(len(arr), width)


def records_from_table(table: pa.Table) -> Records:
    """Rebuild :class:`Records` from the ``/records/**`` dataframe (index ``tick``)."""
    cols = {name.split(":", 1)[0]: table.column(name)
            for name in table.column_names if name.endswith(":" + _SCALARS)}

    wanted = [p for name in record_fields(0, 0) if name != "tick"
              for p, _, _ in paths.field_entity(name)]
    missing = [p for p in wanted if p not in cols]
    if missing:
        raise ValueError(f"recording: no {missing} (written by another version of the "
                         "record fields?)")

    def field_data(name: str) -> np.ndarray:
        parts = [_matrix(cols[path], path) for path, _, _ in paths.field_entity(name)]
        return np.concatenate(parts, axis=1)

    q_m, q_s = field_data("q_m"), field_data("q_s")
    rec = Records(table.num_rows, q_m.shape[1], q_s.shape[1])
    for name, (shape, dtype) in record_fields(rec.dof_m, rec.dof_s).items():
        if name == "tick":
            rec.arrays[name] = table.column(paths.TIMELINE_TICK).to_numpy().astype(dtype)
            continue
        data = field_data(name)
        rec.arrays[name] = (data[:, 0] if shape == () else data).astype(dtype)
    phase = table.column(f"{paths.PHASE}:phase").combine_chunks()
    rec.phase = np.array([row[0] for row in phase.to_pylist()], dtype=object)
    return rec


def _event_rows(store: ChunkStore, entity: str) -> list[dict]:
    """Every temporal row of ``entity`` as a dict of component → first value, with tick."""
    rows = []
    for chunk in store.stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        keep = [f.name for f in batch.schema if f.name == paths.TIMELINE_TICK
                or (f.metadata or {}).get(b"rerun:kind") == b"data"]
        for row in batch.select(keep).to_pylist():
            out = {"tick": None}
            for key, value in row.items():
                if key == paths.TIMELINE_TICK:
                    out["tick"] = value
                elif isinstance(value, list) and value:
                    out[key.rsplit(":", 1)[-1]] = value[0]
            rows.append(out)
    return sorted(rows, key=lambda r: r["tick"])


def _series(store: ChunkStore, entity: str) -> tuple[np.ndarray, np.ndarray]:
    table = store.reader(index=paths.TIMELINE_TICK, contents=entity).to_arrow_table()
    name = f"{entity}:{_SCALARS}"
    values = _matrix(table.column(name), name)[:, 0]
    return table.column(paths.TIMELINE_TICK).to_numpy(), values


def _row_counts(store: ChunkStore) -> dict[str, int]:
    rows: dict[str, int] = defaultdict(int)
    for chunk in store.stream():
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.num_rows
    return dict(rows)


def _static_text(store: ChunkStore, entity: str) -> str | None:
    table = store.reader(index=None, contents=entity).to_arrow_table()
    name = f"{entity}:TextDocument:text"
    if name not in table.column_names or table.num_rows == 0:
        return None
    return table.column(name).to_pylist()[0][0]


#: The first bytes of every .rrd file (Rerun's FourCC, "RRF" + the format version).
RRD_MAGIC = b"RRF"


def check_rrd_header(path: str | Path) -> None:
    """``ValueError`` unless ``path`` starts like an .rrd file (a cheap check of its first
    bytes: refuses a file that is not a recording at all; a truncated one passes)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(4)
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    if not head.startswith(RRD_MAGIC):
        raise ValueError(f"{path}: not a Rerun recording (.rrd files start with "
                         f"{RRD_MAGIC.decode()}, this one with {head!r})")


def load_recording(path: str | Path) -> Recording:
    """Read a recording written by ``RerunSink`` (the first recording store of the file).

    ``ValueError`` saying what is wrong when the file is not an .rrd, is truncated or
    corrupt, or was not written by teleop's recorder."""
    check_rrd_header(path)
    try:
        with warnings.catch_warnings():  # a truncated file has no footer: said below
            warnings.filterwarnings("ignore", message="RRD file has no footer")
            return _load_recording(path)
    except (RuntimeError, OSError, pa.ArrowException, KeyError, IndexError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{path}: cannot read the recording (truncated or corrupt?): "
                         f"{first}") from None


def _load_recording(path: str | Path) -> Recording:
    reader = RrdReader(path)
    entries = reader.recordings()
    if not entries:
        raise ValueError(f"path: {path} holds no recording")
    store = reader.stream(store=entries[0]).collect()
    rows = _row_counts(store)
    table = store.reader(index=paths.TIMELINE_TICK,
                         contents=[f"{paths.RECORDS}/**"]).to_arrow_table()
    rec = records_from_table(table)
    rec.transitions = [Transition(int(r["tick"]), r["side"], r["change"])
                       for r in _event_rows(store, paths.TRANSITIONS)]
    out = Recording(entries[0].application_id, entries[0].recording_id, rec, rows,
                    bool(reader.blueprints()), _static_text(store, paths.CONFIG))
    if paths.LYAPUNOV in rows:
        out.lyapunov = _series(store, paths.LYAPUNOV)
    for entity in rows:
        if entity.startswith(paths.LOOPS + "/"):
            loop, quantity = entity[len(paths.LOOPS) + 1:].rsplit("/", 1)
            out.loops.setdefault(loop, {})[quantity] = _series(store, entity)
    if paths.GAP_TICKS in rows:
        ticks, n = _series(store, paths.GAP_TICKS)
        out.gaps = [(int(t), int(k)) for t, k in zip(ticks, n, strict=True)]
    out.rejections = _event_rows(store, paths.REJECTIONS)
    return out


def summary_json(recording: Recording) -> str:
    """Compact description of what the file holds (for ``teleop report`` logs)."""
    return json.dumps({
        "application_id": recording.application_id,
        "recording_id": recording.recording_id,
        "ticks": recording.records.n,
        "gaps": recording.gaps,
        "loops": sorted(recording.loops),
        "blueprint": recording.has_blueprint,
    })
