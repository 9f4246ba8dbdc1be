"""What a realtime service asks of the OS, and the telemetry writer's batches.

The OS requests are checked for what this process can observe: the CPU set a service gets
(by site, explicit, or none), the priorities (controllers one below their hardware), the
latency request written to the device file (a temporary file stands in for
/dev/cpu_dma_latency; refusal is a warning, not a failure) and config errors that name
the field. The telemetry writer: staggered first batch, whole batches after it, every row
exactly once, integers kept and everything else float64. A loop's CPU per stage of its tick.
"""

from __future__ import annotations

import logging
import os
import struct
import time

import numpy as np
import pytest

from services.procs.realtime import hold_cpu_dma_latency, loop_priority, site_cpus
from services.procs.timing import STAGE_WARMUP_TICKS, LoopStats, StageCpu
from services.telemetry import RecordAssembler, TelemetryWriter, decode_batch
from teleop_config.cell import ConfigError, load_config


def _run(**overrides):
    return load_config(None, {f"run.{k}": v for k, v in overrides.items()}).run


def test_by_site_puts_each_site_on_one_cpu_of_its_own():
    run = _run()
    cpus = sorted(os.sched_getaffinity(0))
    assert run.cpu_affinity == "by_site"
    if len(cpus) >= 2:
        assert site_cpus(run, "master-hw") == site_cpus(run, "master") == [cpus[0]]
        assert site_cpus(run, "slave") == site_cpus(run, "slave-hw") == [cpus[1]]
    else:
        assert site_cpus(run, "master") is None
    assert site_cpus(run, "recorder") is None  # not a loop: never pinned by site


def test_explicit_and_no_affinity():
    run = _run(cpu_affinity={"slave": [0]})
    assert site_cpus(run, "slave") == [0] and site_cpus(run, "master") is None
    assert site_cpus(_run(cpu_affinity=None), "slave") is None


@pytest.mark.parametrize("value", [{"slav": [1]}, {"slave": []}, {"slave": [-1]}, "by_cpu"])
def test_bad_affinity_fails_naming_the_field(value):
    with pytest.raises(ConfigError, match="cpu_affinity"):
        _run(cpu_affinity=value)


def test_controllers_run_one_priority_below_their_hardware():
    run = _run(realtime_priority=50)
    assert loop_priority(run, "master-hw") == loop_priority(run, "slave-hw") == 50
    assert loop_priority(run, "master") == loop_priority(run, "slave") == 49
    assert loop_priority(_run(realtime_priority=None), "slave") is None
    with pytest.raises(ConfigError, match="realtime_priority"):
        _run(realtime_priority=1)  # the controllers would have none left below it


def test_dma_latency_request_is_written_and_refusal_is_a_warning(tmp_path, caplog):
    path = tmp_path / "cpu_dma_latency"
    path.write_bytes(b"")
    fd = hold_cpu_dma_latency(0, str(path))
    assert fd is not None
    os.close(fd)
    assert struct.unpack("i", path.read_bytes()) == (0,)
    assert hold_cpu_dma_latency(None, str(path)) is None
    with caplog.at_level(logging.WARNING):
        assert hold_cpu_dma_latency(0, str(tmp_path / "missing" / "dev")) is None
    assert "cpu_dma_latency" in caplog.text
    with pytest.raises(ConfigError, match="cpu_dma_latency_us"):
        _run(cpu_dma_latency_us=-1)


def _add(writer, tick):
    writer.add(tick, tau_s=np.full(7, tick), x_s=[0, 0, tick], eps_s=np.zeros(4),
               e_s=[0.0] * 6, state_s=tick % 5, gain_s=1, age_s=-1,
               passivity_s=np.zeros(5), loop_ns=(tick, 2 * tick))


def test_telemetry_batches_are_staggered_and_carry_every_row_once():
    sent = []
    writer = TelemetryWriter("slave", sent.append, batch_ticks=10, phase=0.5)
    for tick in range(27):
        _add(writer, tick)
    writer.flush({"done": True})
    batches = [decode_batch(b) for b in sent]
    assert [(b.start_tick, b.n) for b in batches] == [(0, 5), (5, 10), (15, 10), (25, 2)]
    assert batches[-1].final == {"done": True}
    tau = np.concatenate([b.arrays["tau_s"] for b in batches])
    assert np.array_equal(tau[:, 0], np.arange(27.0))
    # Integer fields stay integers; everything else is float64 even from int values.
    assert batches[0].arrays["state_s"].dtype.kind == "i"
    assert batches[0].arrays["loop_ns"].dtype.kind == "i"
    assert batches[0].arrays["gain_s"].dtype == np.float64
    assert batches[0].arrays["tau_s"].dtype == np.float64
    assert np.array_equal(batches[1].arrays["loop_ns"][0], [5, 10])


def test_rows_land_on_their_own_ticks_when_a_loop_skips_some():
    """A realtime controller skips ticks it could not answer: each row must still be
    assembled at its own tick (a batch's rows are consecutive ticks, so a gap starts a new
    batch), and the skipped ticks stay empty."""
    sent = []
    writer = TelemetryWriter("slave", sent.append, batch_ticks=10)
    ticks = [0, 1, 2, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 20, 23, 24]
    for tick in ticks:
        _add(writer, tick)
    writer.flush()
    batches = [decode_batch(b) for b in sent]
    assert all(b.n <= 10 for b in batches)
    assembler = RecordAssembler(30, 6, 7)
    for b in batches:
        assembler.add(b)
    filled = assembler.filled["slave"]
    assert list(np.nonzero(filled)[0]) == ticks
    tau = assembler.records.arrays["tau_s"][:, 0]
    assert np.array_equal(tau[ticks], np.asarray(ticks, dtype=float))


