"""Virtual walls in the controllers: the slave's target projection, the master's wall torque,
and the scenario assertion (unit level; the closed loop is the virtual_wall scenario)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from services.scenario.checks_zones import VirtualWall, binned_means
from teleop_config.cell import load_config
from teleop_core.control.virtual_walls import constrained_target, wall_force
from teleop_core.poses import PoseTwist
from teleop_core.zones import ZonesConfig

ZONES = {"enabled": True, "margin_m": 0.01,
         "zones": [{"kind": "half_space", "point_m": [0.654, 0, 0], "normal": [-1.0, 0, 0]}]}


def test_a_target_inside_the_band_is_projected_out_and_stops_approaching():
    zs = ZonesConfig(**ZONES).zone_set("slave")
    eps = np.array([0.0, 0.0, 0.0, 1.0])
    inside = PoseTwist(np.array([0.66, 0.1, 0.4]), eps, np.array([0.2, 0.1, 0.0]), np.zeros(3))
    out, moved = constrained_target(zs, inside)
    assert moved and zs.distance(out.position_m)[0] >= 0.01 - 1e-12
    assert out.linear_m_per_s[0] <= 0.0 and out.linear_m_per_s[1] == 0.1
    free = PoseTwist(np.array([0.5, 0.0, 0.4]), eps, np.ones(3), np.zeros(3))
    assert constrained_target(zs, free) == (free, False)


def test_the_wall_force_grows_with_penetration_and_vanishes_outside():
    zs = ZonesConfig(**ZONES).zone_set("master")
    f = [wall_force(zs, np.array([0.644 + d, 0, 0]), np.zeros(3))[0] for d in (0, 0.005, 0.01)]
    assert f[0] == 0.0 and f[2] < f[1] < 0.0, "pushes back along -x, harder deeper in"
    assert np.all(wall_force(zs, np.array([0.5, 0, 0]), np.ones(3)) == 0.0)


def _ctx(x_s, x_m, hand):
    cfg = load_config(None, {"control.zones": ZONES})
    return SimpleNamespace(config=cfg, records={"x_s": x_s, "x_m": x_m, "hand_wrench_m": hand})


def test_the_assertion_passes_only_when_the_slave_stays_out_and_the_force_grows():
    n = 200
    x_m = np.zeros((n, 3))
    x_m[:, 0] = np.linspace(0.60, 0.66, n)  # up to 16 mm into the band
    pen = np.maximum(0.0, 0.644 - (0.654 - x_m[:, 0]))
    hand = np.zeros((n, 6))
    hand[:, 0] = 1000.0 * pen
    x_s = x_m.copy()
    x_s[:, 0] = np.minimum(x_m[:, 0], 0.644)
    check = VirtualWall(min_clearance_mm=5.0, min_penetration_mm=5.0, min_force_n=5.0)
    assert check.evaluate(_ctx(x_s, x_m, hand)).passed
    assert not check.evaluate(_ctx(x_m, x_m, hand)).passed, "a slave inside the zone fails"
    assert not check.evaluate(_ctx(x_s, x_m, hand[::-1])).passed, "force not growing fails"
    assert binned_means(np.zeros(3), np.ones(3), 4) == []


def test_the_zones_are_drawn_in_the_recording(tmp_path):
    """open_sink logs every configured zone (and its band) into the .rrd's 3D scene."""
    from rerun.chunk import RrdReader

    from dashboards.record import open_sink
    from dashboards.recorder import paths
    from teleop_records.sink_config import SinkConfig

    zones = dict(ZONES, zones=[*ZONES["zones"],
                               {"kind": "box", "center_m": [0.5, 0.2, 0.3],
                                "half_extents_m": [0.05, 0.05, 0.05]},
                               {"kind": "sphere", "center_m": [0.5, -0.2, 0.3],
                                "radius_m": 0.05}])
    path = tmp_path / "zones.rrd"
    sink = open_sink(load_config(None, {"control.zones": zones}), SinkConfig(rrd_path=str(path)))
    sink.close()
    reader = RrdReader(path)
    store = reader.stream(store=reader.recordings()[0]).collect()
    root = f"{paths.ENVIRONMENT}/zones"
    table = store.reader(index=None, contents=f"{root}/**").to_arrow_table()
    names = set(table.column_names)
    for entity, archetype in (("0_half_space", "Boxes3D"), ("1_box", "Boxes3D"),
                              ("2_sphere", "Ellipsoids3D")):
        for part in ("zone", "band"):
            assert f"{root}/{entity}/{part}:{archetype}:half_sizes" in names, (entity, part)
