"""sim_hw URDF generation: rpy conversion, the Kraft file's content, the iiwa tool tip."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest
from scipy.spatial.transform import Rotation

from sim_hw.iiwa_urdf import iiwa_urdf, iiwa_urdf_path
from sim_hw.kraft_urdf import KRAFT_TOOL_LINK, dh_origin, kraft_urdf, kraft_urdf_path
from sim_hw.physics import PhysicsConfig, make_client
from sim_hw.urdf_util import matrix_from_rpy, rpy_from_matrix
from teleop_core.kinematics import kraft_master


def test_rpy_round_trip_random_and_gimbal_lock():
    rng = np.random.default_rng(3)
    mats = list(Rotation.random(200, random_state=rng).as_matrix())
    for pitch in (math.pi / 2, -math.pi / 2):
        for yaw in (0.3, -2.0):
            mats.append(Rotation.from_euler("ZYX", [yaw, pitch, 0.7]).as_matrix())
    for R in mats:
        np.testing.assert_allclose(matrix_from_rpy(rpy_from_matrix(R)), R, atol=1e-12)


def test_matrix_from_rpy_is_fixed_axis_xyz():
    rpy = [0.3, -0.4, 1.1]
    expected = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, then y, then z
    np.testing.assert_allclose(matrix_from_rpy(rpy), expected, atol=1e-12)


def test_dh_origin_of_a_rotated_offset_row():
    xyz, rpy = dh_origin(math.pi / 2, 0.1, 0.2, math.pi / 2)
    np.testing.assert_allclose(xyz, [0.1, -0.2, 0.0], atol=1e-15)
    rot_x = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    rot_z = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    np.testing.assert_allclose(matrix_from_rpy(rpy), rot_x @ rot_z, atol=1e-12)


def test_kraft_urdf_joints_limits_masses():
    root = ET.fromstring(kraft_urdf())
    joints = {j.get("name"): j for j in root.findall("joint")}
    model = kraft_master()
    for i, mj in enumerate(model.joints):
        limit = joints[f"kraft_joint_{i + 1}"].find("limit")
        assert float(limit.get("lower")) == pytest.approx(mj.lower_rad)
        assert float(limit.get("upper")) == pytest.approx(mj.upper_rad)
        assert float(limit.get("effort")) == (mj.effort_limit_nm if mj.actuated else 0.0)
    assert joints["kraft_tool_joint"].get("type") == "fixed"
    transmitted = {t.find("joint").get("name") for t in root.iter("transmission")}
    assert transmitted == {f"kraft_joint_{i}" for i in range(1, 6)}
    links = {ln.get("name"): ln for ln in root.iter("link")}
    assert KRAFT_TOOL_LINK in links
    for i in range(1, 7):
        mass = float(links[f"kraft_link_{i}"].find("inertial/mass").get("value"))
        assert 0.1 <= mass <= 0.8


def test_kraft_urdf_cached_file_is_stable():
    a, b = kraft_urdf_path(), kraft_urdf_path()
    assert a == b
    with open(a) as f:
        assert f.read() == kraft_urdf()


def test_kraft_inertias_loaded_as_written():
    client = make_client(PhysicsConfig(), (0.0, 0.0, 0.0))
    body = client.loadURDF(kraft_urdf_path(), useFixedBase=True,
                           flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
    root = ET.fromstring(kraft_urdf())
    links = {ln.get("name"): ln for ln in root.iter("link")}
    for j in range(6):
        inertia = links[f"kraft_link_{j + 1}"].find("inertial/inertia")
        written = [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")]
        np.testing.assert_allclose(client.getDynamicsInfo(body, j)[2], written, rtol=1e-6)
    client.disconnect()


def test_iiwa_tool_tip_adds_collision_only():
    text = iiwa_urdf(0.12, 0.02)
    with open(iiwa_urdf_path()) as f:
        original = ET.fromstring(f.read())
    variant = ET.fromstring(text)
    for a, b in zip(original.iter("link"), variant.iter("link"), strict=True):
        assert ET.tostring(a.find("inertial")) == ET.tostring(b.find("inertial"))
    link7 = next(ln for ln in variant.iter("link") if ln.get("name") == "lbr_iiwa_link_7")
    assert len(link7.findall("collision")) == 2
    for mesh in variant.iter("mesh"):
        assert os.path.isabs(mesh.get("filename"))
    with pytest.raises(ValueError, match="length_m"):
        iiwa_urdf(0.01, 0.02)
