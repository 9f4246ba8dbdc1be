"""The slave's URDF: pybullet_data's ``kuka_iiwa/model.urdf``, optionally with a tool tip.

The tool tip is a capsule-shaped **collision shape added to** ``lbr_iiwa_link_7`` (no extra
body, no extra link, no change to any ``<inertial>``): the arm's masses and inertias, hence
the gravity model and the mass matrix, are exactly those of the original file (loaded with
``URDF_USE_INERTIA_FROM_FILE``). The capsule runs along link 7's z axis from the flange
face (z = 0.045 m, the end of the link-7 mesh) to the tip point at z = ``length_m``, radius
``radius_m``. Without it, contact with a vertical wall in front of the arm happens on the
bulky wrist links 5-6 first (radius ~7 cm), which a wrist F/T sensor cannot see.

The generated file refers to the meshes of pybullet_data by absolute path and lives in the
model cache (:mod:`sim_hw._cache`). With ``length_m = 0`` the original file is used as is.
"""

from __future__ import annotations

import os

import pybullet_data

from sim_hw._cache import cached_text_file
from sim_hw.urdf_util import fmt

__all__ = ["IIWA_FLANGE_Z_M", "IIWA_TOOL_LINK_INDEX", "iiwa_urdf", "iiwa_urdf_path"]

#: The flange face (end of the link-7 mesh) on link 7's z axis (m).
IIWA_FLANGE_Z_M = 0.045
#: pybullet link index of lbr_iiwa_link_7 (the tool frame of ``teleop_core``'s slave_arm()).
IIWA_TOOL_LINK_INDEX = 6
_LINK7_OPEN = '<link name="lbr_iiwa_link_7">'


def _original_path() -> str:
    return os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")


def iiwa_urdf(length_m: float, radius_m: float) -> str:
    """The URDF text with a tool-tip capsule on link 7 (see the module docstring)."""
    if length_m <= IIWA_FLANGE_Z_M:
        raise ValueError(f"length_m: must exceed the flange offset {IIWA_FLANGE_Z_M} m")
    if radius_m <= 0.0:
        raise ValueError("radius_m: must be positive")
    with open(_original_path()) as f:
        text = f.read()
    mesh_dir = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "meshes")
    text = text.replace('filename="meshes/', f'filename="{mesh_dir}/')
    start = text.index(_LINK7_OPEN)
    end = text.rindex("\n", start, text.index("</link>", start)) + 1
    cyl = length_m - IIWA_FLANGE_Z_M
    tip = (
        "    <!-- tool tip (sim_hw): collision only, inertia of link 7 unchanged -->\n"
        "    <collision>\n"
        f'      <origin rpy="0 0 0" xyz="0 0 {fmt(IIWA_FLANGE_Z_M + 0.5 * cyl)}"/>\n'
        f'      <geometry><capsule radius="{fmt(radius_m)}" length="{fmt(cyl)}"/></geometry>\n'
        "    </collision>\n"
        "    <visual>\n"
        f'      <origin rpy="0 0 0" xyz="0 0 {fmt(IIWA_FLANGE_Z_M + 0.5 * cyl)}"/>\n'
        f'      <geometry><capsule radius="{fmt(radius_m)}" length="{fmt(cyl)}"/></geometry>\n'
        "    </visual>\n"
    )
    return text[:end] + tip + text[end:]


def iiwa_urdf_path(length_m: float = 0.0, radius_m: float = 0.02) -> str:
    """Path of the slave URDF: the original for ``length_m == 0``, else the cached variant."""
    if length_m == 0.0:
        return _original_path()
    return cached_text_file("kuka_iiwa_tool", iiwa_urdf(length_m, radius_m))