def test_services_flush_at_different_ticks():
    first = {}
    for i, name in enumerate(("master-hw", "master", "slave", "slave-hw")):
        sent = []
        writer = TelemetryWriter(name, sent.append, batch_ticks=100, phase=i / 4)
        first[name] = writer._limit
    assert sorted(first.values()) == [25, 50, 75, 100]


def test_realtime_services_get_a_deeper_control_queue_and_a_short_drop_wait():
    from services.procs.runtime import REALTIME_TX_QUEUE, _transport_config
    from services.transport import to_zenoh_config

    cfg = load_config(None, {"run.clock": "realtime"})
    conf = to_zenoh_config(_transport_config(cfg))
    assert conf.get_json("transport/link/tx/queue/size/real_time") == "8"
    drop = "transport/link/tx/queue/congestion_control/drop/wait_before_drop"
    assert conf.get_json(drop) == "100"
    # The user's overrides win; lockstep keeps Zenoh's defaults.
    mine = load_config(None, {"run.clock": "realtime", "transport.json5_overrides": {
        "transport/link/tx/queue/size/real_time": 3}})
    assert _transport_config(mine).json5_overrides["transport/link/tx/queue/size/real_time"] == 3
    lockstep = load_config(None, {})
    assert _transport_config(lockstep) is lockstep.transport
    assert set(REALTIME_TX_QUEUE) <= set(_transport_config(cfg).json5_overrides)


def test_a_telemetry_batch_with_one_flipped_bit_is_rejected():
    """The CRC-32 trailer (docs/protocol.md, "Telemetry batches"): a flip anywhere, also in
    the raw arrays where every value would still decode, is refused."""
    from services.telemetry import TelemetryBatch, decode_batch

    good = TelemetryBatch("slave-hw", 5, {"q_s": np.zeros((3, 7)), "qd_s": np.ones((3, 7)),
                                          "wrench_s": np.zeros((3, 6))}).encode()
    assert decode_batch(good).n == 3
    for index in (0, 10, len(good) // 2, len(good) - 30, len(good) - 1):
        bad = bytearray(good)
        bad[index] ^= 0x04
        with pytest.raises(ValueError, match="telemetry"):
            decode_batch(bytes(bad))


def test_telemetry_batches_carry_the_common_header_numbered_per_service():
    """protocol.md §1: a batch has the header of every message (type 9), its sender is the
    batch's service, and a writer numbers its batches 1, 2, ...; a batch that names another
    sender, or a header with a non-zero reserved byte, is refused."""
    from services.telemetry import TelemetryBatch, TelemetryWriter, decode_batch

    out: list[bytes] = []
    writer = TelemetryWriter("slave-hw", out.append, batch_ticks=2, sender_id="lab1/slave-hw")
    for tick in range(4):
        writer.add(tick, q_s=np.zeros(7), qd_s=np.zeros(7), wrench_s=np.zeros(6),
                   loop_ns=np.zeros(2, dtype=np.int64))
    batches = [decode_batch(b) for b in out]
    assert [(b.seq, b.start_tick, b.sender_id) for b in batches] == [
        (1, 0, "lab1/slave-hw"), (2, 2, "lab1/slave-hw")]
    assert out[0][:4] == b"TL\x02\x09" and batches[1].stamp_ns >= batches[0].stamp_ns > 0
    forged = TelemetryBatch("slave-hw", 0, {}, sender_id="lab1/master").encode()
    with pytest.raises(ValueError, match="sender"):
        decode_batch(forged)
    import zlib
    bad = bytearray(out[0][:-4])
    bad[5] = 1  # a reserved header byte
    with pytest.raises(ValueError, match="common header"):
        decode_batch(bytes(bad) + zlib.crc32(bytes(bad)).to_bytes(4, "little"))


def _spin_cpu(ns: int) -> None:
    end = time.thread_time_ns() + ns
    while time.thread_time_ns() < end:
        pass


def test_stage_cpu_charges_each_stage_its_own_thread_cpu():
    stages = StageCpu(("idle", "busy"))
    stats = LoopStats(1_000_000, stages)
    for _ in range(STAGE_WARMUP_TICKS + 20):
        stats.begin()
        stages.mark(0)
        _spin_cpu(300_000)  # 300 µs of CPU in "busy"
        stages.mark(1)
        time.sleep(0.0002)  # sleeping costs "idle" (the next tick's first stage) no CPU
        stats.end()
    summary = stats.summary()["stage_cpu_us"]
    assert set(summary) == {"p50", "mean"} and set(summary["p50"]) == {"idle", "busy"}
    assert 300.0 <= summary["p50"]["busy"] < 3000.0
    assert summary["p50"]["idle"] < 100.0
    # The first mark opens the first stage; the warm-up ticks are left out.
    assert len(stages._ns[0]) == STAGE_WARMUP_TICKS + 19


def test_a_loop_without_stages_reports_none():
    stats = LoopStats(1_000_000)
    stats.begin()
    stats.end()
    assert "stage_cpu_us" not in stats.summary()
