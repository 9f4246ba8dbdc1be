"""Forbidden zones: distances against independent oracles, normals and forces against finite
differences, the projection's guarantees, checked constructors and the configuration."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from teleop_core.zones import (
    Box,
    BoxConfig,
    HalfSpace,
    HalfSpaceConfig,
    Sphere,
    SphereConfig,
    ZonesConfig,
    ZoneSet,
)
from tests.support.strategies import uniform_quaternions, unit_vectors

FAST = settings(deadline=None, max_examples=60)
FD_STEP = 1e-6

coords = st.floats(-0.6, 0.6, allow_nan=False)
points = st.tuples(coords, coords, coords).map(np.array)
sizes = st.floats(0.02, 0.3)


@st.composite
def boxes(draw) -> Box:
    R = Rotation.from_quat(draw(uniform_quaternions())).as_matrix()
    half = (draw(sizes), draw(sizes), draw(sizes))
    return Box(draw(points) * 0.3, half, R)


@st.composite
def spheres(draw) -> Sphere:
    return Sphere(draw(points) * 0.3, draw(sizes))


@st.composite
def half_spaces(draw) -> HalfSpace:
    return HalfSpace(draw(points) * 0.3, draw(unit_vectors()) * draw(st.floats(0.1, 10.0)))


bounded_zones = st.one_of(boxes(), spheres())
any_zone = st.one_of(boxes(), spheres(), half_spaces())


def fd_gradient(f, p: np.ndarray, h: float = FD_STEP) -> np.ndarray:
    return np.array([(f(p + h * e) - f(p - h * e)) / (2 * h) for e in np.eye(3)])


def normal_variation(zone, p: np.ndarray, h: float = 10 * FD_STEP) -> float:
    """Largest change of the normal over a stencil ten times the finite-difference step: it
    bounds the finite-difference error (≤ L·FD_STEP/2 for a normal L-Lipschitz nearby)."""
    n = zone.outward_normal(p)
    return max(
        float(np.linalg.norm(zone.outward_normal(p + s * h * e) - n))
        for e in np.eye(3)
        for s in (-1.0, 1.0)
    )


def smooth_at(zone, p: np.ndarray) -> bool:
    """Away from the non-smooth set: no normal jump nearby, not at the surface."""
    return normal_variation(zone, p) < 1e-3 and abs(zone.signed_distance(p)) > 1e-4


# ---------------------------------------------------------------- signed distance


def box_surface_cloud(box: Box, n: int = 61) -> tuple[np.ndarray, float]:
    """Grid points on the six faces (common frame) and the grid's worst covering radius."""
    h = np.array(box.half_extents_m)
    u = np.linspace(-1.0, 1.0, n)
    a, b = (g.ravel() for g in np.meshgrid(u, u))
    faces = []
    for axis in range(3):
        i, j = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            q = np.zeros((a.size, 3))
            q[:, axis], q[:, i], q[:, j] = sign * h[axis], a * h[i], b * h[j]
            faces.append(q)
    R = np.array(box.R_base_box)
    cloud = np.concatenate(faces) @ R.T + np.array(box.center_m)
    spacing = 2.0 * h / (n - 1)
    return cloud, 0.5 * float(np.sqrt(np.sort(spacing)[1:] @ np.sort(spacing)[1:]))


@FAST
@given(box=boxes(), p=points)
def test_box_distance_matches_a_dense_surface_cloud(box, p):
    cloud, cover = box_surface_cloud(box)
    nearest = float(np.min(np.linalg.norm(cloud - p, axis=1)))
    R = np.array(box.R_base_box)
    q = R.T @ (p - np.array(box.center_m))
    inside = bool(np.all(np.abs(q) <= np.array(box.half_extents_m)))
    d = box.signed_distance(p)
    assert abs(d) <= nearest + 1e-12
    assert abs(d) >= nearest - cover - 1e-12
    if abs(d) > 1e-9:
        assert (d < 0) == inside


