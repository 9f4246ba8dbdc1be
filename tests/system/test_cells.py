"""Many cells on one Zenoh network: two master/slave pairs through one router (real processes).

Each cell's four services are clients of the same router; the cells differ only in their
cell name (keys ``<prefix>/<cell>/...`` and sender ids ``<cell>/<service>``). In lockstep both
complete, each cell's records equal the one-process reference bit for bit, and no service
rejected a single message (another cell's messages would count as ``wrong_sender``).
"""

from __future__ import annotations

import pytest

from services.bench import cells as cells_bench
from services.deployment.cells import cell_names, run_cells
from services.deployment.collect import telemetry_pattern
from services.deployment.topology import for_cell
from services.local import run_reference
from services.transport import KeySpace
from tests.support.configs import cell_config

pytestmark = pytest.mark.timeout(240)


def config(**overrides):
    return cell_config(lockstep=True, **overrides)


def test_cells_differ_in_keys_and_sender_ids_only():
    base = config()
    a, b = (for_cell(base, name) for name in cell_names(2))
    assert (a.cell, a.transport.cell, b.cell, b.transport.cell) == (
        "cell0", "cell0", "cell1", "cell1")
    assert a.model_dump(exclude={"cell", "transport"}) == b.model_dump(
        exclude={"cell", "transport"})
    pose_a = str(KeySpace(a.transport.prefix, a.transport.cell).key("master", "pose"))
    with pytest.raises(ValueError):
        KeySpace(b.transport.prefix, b.transport.cell).parse(pose_a)
    assert telemetry_pattern(a) != telemetry_pattern(b)


@pytest.mark.slow
def test_two_cells_through_one_router_each_equal_their_reference():
    cfg = config(**{"run.max_ticks": 800})
    run = run_cells(cfg, 2)
    assert run.finished and run.router_exit == 0, {k: v[-5:] for k, v in run.logs.items()}
    reference = run_reference(cfg).records
    for name, cell in run.cells.items():
        assert cell.ok, (name, cell.exit_codes, cell.complete)
        assert cell.records.equal(reference) == [], name
        assert [vars(t) for t in cell.records.transitions] == [
            vars(t) for t in reference.transitions], name
        assert set(cell.finals) == {"master-hw", "master", "slave", "slave-hw"}
        assert cell.rejected_total() == 0, (name, {s: f["rejected"] for s, f in
                                                  cell.finals.items()})


@pytest.mark.slow
def test_cells_benchmark_smoke_one_cell_at_a_low_rate():
    point = cells_bench.run_point(1, rate_hz=200.0, seconds=1.0)
    assert point["ok"] and point["n_cells"] == 1 and point["ticks"] == 500
    assert 0.0 < point["rows_complete_pct"] <= 100.0
    assert point["hw_period_p99_us"] > 0 and point["deadline_miss_pct"] is not None
    assert point["cpu_per_cell_cores"] is not None and point["router_cpu_cores"] is not None
    assert "| 1 | 200 |" in cells_bench.table({"points": [point]})
