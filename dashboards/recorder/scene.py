"""The static part of a recording: both arms from their URDFs, the environment, glyphs.

Each arm is loaded with Rerun's URDF support (``rr.urdf.UrdfTree``, the same loader as
``rr.log_file_from_path``): geometry under ``/<side>/<robot name>/...``, link frames as
*named* transform frames prefixed ``master/`` or ``slave/``, the joint origins as static
transforms on ``/<side>/tf_static``. The root link is attached to the site's space
(``tf#/master`` or ``tf#/slave``) by a static transform on ``/<side>/mount``; the joints are
then animated by logging ``Transform3D`` with ``parent_frame``/``child_frame`` set, one entity
per joint (``/<side>/joints/<joint>``, see :func:`dashboards.recorder.columns.joint_columns`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from dashboards.recorder import paths

__all__ = ["ARM_COLOURS", "ArmScene", "JointSpec", "log_arm", "log_environment", "log_glyphs",
           "paint_bare_visuals"]

_MOVING = ("revolute", "continuous")
#: Colour of the visuals that their URDF leaves without a material (the generated Kraft
#: URDF has none: Rerun would draw it white on the viewer's white background).
ARM_COLOURS: dict[str, tuple[int, int, int]] = {"master": (70, 110, 170), "slave": (150, 150, 160)}
_GEOMETRY_ARCHETYPES = {"cylinder": rr.Cylinders3D, "box": rr.Boxes3D, "sphere": rr.Ellipsoids3D}


@dataclass(frozen=True)
class JointSpec:
    """What animating one revolute joint needs: its URDF origin (as Rerun computes it, from
    ``compute_transform(0)``), unit axis and the two named frames it connects."""

    name: str
    translation: np.ndarray
    quat_origin_xyzw: np.ndarray
    axis: np.ndarray
    parent_frame: str
    child_frame: str

    @staticmethod
    def of(joint) -> JointSpec:
        if joint.joint_type not in ("revolute", "continuous"):
            raise ValueError(f"joint_names: {joint.name} is {joint.joint_type}, not revolute")
        zero = joint.compute_transform(0.0, clamp=False)
        translation = np.asarray(zero.translation.as_arrow_array().to_pylist()[0], dtype=float)
        quat = np.asarray(zero.quaternion.as_arrow_array().to_pylist()[0], dtype=float)
        axis = np.asarray(joint.axis, dtype=float)
        return JointSpec(joint.name, translation, quat, axis / np.linalg.norm(axis),
                         zero.parent_frame.as_arrow_array().to_pylist()[0],
                         zero.child_frame.as_arrow_array().to_pylist()[0])


@dataclass(frozen=True)
class ArmScene:
    """One arm as logged: its side, URDF tree and the moving joints in ``q`` column order."""

    side: str
    tree: rr.urdf.UrdfTree
    joints: tuple[JointSpec, ...]

    @property
    def root_frame(self) -> str:
        return self.tree.frame_prefix + self.tree.root_link().name


def log_arm(
    rec: rr.RecordingStream, side: str, urdf_path: str,
    joint_names: Sequence[str] | None = None,
) -> ArmScene:
    """Log one arm's URDF into its space and attach it; returns the joints to animate.

    ``joint_names`` gives the order of the columns of ``q`` (default: the moving joints in
    URDF order); an unknown name raises ``ValueError`` naming it.
    """
    space = f"/{side}"
    tree = rr.urdf.UrdfTree.from_file_path(
        urdf_path, side, frame_prefix=f"{side}/",
        static_transform_entity_path=f"{space}/tf_static",
    )
    tree.log_urdf_to_recording(rec)
    if joint_names is None:
        joints = tuple(j for j in tree.joints() if j.joint_type in _MOVING)
    else:
        found = [tree.get_joint_by_name(name) for name in joint_names]
        missing = [n for n, j in zip(joint_names, found, strict=True) if j is None]
        if missing:
            raise ValueError(f"joint_names: not in {urdf_path}: {missing}")
        joints = tuple(found)
    arm = ArmScene(side, tree, tuple(JointSpec.of(j) for j in joints))
    paint_bare_visuals(rec, tree, urdf_path, ARM_COLOURS.get(side, (150, 150, 160)))
    rec.log(f"{space}/mount", rr.Transform3D(
        parent_frame=f"tf#{space}", child_frame=arm.root_frame), static=True)
    rec.log(space, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return arm


def paint_bare_visuals(rec: rr.RecordingStream, tree: rr.urdf.UrdfTree, urdf_path: str,
                       colour: tuple[int, int, int]) -> int:
    """Give every visual of ``urdf_path`` that has no ``<material>`` the colour ``colour``,
    drawn solid (a static update of the entity Rerun's loader logged; its default is a
    wireframe-like translucent white); returns how many."""
    painted = 0
    for link in ET.parse(urdf_path).getroot().iter("link"):
        by_index = {p.rsplit("_", 1)[-1]: p for p in tree.get_visual_geometry_paths(
            link.get("name"))}
        for i, visual in enumerate(link.iter("visual")):
            geometry = visual.find("geometry")
            if visual.find("material") is not None or geometry is None or len(geometry) == 0:
                continue
            path = by_index.get(str(i))
            shape = geometry[0].tag
            if path is None:
                continue
            if shape == "mesh":
                rec.log(path, rr.Asset3D.from_fields(albedo_factor=[*colour, 255]), static=True)
            elif shape in _GEOMETRY_ARCHETYPES:
                rec.log(path, _GEOMETRY_ARCHETYPES[shape].from_fields(
                    colors=[colour], fill_mode="solid"), static=True)
            else:
                continue
            painted += 1
    return painted


def _box(lo, hi) -> rr.Boxes3D:
    centre = [0.5 * (a + b) for a, b in zip(lo, hi, strict=True)]
    half = [0.5 * (b - a) for a, b in zip(lo, hi, strict=True)]
    return rr.Boxes3D(centers=[centre], half_sizes=[half], colors=[(153, 128, 102, 160)],
                      fill_mode="solid")


def log_environment(rec: rr.RecordingStream, env) -> None:
    """Table and wall boxes of a ``sim_hw.environment.EnvironmentConfig`` (slave space)."""
    if env.table_enabled:
        z = env.table_top_z_m
        (x0, x1), (y0, y1) = env.table_x_range_m, env.table_y_range_m
        rec.log(f"{paths.ENVIRONMENT}/table",
                _box((x0, y0, z - env.table_thickness_m), (x1, y1, z)), static=True)
    if env.wall_enabled:
        y0, y1 = env.wall_y_range_m
        rec.log(f"{paths.ENVIRONMENT}/wall",
                _box((env.wall_x_m, y0, env.wall_bottom_z_m),
                     (env.wall_x_m + env.wall_thickness_m, y1, env.wall_top_z_m)),
                static=True)


def log_glyphs(rec: rr.RecordingStream, master_tool_frame: str | None) -> None:
    """Axes of both tool poses (the slave's labelled; the master's, mapped into the common
    frame, smaller and blue), the operator target's marker, the master tool's axes."""
    rec.log(paths.TOOL_SLAVE, rr.TransformAxes3D(0.08), rr.Points3D(
        [[0.0, 0.0, 0.0]], radii=[0.004], colors=[(200, 90, 0)], labels=["slave tool"],
        show_labels=True), static=True)
    rec.log(paths.TOOL_MASTER, rr.TransformAxes3D(0.05), rr.Points3D(  # no label: it
        [[0.0, 0.0, 0.0]], radii=[0.004], colors=[(31, 119, 180)]), static=True)  # overlaps
    rec.log(paths.OPERATOR_TARGET, rr.Points3D(
        [[0.0, 0.0, 0.0]], radii=[0.008], colors=[(200, 40, 20)],
        labels=["operator's hand target"], show_labels=True), static=True)
    if master_tool_frame is not None:
        rec.log(f"{paths.MASTER}/tool_axes", rr.CoordinateFrame(master_tool_frame),
                rr.TransformAxes3D(0.05), static=True)