@FAST
@given(sphere=spheres(), u=unit_vectors(), t=st.floats(0.0, 1.0), plane=half_spaces(), p=points)
def test_sphere_and_half_space_distances(sphere, u, t, plane, p):
    c = np.array(sphere.center_m)
    assert sphere.signed_distance(c + t * u) == pytest.approx(t - sphere.radius_m, abs=1e-12)
    # An independent oracle for the plane: the distance to its closest point, signed.
    point, n = np.array(plane.point_m), np.array(plane.normal)
    foot = p - ((p - point) @ n) * n
    assert abs((foot - point) @ n) < 1e-12
    expected = math.copysign(np.linalg.norm(p - foot), (p - point) @ n)
    assert plane.signed_distance(p) == pytest.approx(expected, abs=1e-12)


def test_box_distance_against_an_optimiser_outside():
    box = Box((0.1, -0.2, 0.3), (0.1, 0.2, 0.05), Rotation.from_euler("xyz", [20, -40, 70],
                                                                        degrees=True).as_matrix())
    R, c, h = np.array(box.R_base_box), np.array(box.center_m), np.array(box.half_extents_m)
    for p in np.random.default_rng(1).uniform(-0.8, 0.8, size=(20, 3)):
        res = minimize(lambda q, p=p: np.sum((R @ q + c - p) ** 2), np.zeros(3),
                       bounds=list(zip(-h, h, strict=True)), method="L-BFGS-B",
                       options={"ftol": 1e-15, "gtol": 1e-12})
        if box.signed_distance(p) > 0:
            assert box.signed_distance(p) == pytest.approx(math.sqrt(res.fun), abs=1e-6)


# ---------------------------------------------------------------- normals


@FAST
@given(zone=any_zone, p=points)
def test_outward_normal_is_the_gradient_of_the_signed_distance(zone, p):
    n = zone.outward_normal(p)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    assume(smooth_at(zone, p))
    tol = 1e-7 + normal_variation(zone, p)  # C¹ only, e.g. outside a box next to an edge
    np.testing.assert_allclose(n, fd_gradient(zone.signed_distance, p), atol=tol)


def test_normals_on_the_non_smooth_sets_are_the_documented_subgradients():
    box = Box((0.0, 0.0, 0.0), (0.5, 1.0, 2.0))
    assert box.outward_normal([0.0, 0.0, 0.0]).tolist() == [1.0, 0.0, 0.0]  # x face (0.5 deep)
    assert box.outward_normal([0.0, -0.75, 1.75]).tolist() == [0.0, -1.0, 0.0]  # y/z tie: y
    assert box.outward_normal([-0.5, -1.0, -2.0]).tolist() == [-1.0, 0.0, 0.0]  # corner
    assert box.signed_distance([-0.5, -1.0, -2.0]) == 0.0
    np.testing.assert_allclose(box.outward_normal([0.6, 1.1, 0.0]), [1 / 2**0.5, 1 / 2**0.5, 0])
    assert box.signed_distance([0.6, 1.1, 0.0]) == pytest.approx(0.1 * 2**0.5)
    assert Sphere((1.0, 2.0, 3.0), 0.5).outward_normal([1.0, 2.0, 3.0]).tolist() == [0, 0, 1]
    wall = HalfSpace((0.0, 0.0, 0.1), (0.0, 0.0, 3.0))  # normal into the allowed side
    assert wall.signed_distance([5.0, -5.0, 0.0]) == pytest.approx(-0.1)
    assert wall.outward_normal([0.0, 0.0, 0.0]).tolist() == [0.0, 0.0, 1.0]


# ---------------------------------------------------------------- force and energy


@st.composite
def zone_sets(draw, zone=any_zone, max_zones: int = 3) -> ZoneSet:
    zones = draw(st.lists(zone, min_size=1, max_size=max_zones))
    return ZoneSet(zones, draw(st.floats(0.005, 0.05)), draw(st.floats(10.0, 5000.0)), 0.0)


@st.composite
def near_band_points(draw, zs: ZoneSet) -> np.ndarray:
    """A random point moved along zone 0's normal to a depth around its margin band."""
    p = draw(points)
    zone = zs.zones[0]
    depth = draw(st.floats(-0.05, 1.5 * zs.margin_m))
    return p + (depth - zone.signed_distance(p)) * zone.outward_normal(p)


