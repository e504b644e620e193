"""From a ``mujoco`` scenario to a run: arms, scene, plant and controller, all checked.

:func:`build_setup` returns the setup, or raises a :class:`~tandem.errors.ScenarioError`
naming the key of the first problem (it builds everything, so that an unreachable grasp is
found before a run).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem._resources import fits_in_memory
from tandem.control.carry import CarryController, CarryGains, CarryPlan
from tandem.control.carry_split import CarrySplit, PinchGrasps
from tandem.control.gains import scalar_kf
from tandem.control.path import MinJerkPath, rotation_exp, waypoints_from
from tandem.errors import TandemError
from tandem.robots.kinematics import pose_inverse_kinematics
from tandem.robots.model import ArmModel
from tandem.robots.perturb import InertiaErrors, with_inertia_errors
from tandem.scenario.base import bad_key, keyed, keyed_urdf
from tandem.scenario.mujoco import MujocoScenario
from tandem.sim.common.timing import check_scenario_grid
from tandem.sim.mujoco.grasping import grasp_pads, pinch_grasps
from tandem.sim.mujoco.scene import (
    Compliance,
    Grasp,
    ObjectBody,
    Scene,
    build_scene,
    default_inertia,
    max_stable_timestep,
)
from tandem.sim.mujoco.sensors import check_sensor, controller_filter, controller_offset
from tandem.sim.mujoco.tracking import blend_rates

__all__ = ["READY", "CarrySetup", "build_setup"]

READY = {
    "panda": (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
    "ur5": (0.0, -1.571, 1.571, -1.571, -1.571, 0.0),
}
"""[rad] each catalogue model's ready pose: the IK's seed and the default grasp orientation."""


@dataclass(frozen=True)
class CarrySetup:
    """What a ``mujoco`` scenario becomes.

    Attributes:
        scenario: the scenario.
        scene: the compiled scene (with its arm models).
        start_q: per arm, its joint angles at t = 0 [rad].
        grasp_q: per arm, its joint angles at the grasp [rad].
        plan, gains: the controller's task and gains.
        substeps: physics steps per control period.
        controller_arms: the arm models the controller computes with: the plant's own
            (``scene.arms``), or, with ``[model_error]``, copies with wrong inertial
            parameters (:func:`tandem.robots.perturb.with_inertia_errors`).
        inertia_errors: what ``[model_error]`` drew per arm (empty without it).
    """

    scenario: MujocoScenario
    scene: Scene
    start_q: tuple[FloatArray, ...]
    grasp_q: tuple[FloatArray, ...]
    plan: CarryPlan
    gains: CarryGains
    substeps: int
    controller_arms: tuple[ArmModel, ...]
    inertia_errors: tuple[InertiaErrors, ...] = ()
    pinch: PinchGrasps | None = None
    """Friction grasps: the pinch grasps the controller plans with (None: welds)."""

    def controller(self) -> CarryController:
        """A fresh controller (it keeps the identification's state), with the wrist
        filter and bias estimate of the ``[sensor]`` table when it asks for them."""
        arms = self.controller_arms
        starts = [arm.ee_pose(q) for arm, q in zip(arms, self.start_q, strict=True)]
        controller = CarryController(arms, self.plan, self.gains, starts)
        controller.wrist_filter = controller_filter(self.scenario, self.plan, len(arms))
        controller.torque_offset = controller_offset(self.scenario, self.plan, len(arms))
        if self.pinch is not None:  # friction grasps: the grip, margins and split
            limits = [arm.effort_limit for arm in arms]
            controller.use_split(CarrySplit(self.pinch, self.scenario.load.distribution, limits))
        return controller


def _check_times(s: MujocoScenario) -> int:
    """The time grid (:mod:`tandem.sim.common.timing`) and the task's phases on it (the
    schema declares each value's range); returns the physics steps per control period.
    Its logs' memory and the wall-clock budget bound the samples (:func:`_check_size`)."""
    substeps = check_scenario_grid(s.duration, s.control_dt, physics_dt=s.physics_dt, capped=False)
    p = s.path
    if p.close_time < p.approach_time:
        raise bad_key(
            "path.close_time",
            f"must be ≥ path.approach_time ({p.approach_time} s), got {p.close_time}",
        )
    _check_phase(
        s, "path.approach_time", p.approach_time, 1, "the approach takes a control period at least"
    )
    # the load is read in the hold's second half: three control periods of it hold two
    # readings whatever the rounding of the times
    _check_phase(
        s,
        "path.identify_time",
        p.identify_time,
        6,
        "the load is read in the hold's second half, twice at least",
    )
    if p.close_time + p.identify_time >= s.duration:
        raise bad_key(
            "path.identify_time",
            f"the carry would start at {p.close_time + p.identify_time:g} s, after the run "
            f"ends ({s.duration:g} s)",
        )
    if len(p.durations) != len(p.displacements):
        raise bad_key(
            "path.durations",
            f"must give one duration per displacement ({len(p.displacements)}), got "
            f"{len(p.durations)}",
        )
    for i, value in enumerate(p.durations):
        _check_phase(
            s,
            f"path.durations[{i}]",
            value,
            1,
            "a segment of the path takes a control period at least",
        )
    return substeps


def _check_phase(s: MujocoScenario, key: str, value: float, periods: int, reason: str) -> None:
    """A phase of the task, ``key`` [s], spans at least ``periods`` control periods. The
    phase's key is named when no control_dt could do (it is shorter than that many
    physics steps), else ``control_dt``."""
    if value >= periods * s.control_dt * (1.0 - 1e-9):
        return
    if value < periods * s.physics_dt:
        steps = f"{periods} physics step{'s' if periods > 1 else ''}"
        raise bad_key(
            key,
            f"must be at least {steps} ({periods * s.physics_dt:g} s), got {value:g}: {reason}",
        )
    raise bad_key(
        "control_dt",
        f"must be at most {key}{f' / {periods}' if periods > 1 else ''} "
        f"({value / periods:g} s), got {s.control_dt:g}: {reason}",
    )


def _object(s: MujocoScenario) -> ObjectBody:
    o = s.object
    count = 3 if o.shape == "box" else 2
    if len(o.size) != count:
        raise bad_key(
            "object.size", f"must have {count} numbers for a {o.shape}, got {len(o.size)}"
        )
    size, mass = np.asarray(o.size, dtype=float), o.mass
    if o.inertia is None:
        inertia = default_inertia(o.shape, size.tolist(), mass)
    else:
        inertia = np.asarray(o.inertia, dtype=float)
        for i in range(3):
            others = inertia[(i + 1) % 3] + inertia[(i + 2) % 3]
            if inertia[i] > others * (1.0 + 1e-12):
                raise bad_key(
                    "object.inertia",
                    f"violates the triangle inequality: I{i} = {inertia[i]:g} > "
                    f"{others:g}, the sum of the other two (no rigid body has it)",
                )
    mesh = None
    if o.mesh is not None:
        mesh = s.file_path(o.mesh)
        if not mesh.is_file():
            raise bad_key("object.mesh", f"no such mesh file: {mesh}")
    position = np.asarray(o.position, dtype=float)
    return ObjectBody(
        o.shape, size, mass, inertia, position, np.eye(3), None if mesh is None else str(mesh)
    )


def _inside(shape: str, size: FloatArray, point: FloatArray) -> bool:
    tol = 1e-9
    if shape == "box":
        return bool(np.all(np.abs(point) <= 0.5 * size + tol))
    if shape == "triangle":  # inside all three edges (each edge's outward normal)
        side, thickness = size
        inradius = side / (2.0 * np.sqrt(3.0))
        normals = -np.column_stack(
            (np.cos(2.0 * np.pi * np.arange(3) / 3.0), np.sin(2.0 * np.pi * np.arange(3) / 3.0))
        )
        return bool(
            np.all(normals @ point[:2] <= inradius + tol) and abs(point[2]) <= 0.5 * thickness + tol
        )
    radius, length = size
    return bool(
        abs(point[0]) <= 0.5 * length + tol and math.hypot(point[1], point[2]) <= radius + tol
    )


def _arm(s: MujocoScenario, k: int) -> ArmModel:
    from tandem import robots

    entry = s.arms[k]
    base = np.eye(4)
    base[:3, :3] = rotation_exp(np.array([0.0, 0.0, entry.yaw]))
    base[:3, 3] = entry.base
    armature, damping = entry.armature, entry.damping
    with keyed(f"arms[{k}].model"):
        if entry.model in READY:
            if entry.ee_frame is not None:
                raise bad_key(f"arms[{k}].ee_frame", "only applies to a URDF path")
            return robots.load(entry.model, base=base, armature=armature, damping=damping)
        path = s.file_path(entry.model)
        if not path.is_file():
            raise bad_key(
                f"arms[{k}].model",
                f"unknown model {entry.model!r}: use one of {', '.join(READY)} or the path of "
                "an existing .urdf file",
            )
        if entry.ee_frame is None:
            raise bad_key(
                f"arms[{k}].ee_frame", "missing: a URDF model needs its end-effector frame"
            )
    with keyed_urdf(f"arms[{k}].model", f"arms[{k}].ee_frame"):
        return robots.from_urdf(path, entry.ee_frame, base=base, armature=armature, damping=damping)


def _ready(s: MujocoScenario, k: int, arm: ArmModel) -> FloatArray:
    model = s.arms[k].model
    return np.array(READY[model]) if model in READY else arm.neutral()


def _grasps(s: MujocoScenario, arms: list[ArmModel], body: ObjectBody) -> list[Grasp]:
    sensor = s.sensor
    compliance = Compliance(
        sensor.stiffness, sensor.torsional_stiffness, sensor.damping, sensor.torsional_damping
    )
    limit = max_stable_timestep(compliance)
    if s.physics_dt > limit:
        key = (
            "sensor.stiffness"
            if compliance.stiffness / 0.1 >= compliance.torsional_stiffness / 1e-3
            else "sensor.torsional_stiffness"
        )
        raise bad_key(
            key,
            f"too stiff for physics_dt = {s.physics_dt} s: the wrist's fastest mode needs "
            f"physics_dt ≤ {limit:.3g} s (lower the stiffness or the step)",
        )
    grasps = []
    for k, arm in enumerate(arms):
        entry = s.arms[k]
        point = np.asarray(entry.grasp, dtype=float)
        if not _inside(body.shape, body.size, point):
            raise bad_key(
                f"arms[{k}].grasp",
                f"{entry.grasp} m lies outside the {body.shape} of size {body.size.tolist()} m",
            )
        if entry.grasp_rpy is None:
            rotation = body.rotation_world.T @ arm.ee_pose(_ready(s, k, arm))[:3, :3]
        else:
            rpy = entry.grasp_rpy
            rotation = (
                rotation_exp(np.array([0.0, 0.0, rpy[2]]))
                @ rotation_exp(np.array([0.0, rpy[1], 0.0]))
                @ rotation_exp(np.array([rpy[0], 0.0, 0.0]))
            )
        grasps.append(Grasp(point, rotation, compliance, grasp_pads(s)))
    return grasps


def _check_arms(s: MujocoScenario) -> None:
    if len(s.arms) < 2:
        raise bad_key(
            "arms",
            "a carry needs a leader (the first [[arms]] entry) and at least one follower, "
            f"got {len(s.arms)} arm{'s' if len(s.arms) != 1 else ''}",
        )
    bases = [np.asarray(a.base, dtype=float) for a in s.arms]
    for k in range(1, len(bases)):
        for j in range(k):
            if np.allclose(bases[j], bases[k], atol=1e-6):
                raise bad_key(
                    f"arms[{k}].base", f"must differ from arms[{j}].base, got {s.arms[k].base}"
                )


def _plan(s: MujocoScenario, grasps: list[Grasp], body: ObjectBody) -> CarryPlan:
    p = s.path
    start = np.eye(4)
    start[:3, :3], start[:3, 3] = body.rotation_world, body.position_world
    path = MinJerkPath.through(
        waypoints_from(body.position_world.tolist(), p.displacements),
        p.durations,
        start_time=p.close_time + p.identify_time,
    )
    return CarryPlan(
        grasp_offsets=tuple(g.offset_object for g in grasps),
        grasp_rotations=tuple(g.rotation_object for g in grasps),
        object_start=start,
        path=path,
        approach_time=p.approach_time,
        close_time=p.close_time,
        identify_time=p.identify_time,
        internal_wrench=np.asarray(s.load.internal_wrench, dtype=float),
    )


def _gains(s: MujocoScenario) -> CarryGains:
    lead = s.leader
    with keyed("follower.kf"):  # the one k_f rule (no opt-in here: the carry needs eq 14)
        kf = scalar_kf(s.follower.kf, "follower.kf", unproven=None)
    force_rate, moment_rate = blend_rates(s)
    given: dict[str, Any] = {
        "feedforward": s.feedforward.enabled,
        "blend_force_rate": force_rate,
        "blend_moment_rate": moment_rate,
        "blend_pose_time": s.feedforward.blend_pose_time,
        "follower_damping": s.follower.damping,
        "follower_damping_rot": s.follower.torsional_damping,
    }  # a key left out takes CarryGains' own default
    return CarryGains(
        lead.kp,
        lead.kp_rot,
        lead.kv,
        lead.kv_rot,
        kf,
        s.sensor.stiffness,
        s.sensor.torsional_stiffness,
        **{name: value for name, value in given.items() if value is not None},
    )


def _configurations(
    s: MujocoScenario, arms: list[ArmModel], plan: CarryPlan
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Each arm's angles at the grasp and at the start, by IK; every waypoint reachable."""
    start_q, grasp_q = [], []
    for k, arm in enumerate(arms):
        key = f"arms[{k}].base"
        with keyed(key):
            q = pose_inverse_kinematics(
                arm, plan.grasp_pose(k, plan.object_start), _ready(s, k, arm)
            )
            grasp_q.append(q)
            seed = q
            for point in plan.path.waypoints[1:]:
                pose = plan.object_start.copy()
                pose[:3, 3] = point
                seed = pose_inverse_kinematics(arm, plan.grasp_pose(k, pose), seed)
            above = plan.grasp_pose(k, plan.object_start)
            above[2, 3] += s.path.approach_height
            start_q.append(pose_inverse_kinematics(arm, above, q))
    return start_q, grasp_q


STEP_SECONDS_ESTIMATE = 60e-6
"""[s] a conservative wall time per control step (physics, control, logging) for the
up-front estimate; on a 2-core VM the beam carry takes about 30-40 µs per 1 ms step on
the loop's C path and 70-100 µs on the Python loop (an imperfect plant's)."""


def _check_size(s: MujocoScenario, arms: list[ArmModel], substeps: int) -> None:
    """Refuse a run whose logs would not fit in memory or that would far outrun its
    wall-clock budget, before anything is built."""
    rows = s.duration / s.control_dt + 1
    dofs = sum(int(a.nv) for a in arms)
    count = len(arms)
    per_row = 8.0 * (3 * dofs + 16 * count + 20) + 8.0  # the log's arrays, and the phase
    if s.video:
        per_row += 8 * (dofs + 7 * count + 7) / max(1.0, 1.0 / (30.0 * s.control_dt))
    problem = fits_in_memory(rows * per_row * 2.5)  # the CSV's text and copies on the way
    if problem is not None:
        raise bad_key("duration", f"{problem}; shorten the run or lengthen control_dt")
    seconds = rows * STEP_SECONDS_ESTIMATE * max(1, substeps / 2)
    if seconds > 2.0 * s.wall_budget and rows * STEP_SECONDS_ESTIMATE <= 2.0 * s.wall_budget:
        raise bad_key(  # the physics steps take the time, not the control steps
            "physics_dt",
            f"gives {substeps:.3g} physics steps per control period: the run would take about "
            f"{seconds:.3g} s, more than twice its wall-clock budget of {s.wall_budget:g} s; "
            "use a larger physics_dt",
        )
    if seconds > 2.0 * s.wall_budget:
        raise bad_key(
            "wall_budget",
            f"the run would take about {seconds:.3g} s, more than twice its wall-clock budget "
            f"of {s.wall_budget:g} s: raise wall_budget or shorten the run",
        )


def build_setup(s: MujocoScenario) -> CarrySetup:
    """The checked setup of a scenario; every problem a ScenarioError naming its key."""
    substeps = _check_times(s)
    check_sensor(s)
    _check_arms(s)
    body = _object(s)
    gains = _gains(s)
    arms = [_arm(s, k) for k in range(len(s.arms))]
    _check_size(s, arms, substeps)
    grasps = _grasps(s, arms, body)
    pinch = pinch_grasps(s, grasps, body)
    plan = _plan(s, grasps, body)
    start_q, grasp_q = _configurations(s, arms, plan)
    error = s.model_error
    try:
        scene = build_scene(
            arms, grasps, body, physics_dt=s.physics_dt, initial_q=start_q,
            joint_friction=(error.joint_viscous, error.joint_coulomb),
        )  # fmt: skip
    except (TandemError, ValueError) as exc:
        with keyed(_scene_key(str(exc), s, arms)):  # the one line, under the right key
            raise exc from None
    controller_arms, drawn = _controller_arms(s, arms)
    return CarrySetup(
        s, scene, tuple(start_q), tuple(grasp_q), plan, gains, substeps, controller_arms, drawn,
        pinch,
    )  # fmt: skip


def _controller_arms(
    s: MujocoScenario, arms: list[ArmModel]
) -> tuple[tuple[ArmModel, ...], tuple[InertiaErrors, ...]]:
    """The models the controller computes with: the plant's, or, with ``[model_error]``,
    each arm's with wrong inertial parameters, drawn arm by arm from its ``seed``."""
    error = s.model_error
    if not error.in_model:
        return tuple(arms), ()
    rng = np.random.default_rng(error.seed)
    drawn = [
        with_inertia_errors(
            arm, mass=error.link_mass, com=error.link_com, armature=error.armature, rng=rng
        )
        for arm in arms
    ]
    return tuple(model for model, _ in drawn), tuple(errors for _, errors in drawn)


def _scene_key(message: str, s: MujocoScenario, arms: list[ArmModel]) -> str:
    """The key that a failure to compile the scene names: MuJoCo names the file it could
    not read, so a bad mesh of arm k's URDF is ``arms[k].model`` and the object's mesh
    ``object.mesh``; anything else is the object's."""
    for k, arm in enumerate(arms):
        if any(name in message for name in re.findall(r'filename="([^"]+)"', arm.urdf_xml)):
            return f"arms[{k}].model"
    if s.object.mesh is not None and Path(s.object.mesh).name in message:
        return "object.mesh"
    return "object"
