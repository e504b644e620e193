"""Building ArmModels: the named robots, and any URDF."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tandem import _checks
from tandem.errors import ModelNotFoundError
from tandem.robots import _urdf, model, planar2
from tandem.robots.model import ArmModel


@dataclass(frozen=True)
class _Entry:
    urdf: str  # path inside example-robot-data's robots folder ("" for built-in)
    ee_frame: str
    locked: tuple[str, ...] = ()
    task_rows: tuple[int, ...] = (0, 1, 2, 3, 4, 5)


ROBOTS: dict[str, _Entry] = {
    "panda": _Entry(
        "panda_description/urdf/panda.urdf",
        "panda_hand",
        locked=("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur5": _Entry("ur_description/urdf/ur5_robot.urdf", "ee_link"),
    "planar2": _Entry("", planar2.EE_FRAME, task_rows=planar2.TASK_ROWS),
}
"""The robots that :func:`load` knows by name."""


def _locked_map(locked_joints: Sequence[str] | Mapping[str, float]) -> dict[str, float]:
    if isinstance(locked_joints, Mapping):
        return {
            str(k): _checks.scalar(v, f"locked_joints[{k!r}]") for k, v in locked_joints.items()
        }
    if isinstance(locked_joints, str):
        return {locked_joints: 0.0}
    return {str(name): 0.0 for name in locked_joints}


def _base(base: ArrayLike | None) -> np.ndarray:
    return np.eye(4) if base is None else _checks.pose(base, "base (4×4 pose in the world)")


def _build(
    text: str,
    ee_frame: str,
    *,
    name: str,
    urdf_path: Path | None,
    locked_joints: Sequence[str] | Mapping[str, float],
    base: ArrayLike | None,
    package_dirs: Sequence[str | Path],
    task_rows: Sequence[int],
    armature: ArrayLike | None,
    damping: ArrayLike | None,
) -> ArmModel:
    base_world = _base(base)
    locked = _locked_map(locked_joints)
    source_dir = urdf_path.parent if urdf_path is not None else Path.cwd()
    dirs = [Path(p) for p in package_dirs]
    dirs += [source_dir, *source_dir.parents][:4]
    dirs.append(_urdf.example_robot_data_share())
    prepared = _urdf.prepare(
        text,
        source_dir=source_dir,
        package_dirs=dirs,
        locked=locked,
        base_world=base_world,
        source=repr(str(urdf_path)) if urdf_path is not None else repr(name),
    )
    return ArmModel(
        prepared,
        ee_frame,
        name=name,
        urdf_path=urdf_path,
        base_world=base_world,
        locked_joints=locked,
        task_rows=task_rows,
        armature=armature,
        damping=damping,
    )


def load(
    name: str,
    *,
    base: ArrayLike | None = None,
    armature: ArrayLike | None = None,
    damping: ArrayLike | None = None,
) -> ArmModel:
    """A named robot: ``"panda"``, ``"ur5"`` or ``"planar2"``.

    Args:
        name: the robot's name (see :data:`ROBOTS`).
        base: the 4×4 pose of the arm's base in the world; None is the identity.
        armature: rotor inertia added to each joint, a scalar (every joint) or one value
            per joint (nv), ≥ 0 [kg m² for a revolute joint, kg for a prismatic one];
            None is 0. It is part of D(q), so of every dynamics term and of V.
        damping: viscous joint damping of the plant, a scalar or one value per joint,
            ≥ 0 [N m s/rad or N s/m]; None takes the URDF's ``<dynamics damping=...>``
            (0 where there is none; 0.003 for the Panda). It is not in the terms of
            eq 1: a plant (MuJoCo, see :func:`tandem.robots.mjcf.mujoco_spec`) or a
            controller applies ``−damping · q̇``.

    ``"panda"`` is the 7-DOF Franka Panda from example-robot-data with its fingers locked
    at 0 and the end-effector frame ``"panda_hand"``; ``"ur5"`` is example-robot-data's
    UR5 with the end-effector frame ``"ee_link"``; ``"planar2"`` is the two-link planar arm
    of :mod:`tandem.robots.planar2`.
    """
    entry = ROBOTS.get(name) if isinstance(name, str) else None
    if entry is None:
        raise ModelNotFoundError(
            f"unknown robot {_checks.shown(name)}; the robots are {sorted(ROBOTS)} "
            "(or use tandem.robots.from_urdf for any URDF)"
        )
    if entry.urdf:
        path = _urdf.example_robot_data_share() / "example-robot-data" / "robots" / entry.urdf
    else:
        path = planar2.urdf_path()
    return _build(
        _urdf.read(path),
        entry.ee_frame,
        name=name,
        urdf_path=path,
        locked_joints=entry.locked,
        base=base,
        package_dirs=(),
        task_rows=entry.task_rows,
        armature=armature,
        damping=damping,
    )


def from_urdf(
    path: str | Path,
    ee_frame: str,
    *,
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    base: ArrayLike | None = None,
    package_dirs: Sequence[str | Path] = (),
    task_rows: Sequence[int] = (0, 1, 2, 3, 4, 5),
    armature: ArrayLike | None = None,
    damping: ArrayLike | None = None,
) -> ArmModel:
    """An ArmModel from any URDF file.

    Args:
        path: the URDF file, at most 8 MiB (``MAX_URDF_BYTES``), with at most 1000
            joints (``MAX_URDF_JOINTS``) and 128 degrees of freedom once
            ``locked_joints`` are fixed (``MAX_DOF``; see docs/limits.md).
        ee_frame: the name of the end-effector frame (a link or a joint of the file).
        locked_joints: joints to hold fixed, by name (locked at 0) or as a mapping
            from name to value [rad or m].
        base: the 4×4 pose of the arm's base in the world; None is the identity.
        package_dirs: folders in which to look for ``package://NAME/...`` (the URDF's own
            folder, its parents and example-robot-data are always searched).
        task_rows: the rows of the 6×n Jacobian that form the task space.
        armature, damping: as in :func:`load` (one value per joint of this URDF).
    """
    if not isinstance(path, str | Path):
        raise ModelNotFoundError(f"path must be the URDF file's path, got {_checks.shown(path)}")
    urdf_path = Path(path).expanduser()
    if not urdf_path.is_file():
        raise ModelNotFoundError(f"no URDF file at {str(urdf_path)!r}")
    rows = model.task_rows(task_rows, "task_rows")
    return _build(
        _urdf.read(urdf_path),
        ee_frame,
        name=urdf_path.stem,
        urdf_path=urdf_path.resolve(),
        locked_joints=locked_joints,
        base=base,
        package_dirs=package_dirs,
        task_rows=rows,
        armature=armature,
        damping=damping,
    )