@FAST
@given(data=st.data())
def test_force_is_minus_the_gradient_of_the_energy(data):
    zs = data.draw(zone_sets())
    p = data.draw(near_band_points(zs))
    for zone in zs.zones:
        d = zone.signed_distance(p)
        assume(abs(d - zs.margin_m) > 1e-5)
        assume(d > zs.margin_m or smooth_at(zone, p))
    force = zs.potential_force(p, np.zeros(3))
    expected = -fd_gradient(zs.potential_energy, p)
    curvature = sum(normal_variation(z, p) for z in zs.zones)
    tol = (1e-7 + curvature) * zs.stiffness_n_per_m * zs.margin_m + 1e-6
    np.testing.assert_allclose(force, expected, atol=tol)


@FAST
@given(data=st.data())
def test_no_force_and_no_energy_outside_every_band(data):
    zs = data.draw(zone_sets())
    p = data.draw(st.one_of(points, near_band_points(zs)))
    v = data.draw(points)
    outside = zs.distance(p)[0] >= zs.margin_m
    assert (zs.penetration(p) == 0.0) == outside
    if outside:
        assert zs.potential_force(p, v).tolist() == [0.0, 0.0, 0.0]
        assert zs.potential_energy(p) == 0.0


@pytest.mark.parametrize(
    "zone",
    [HalfSpace((0, 0, 0.1), (0, 1, 1)), Sphere((0.1, 0, 0), 0.2),
     Box((0, 0, 0), (0.1, 0.2, 0.3), Rotation.from_euler("z", 30, degrees=True).as_matrix())],
)
def test_force_grows_with_penetration_and_damping_only_resists_approach(zone):
    zs = ZoneSet([zone], margin_m=0.02, stiffness_n_per_m=500.0, damping_n_s_per_m=10.0)
    start = np.array([0.05, 0.4, 0.35])
    n0 = zone.outward_normal(start)
    surface = start - zone.signed_distance(start) * n0
    magnitudes = []
    for depth in np.linspace(0.019, -0.05, 12):  # from the band's edge to inside the zone
        p = surface + depth * n0
        f = zs.potential_force(p, np.zeros(3))
        assert f @ zone.outward_normal(p) > 0.0
        assert np.linalg.norm(f) == pytest.approx(500.0 * zs.penetration(p))
        magnitudes.append(np.linalg.norm(f))
        n = zone.outward_normal(p)
        approach, recede = zs.potential_force(p, -0.1 * n), zs.potential_force(p, 0.1 * n)
        np.testing.assert_allclose(approach - f, 10.0 * 0.1 * n, atol=1e-12)
        np.testing.assert_allclose(recede, f, atol=1e-12)
    assert np.all(np.diff(magnitudes) > 0.0)


# ---------------------------------------------------------------- projection


def assert_outside(zs: ZoneSet, p: np.ndarray) -> None:
    for zone in zs.zones:
        assert zone.signed_distance(p) >= zs.margin_m - 1e-9


@FAST
@given(data=st.data())
def test_projection_leaves_every_band_of_overlapping_bounded_zones(data):
    zs = data.draw(zone_sets(bounded_zones, max_zones=4))
    p = data.draw(st.one_of(points.map(lambda q: q * 0.3), near_band_points(zs)))
    result = zs.project_full(p)
    assert result.feasible
    assert_outside(zs, result.point)
    # No point closer than the deepest single penetration can be outside every band.
    assert np.linalg.norm(result.point - p) >= zs.penetration(p) - 1e-9
    assert result.moved == (zs.penetration(p) > 1e-10)


@FAST
@given(data=st.data())
def test_projection_with_a_floor_and_objects_on_it(data):
    floor = HalfSpace((0.0, 0.0, -0.1), (0.0, 0.0, 1.0))
    objects = data.draw(st.lists(bounded_zones, min_size=1, max_size=3))
    zs = ZoneSet([floor, *objects], data.draw(st.floats(0.005, 0.05)), 1000.0, 0.0)
    p = data.draw(points) * 0.4
    result = zs.project_full(p)
    assert result.feasible
    assert_outside(zs, result.point)


