"""URDF text handling shared by the Pinocchio model and the MuJoCo plant.

Both engines read the *same* prepared URDF text, so that the controller's model and the
physics plant can never drift apart: ``package://`` and relative mesh paths resolved to
absolute ones, locked joints turned into fixed joints at their locked value, and the
arm's base pose expressed as a fixed joint from a new root link.
"""

from __future__ import annotations

import importlib.metadata
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tandem.errors import ModelError, ModelNotFoundError, UnknownFrameError

WORLD_LINK = "tandem_world"
UNLIMITED = 1e30
"""Written for an effort or velocity limit the URDF does not give (read back as inf)."""
UNLIMITED_ANGLE = 1e6
"""[rad] the position limits written for a continuous joint (read back as ±inf)."""
BASE_JOINT = "tandem_base_joint"

MAX_URDF_BYTES = 8 << 20
"""The largest URDF file read (8 MiB; example-robot-data's largest is 0.2 MiB): at most
this much + 1 byte is read, so a huge file is refused before it fills memory."""
MAX_URDF_JOINTS = 1000
"""The most ``<joint>`` elements (of any type) a URDF may have. Pinocchio's and MuJoCo's
URDF readers recurse along a chain, and Pinocchio's stack overflows (a crash, not an
error) near 4000 joints in a row; example-robot-data's largest file has 129."""
MAX_DOF = 128
"""The most degrees of freedom a model may have once its joints are locked (a revolute,
prismatic or continuous joint 1, a planar 3, a floating 6). Pinocchio's work area
(``Model.createData``) holds four nv×nv×nv tensors of second derivatives: about
64 nv³ bytes at its peak, 140 MB at 128 and 12 GB at 500. example-robot-data's largest
(TIAGo dual) has 101."""
_DOF = {"fixed": 0, "planar": 3, "floating": 6}  # any other type counts as 1


def read(path: Path) -> str:
    """The text of the URDF file at ``path``, refusing one over :data:`MAX_URDF_BYTES`."""
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_URDF_BYTES + 1)
    except OSError as exc:
        raise ModelNotFoundError(f"cannot read the URDF {str(path)!r}: {exc}") from None
    if len(data) > MAX_URDF_BYTES:
        raise ModelError(
            f"the URDF {str(path)!r} is larger than {MAX_URDF_BYTES >> 20} MiB "
            "(MAX_URDF_BYTES); a robot description is far smaller (is this the right file?)"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelError(f"the URDF {str(path)!r} is not UTF-8 text: {exc}") from None


def _check_size(joints: Sequence[ET.Element], source: str) -> None:
    """Refuse a model too large to build (see :data:`MAX_URDF_JOINTS`, :data:`MAX_DOF`),
    before Pinocchio reads it."""
    if len(joints) > MAX_URDF_JOINTS:
        raise ModelError(
            f"the URDF {source} has {len(joints)} joints; tandem reads at most "
            f"{MAX_URDF_JOINTS} (MAX_URDF_JOINTS)"
        )
    dof = sum(_DOF.get(joint.get("type", ""), 1) for joint in joints)
    if dof > MAX_DOF:
        raise ModelError(
            f"the URDF {source} has {dof} degrees of freedom; tandem builds at most "
            f"{MAX_DOF} (MAX_DOF: the dynamics' work area grows with the cube of it); "
            "lock the joints the task does not need (locked_joints=...)"
        )


@lru_cache(maxsize=1)
def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots/...``."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - declared dep
        raise ModelNotFoundError(
            "the example-robot-data package is not installed; `pip install example-robot-data`"
        ) from exc
    for rel in ("cmeel.prefix/share", "share"):
        share = Path(str(dist.locate_file(rel)))
        if (share / "example-robot-data" / "robots").is_dir():
            return share
    raise ModelNotFoundError(  # pragma: no cover - depends on the packaging
        "example-robot-data is installed but its robots folder was not found"
    )


def resolve_uri(uri: str, source_dir: Path, package_dirs: Sequence[Path]) -> str:
    """An absolute file path for a mesh ``uri`` (``package://``, ``file://`` or relative)."""
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        for root in package_dirs:
            candidate = root / rest
            if candidate.exists():
                return str(candidate.resolve())
        package = rest.split("/", 1)[0]
        raise ModelNotFoundError(
            f"cannot resolve {uri!r}: package {package!r} is not under any of "
            f"{[str(p) for p in package_dirs]}; pass package_dirs=[...] to from_urdf"
        )
    if uri.startswith("file://"):
        return uri[len("file://") :]
    path = Path(uri)
    return str(path if path.is_absolute() else (source_dir / path).resolve())


def _rpy_from_matrix(rot: NDArray[np.float64]) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes X, Y, Z) of a rotation matrix."""
    pitch = math.atan2(-rot[2, 0], math.hypot(rot[0, 0], rot[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:  # gimbal lock: put all of it into yaw
        roll = 0.0
        yaw = math.atan2(-rot[0, 1], rot[1, 1])
    else:
        roll = math.atan2(rot[2, 1], rot[2, 2])
        yaw = math.atan2(rot[1, 0], rot[0, 0])
    return roll, pitch, yaw


def _matrix_from_rpy(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _axis_rotation(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


def _origin(elem: ET.Element) -> NDArray[np.float64]:
    pose = np.eye(4)
    org = elem.find("origin")
    if org is not None:
        xyz = [float(v) for v in org.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in org.get("rpy", "0 0 0").split()]
        pose[:3, :3] = _matrix_from_rpy(*rpy)
        pose[:3, 3] = xyz
    return pose


def _set_origin(elem: ET.Element, pose: NDArray[np.float64]) -> None:
    org = elem.find("origin")
    if org is None:
        org = ET.SubElement(elem, "origin")
    org.set("xyz", " ".join(repr(float(v)) for v in pose[:3, 3]))
    org.set("rpy", " ".join(repr(float(v)) for v in _rpy_from_matrix(pose[:3, :3])))


@dataclass(frozen=True)
class PreparedUrdf:
    """A URDF ready for both engines."""

    xml: str
    """The prepared URDF text."""
    child_link: Mapping[str, str]
    """Joint name → its child link's name."""
    parent_link: Mapping[str, str]
    """Link name → the parent link of the joint that carries it (absent for the root)."""
    moving_joints: tuple[str, ...]
    """Names of the joints that move (not fixed, not locked), in file order."""
    unbounded_joints: tuple[str, ...] = ()
    """Continuous joints of the file, turned into revolute joints without position limits."""