@FAST
@given(zs=zone_sets(), p=points)
def test_projection_is_the_identity_outside_the_bands(zs, p):
    assume(zs.distance(p)[0] >= zs.margin_m)
    q, moved = zs.project(p)
    assert q is p and not moved


@FAST
@given(zone=any_zone, p=points, margin=st.floats(0.0, 0.05))
def test_projection_out_of_one_zone_is_exact(zone, p, margin):
    zs = ZoneSet([zone], margin, 100.0, 1.0)
    q, _ = zs.project(p)
    assert zone.signed_distance(q) == pytest.approx(max(margin, zone.signed_distance(p)),
                                                    abs=1e-9)
    assert np.linalg.norm(q - p) == pytest.approx(zs.penetration(p), abs=1e-9)


@FAST
@given(planes=st.lists(half_spaces(), min_size=2, max_size=3), p=points)
def test_projection_onto_half_spaces_is_the_closest_point(planes, p):
    normals = np.array([h.normal for h in planes])
    assume(np.linalg.svd(normals, compute_uv=False)[-1] > 0.2)  # a proper wedge or corner
    zs = ZoneSet(planes, 0.01, 100.0, 0.0)
    q, _ = zs.project(p)
    cons = [{"type": "ineq", "fun": lambda y, h=h: h.signed_distance(y) - 0.01} for h in planes]
    oracle = minimize(lambda y: np.sum((y - p) ** 2), p, constraints=cons, method="SLSQP",
                      options={"ftol": 1e-14, "maxiter": 200})
    assert_outside(zs, q)
    assert np.linalg.norm(q - p) <= np.linalg.norm(oracle.x - p) + 1e-6


def test_projection_of_a_point_inside_a_box_standing_on_a_floor():
    floor = HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    box = Box((0.5, 0.0, 0.1), (0.05, 0.05, 0.1))
    zs = ZoneSet([floor, box], 0.01, 1000.0, 0.0)
    # Nearest box face: the bottom one, which the floor contradicts; the best exit is the
    # x- side face, lifted to the floor's band.
    result = zs.project_full(np.array([0.49, 0.0, 0.005]))
    assert result.feasible and result.method == "ray"
    np.testing.assert_allclose(result.point, [0.44, 0.0, 0.01], atol=1e-9)


def test_projection_between_facing_walls_too_close_is_flagged():
    zs = ZoneSet([HalfSpace((0, 0, 0), (0, 0, 1)), HalfSpace((0, 0, 0.015), (0, 0, -1))],
                 0.01, 100.0, 0.0)
    p = np.array([0.0, 0.0, 0.002])
    result = zs.project_full(p)
    assert not result.feasible and result.method == "best_effort"
    assert zs.penetration(result.point) <= zs.penetration(p)


# ---------------------------------------------------------------- construction and config


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Sphere((0, 0, 0), 0.0), "radius_m"),
        (lambda: Sphere((0, 0, 0), math.nan), "radius_m"),
        (lambda: Sphere((0, 0), 1.0), "center_m"),
        (lambda: Box((0, 0, 0), (0.1, -0.1, 0.1)), "half_extents_m"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), np.diag([1.0, 1.0, -1.0])), "R_base_box"),
        (lambda: Box((0, math.inf, 0), (0.1, 0.1, 0.1)), "center_m"),
        (lambda: HalfSpace((0, 0, 0), (0, 0, 0)), "normal"),
        (lambda: HalfSpace((0, 0, math.nan), (0, 0, 1)), "point_m"),
        (lambda: ZoneSet([Sphere((0, 0, 0), 1.0)], -0.01, 1.0, 1.0), "margin_m"),
        (lambda: ZoneSet([Sphere((0, 0, 0), 1.0)], 0.01, math.inf, 1.0), "stiffness_n_per_m"),
        (lambda: ZoneSet(["sphere"], 0.01, 1.0, 1.0), "zones[0]"),
    ],
)
def test_checked_constructors_name_the_argument(make, name):
    with pytest.raises(ValueError, match="^" + re.escape(name) + ":"):
        make()


def test_describe_is_plain_data_with_a_scalar_last_quaternion():
    R = Rotation.from_euler("xyz", [10, 20, 30], degrees=True)
    box = Box((0.1, 0.2, 0.3), (0.1, 0.2, 0.3), R.as_matrix())
    zs = ZoneSet([box, Sphere((0, 0, 1), 0.2), HalfSpace((0, 0, 0), (0, 0, 2))], 0.01, 1, 1)
    data = json.loads(json.dumps(zs.describe()))
    quat = data["zones"][0]["quaternion_base_box"]
    assert Rotation.from_quat(quat).approx_equal(R, atol=1e-9)
    assert data["zones"][1] == {"kind": "sphere", "center_m": [0, 0, 1], "radius_m": 0.2}
    assert data["zones"][2]["normal"] == [0.0, 0.0, 1.0]


@pytest.mark.parametrize(
    ("zone", "field"),
    [
        ({"kind": "sphere", "center_m": [0, 0, 0], "radius_m": 0.0}, "radius_m"),
        ({"kind": "box", "center_m": [0, 0, 0], "half_extents_m": [1, 0, 1]}, "half_extents_m"),
        ({"kind": "box", "center_m": [0, 0, "nan"], "half_extents_m": [1, 1, 1]}, "center_m"),
        ({"kind": "half_space", "point_m": [0, 0, 0], "normal": [0, 0, 0]}, "normal"),
        ({"kind": "sphere", "center_m": [0, 0, 0], "radius_m": 1, "colour": 1}, "colour"),
        ({"kind": "cylinder", "center_m": [0, 0, 0]}, "zones"),
    ],
)
def test_config_errors_name_the_field(zone, field):
    with pytest.raises(ValidationError) as err:
        ZonesConfig.model_validate({"enabled": True, "zones": [zone]})
    assert any(field in map(str, e["loc"]) for e in err.value.errors())


def test_config_builds_each_sides_zone_set():
    cfg = ZonesConfig.model_validate({
        "enabled": True,
        "margin_m": 0.02,
        "master_stiffness_n_per_m": 300.0,
        "slave_damping_n_s_per_m": 40.0,
        "zones": [
            {"kind": "half_space", "point_m": [0, 0, 0], "normal": [0, 0, 1]},
            {"kind": "box", "center_m": [0.5, 0, 0.1], "half_extents_m": [0.1, 0.2, 0.1],
             "rotation_rpy_deg": [0, 0, 90]},
            {"kind": "sphere", "center_m": [0, 0.5, 0.2], "radius_m": 0.05},
        ],
    })
    master, slave = cfg.zone_set("master"), cfg.zone_set("slave")
    assert (master.stiffness_n_per_m, master.damping_n_s_per_m) == (300.0, 5.0)
    assert (slave.stiffness_n_per_m, slave.damping_n_s_per_m) == (3000.0, 40.0)
    assert master.margin_m == slave.margin_m == 0.02
    assert [type(z) for z in master.zones] == [HalfSpace, Box, Sphere]
    box = master.zones[1]  # yaw 90°: the box's x axis is the base y axis
    assert box.signed_distance([0.5, 0.25, 0.1]) == pytest.approx(0.15)
    assert box.signed_distance([0.75, 0.0, 0.1]) == pytest.approx(0.05)
    assert box.signed_distance([0.65, 0.0, 0.1]) == pytest.approx(-0.05)
    with pytest.raises(ValueError, match="side"):
        cfg.zone_set("operator")
    assert ZonesConfig(zones=cfg.zones).zone_set("slave") is None  # disabled by default
    assert ZonesConfig(enabled=True).zone_set("master") is None  # no zones
    assert isinstance(cfg.zones[2], SphereConfig) and isinstance(cfg.zones[0], HalfSpaceConfig)
    assert isinstance(cfg.zones[1], BoxConfig)