def prepare(
    text: str,
    *,
    source_dir: Path,
    package_dirs: Sequence[Path],
    locked: Mapping[str, float],
    base_world: NDArray[np.float64] | None,
    source: str = "text",
) -> PreparedUrdf:
    """Resolve paths, lock joints and place the base; see the module docstring.

    ``source`` names the file in the messages. A model too large to build is refused
    here (:data:`MAX_URDF_JOINTS`, :data:`MAX_DOF`), before Pinocchio reads it.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the URDF {source} is not valid XML: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"the URDF's root element must be <robot>, got <{root.tag}>")
    all_joints = root.findall("joint")

    for mesh in root.iter("mesh"):
        uri = mesh.get("filename")
        if uri:
            mesh.set("filename", resolve_uri(uri, source_dir, package_dirs))

    joints = {j.get("name", ""): j for j in root.findall("joint")}
    unknown = sorted(set(locked) - set(joints))
    if unknown:
        raise UnknownFrameError(
            f"cannot lock {unknown}: no such joint; the joints are {sorted(joints)}"
        )
    for name, value in locked.items():
        joint = joints[name]
        kind = joint.get("type", "")
        pose = _origin(joint)
        axis_elem = joint.find("axis")
        axis = np.array(
            [
                float(v)
                for v in (
                    axis_elem.get("xyz", "1 0 0") if axis_elem is not None else "1 0 0"
                ).split()
            ]
        )
        motion = np.eye(4)
        if kind in ("revolute", "continuous"):
            motion[:3, :3] = _axis_rotation(axis, value)
        elif kind == "prismatic":
            motion[:3, 3] = value * axis / np.linalg.norm(axis)
        elif kind != "fixed":
            raise ModelError(f"cannot lock joint {name!r} of type {kind!r}")
        _set_origin(joint, pose @ motion)
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "calibration", "safety_controller"):
            for sub in joint.findall(tag):
                joint.remove(sub)
    _check_size(all_joints, source)  # the locked joints are fixed now

    unbounded = []
    for name, joint in joints.items():
        kind = joint.get("type", "")
        if kind in ("revolute", "continuous", "prismatic"):
            axis_elem = joint.find("axis")
            if axis_elem is not None:
                try:
                    values = [float(v) for v in axis_elem.get("xyz", "1 0 0").split()]
                except ValueError:
                    values = []
                if len(values) != 3 or not all(map(math.isfinite, values)) or not any(values):
                    raise ModelError(
                        f"joint {name!r} has the axis {axis_elem.get('xyz')!r}; "
                        "an axis must be three finite numbers, not all zero"
                    )
        if kind == "continuous":
            # A continuous joint becomes a revolute one without position limits, so that q
            # is an angle in both engines (Pinocchio would otherwise use (cos, sin) pairs).
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
            for key in ("effort", "velocity"):
                if limit.get(key) is None:
                    limit.set(key, repr(UNLIMITED))
            limit.set("lower", repr(-UNLIMITED_ANGLE))
            limit.set("upper", repr(UNLIMITED_ANGLE))
            unbounded.append(name)

    child_link = {}
    parent_link = {}
    for name, joint in joints.items():
        parent = joint.find("parent")
        child = joint.find("child")
        if parent is None or child is None:
            raise ModelError(f"joint {name!r} lacks a <parent> or <child> link")
        child_link[name] = child.get("link", "")
        parent_link[child.get("link", "")] = parent.get("link", "")

    if base_world is not None:
        links = [lk.get("name", "") for lk in root.findall("link")]
        roots = [lk for lk in links if lk not in parent_link]
        if len(roots) != 1:
            raise ModelError(f"the URDF must have exactly one root link, it has {roots}")
        if roots[0] == "world":
            # A root link called "world" *is* the world (MuJoCo maps it to its worldbody),
            # so the base pose goes into the joints that hang from it.
            for joint in joints.values():
                parent = joint.find("parent")
                if parent is not None and parent.get("link") == "world":
                    _set_origin(joint, base_world @ _origin(joint))
        else:
            world = ET.Element("link", {"name": WORLD_LINK})
            joint = ET.Element("joint", {"name": BASE_JOINT, "type": "fixed"})
            ET.SubElement(joint, "parent", {"link": WORLD_LINK})
            ET.SubElement(joint, "child", {"link": roots[0]})
            _set_origin(joint, base_world)
            root.insert(0, joint)
            root.insert(0, world)
            parent_link[roots[0]] = WORLD_LINK
            child_link[BASE_JOINT] = roots[0]

    moving = tuple(
        name for name, j in joints.items() if j.get("type") not in ("fixed", "floating", "planar")
    )
    try:
        xml = ET.tostring(root, encoding="unicode")
    except RecursionError:
        raise ModelError(f"the URDF {source} is nested too deeply to be a robot") from None
    return PreparedUrdf(
        xml=xml,
        child_link=child_link,
        parent_link=parent_link,
        moving_joints=moving,
        unbounded_joints=tuple(unbounded),
    )
