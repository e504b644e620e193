"""Run a ``mujoco`` scenario into results: columns, summary, ``scene.xml`` and frames.

``timeseries.csv`` gets one row per control step: ``t``; per arm ``q{a}_i``, ``qd{a}_i``,
``tau{a}_i`` (a = 1 the leader, 2 the follower; ``tau`` is the torque held during that
control period); ``F{a}_j`` (the wrist wrench ``F_k`` as the controller read it) and
``Fd{a}_j`` (its desired wrench); ``r{a}_j`` (its grasp point relative to the
estimated centre of mass, world [m]: eq 29's offsets); ``Fo_j`` (the estimated load
``F̂_o``); ``theta``,
``energy`` and ``energy_even`` (``Σ_k |B_k − J_kᵀ F_k|²`` of eqs 32–33 at θ* and at ½);
``V``; ``position_error``, ``force_error``; ``grasp_closed``; ``Fh{a}_j`` (the wrench
arm a is asked to hold: ``Fd`` plus the blend at the switch to the carry); and the
privileged (the plant's own, never the controller's) ``obj_x, obj_y, obj_z`` (the
object's true centre of mass at the row's state), ``obj_vx … obj_vz, obj_wx … obj_wz``
(its true twist there, world), ``true_F{a}_j`` (the wrench the object, gripper included,
exerts on end-effector a, world-aligned at the grasp point, from MuJoCo's constraint
force on the grasp weld), ``true_weld{a}_j`` (that weld's own wrench), ``true_p{a}_j``
(the grasp point, world [m]), ``true_Fi{a}_j`` and ``true_Fih{a}_j`` (the part of the
true and of the held wrenches in the null space of the true grasp matrix W of eq 29: the
object's internal wrench, true and planned), ``true_dwrist{a}_j`` (the wrist's deflection
rate δ̇: the gripper's twist less its flange's at the grasp point, ``[v, ω]``).

Replaying: load ``scene.xml``, reset to its keyframe ``initial``, and for each row set
``ctrl`` to the row's ``tau1_*, tau2_*`` (actuators in that order), set the grasps to
the row's ``grasp_closed`` (``eq_active`` of ``arm{k}/grasp`` on and of ``fixture`` off
when it is 1: the state in force during that control period), and take
``physics_substeps`` steps; the next row's ``q*``, ``qd*`` are the state reached.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import FloatArray, flag, positive, shown
from tandem.errors import InputError
from tandem.results import SCENE_FILE, Recording, Results
from tandem.scenario.base import MAX_MAGNITUDE, MIN_MAGNITUDE
from tandem.scenario.mujoco import MujocoScenario
from tandem.sim.mujoco.actuators import saturation
from tandem.sim.mujoco.grasping import friction_log
from tandem.sim.mujoco.loop import CarryLog, run_loop
from tandem.sim.mujoco.messages import mujoco_messages
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.sensors import calibration_summary, plant_sensors, sensor_summary
from tandem.sim.mujoco.setup import CarrySetup, build_setup
from tandem.sim.mujoco.verdict import carry_summary

__all__ = [
    "CarryRun",
    "carry_columns",
    "carry_results",
    "run_carry",
    "run_carry_setup",
    "save_carry",
]


class CarryRun:
    """A finished run: its log, columns, summary, the scene as run, and video frames."""

    def __init__(
        self,
        setup: CarrySetup,
        log: CarryLog,
        scene_xml: str,
        frames: list[FloatArray],
        frame_dt: float,
        summary: dict[str, Any],
    ) -> None:
        self.setup = setup
        self.log = log
        self.scene_xml = scene_xml
        self.frames = frames
        self.frame_dt = frame_dt
        self.summary = summary
        self.columns = carry_columns(log)


def carry_columns(log: CarryLog) -> dict[str, FloatArray]:
    """The flat columns of ``timeseries.csv`` (see the module docstring)."""
    columns: dict[str, FloatArray] = {"t": log.t}
    arms = range(len(log.q))
    for a in arms:
        for name, arrays in (("q", log.q), ("qd", log.qd), ("tau", log.tau)):
            for i in range(arrays[a].shape[1]):
                columns[f"{name}{a + 1}_{i}"] = arrays[a][:, i]
    for a in arms:
        for j in range(6):
            columns[f"F{a + 1}_{j}"] = log.wrench[a][:, j]
        for j in range(6):
            columns[f"Fd{a + 1}_{j}"] = log.desired[a][:, j]
        for j in range(3):
            columns[f"r{a + 1}_{j}"] = log.offsets[a][:, j]
    for a in arms:  # what each arm is asked to hold, and the plant's truth (privileged)
        for prefix, values in (
            ("Fh", log.held[a]),
            ("true_F", log.true_grasp_wrench[a]),
            ("true_weld", log.true_weld_wrench[a]),
            ("true_p", log.true_grasp_point[a]),
            ("true_Fi", log.true_internal_wrench[a]),
            ("true_Fih", log.true_internal_held[a]),
            ("true_dwrist", log.true_wrist_rate[a]),
        ):
            for j in range(values.shape[1]):
                columns[f"{prefix}{a + 1}_{j}"] = values[:, j]
    optional = (
        ("tau_cmd", log.commanded if _differs(log) else []), ("reading", log.readings),
        ("true_reading", log.true_readings), ("true_sensor_error", log.sensor_error),
        ("reading_filtered", log.filtered),
    )  # fmt: skip
    for a in arms:  # the sensors as they are and the motors at their limits, when on
        for prefix, blocks in optional:
            for j in range(blocks[a].shape[1] if blocks else 0):
                columns[f"{prefix}{a + 1}_{j}"] = blocks[a][:, j]
    for j in range(6):
        columns[f"Fo_{j}"] = log.load[:, j]
    for a in arms:
        columns[f"shares_{a}"] = log.shares[:, a]
    columns.update(
        theta=log.theta,
        energy=log.energy,
        energy_even=log.energy_even,
        V=log.lyapunov,
        position_error=log.position_error,
        force_error=log.force_error,
        grasp_closed=log.grasp_closed,
        obj_x=log.true_object_position[:, 0],
        obj_y=log.true_object_position[:, 1],
        obj_z=log.true_object_position[:, 2],
    )
    for j, name in enumerate(("obj_vx", "obj_vy", "obj_vz", "obj_wx", "obj_wy", "obj_wz")):
        columns[name] = log.true_object_twist[:, j]
    return columns


def _differs(log: CarryLog) -> bool:
    """Whether a logged command differs from the applied torque at some step (an effort or
    rate limit cut it): then ``tau_cmd{a}_i`` are columns too (NaN where the loop's C path
    ran: it logs the applied torques only)."""
    return any(
        bool(np.any(np.isfinite(c) & (c != a))) for c, a in zip(log.commanded, log.tau, strict=True)
    )


def run_carry(
    scenario: MujocoScenario,
    *,
    fps: float = 30.0,
    progress: Callable[[float], None] | None = None,
) -> CarryRun:
    """Build and run a ``mujoco`` scenario (:func:`run_carry_setup`)."""
    _given(scenario, MujocoScenario, "scenario", 'engine = "mujoco"')
    _run_options(fps, progress)  # before the setup is built: it takes seconds
    return run_carry_setup(build_setup(scenario), fps=fps, progress=progress)


def _given(value: object, kind: type, name: str, source: str) -> None:
    """An InputError naming ``name`` unless ``value`` is a ``kind`` (what ``source``
    makes)."""
    if not isinstance(value, kind):
        raise InputError(f"{name} must be a {kind.__name__} ({source}), got {shown(value, 60)}")


def _run_options(fps: object, progress: object) -> float:
    """``fps`` checked (a number in the float range tandem computes in), and ``progress``
    None or callable."""
    rate = positive(fps, "fps")  # type: ignore[arg-type]
    if not MIN_MAGNITUDE <= rate <= MAX_MAGNITUDE:
        raise InputError(
            f"fps must be between {MIN_MAGNITUDE:g} and {MAX_MAGNITUDE:g} frames per second, "
            f"got {rate:g}"
        )
    if progress is not None and not callable(progress):
        raise InputError(
            f"progress must be None or a function of the simulated time, got {shown(progress, 60)}"
        )
    return rate


def run_carry_setup(
    setup: CarrySetup,
    *,
    fps: float = 30.0,
    progress: Callable[[float], None] | None = None,
) -> CarryRun:
    """Run a built ``mujoco`` setup (the monitors observe; they never steer; ``progress``
    is called with the simulated time [s] every 100 control steps). Video frames (the
    ``qpos`` at ``fps``) are kept when the scenario's ``video`` is on."""
    _given(setup, CarrySetup, "setup", "build_setup's")
    fps = _run_options(fps, progress)
    scenario = setup.scenario
    rate_limit = scenario.actuators.torque_rate_limit
    sensors = plant_sensors(scenario, len(setup.scene.arms))
    plant = Plant(setup.scene, sensors, rate_limit, scenario.control_dt)
    controller = setup.controller()
    weight = scenario.object.mass * 9.81
    frame_every = max(1, round(1.0 / (fps * scenario.control_dt))) if scenario.video else 0
    with mujoco_messages():  # counted in the plant, not printed nor logged to a file
        log = run_loop(
            plant,
            controller,
            duration=scenario.duration,
            control_dt=scenario.control_dt,
            substeps=setup.substeps,
            weight_scale=weight,
            wall_budget=scenario.wall_budget,
            frame_every=frame_every,
            progress=progress,
        )
    scene_xml = setup.scene.xml
    certificate: dict[str, FloatArray] = {}  # the V̇ check's columns
    summary = carry_summary(setup, log, controller.mass_estimate, controller, certificate)
    summary["com_estimate_object"] = [float(c) for c in controller.com_estimate]
    summary["actuators"] = saturation(
        log.t, log.commanded, log.tau, plant.effort_limits, rate_limit, scenario.control_dt
    )
    summary["sensor"] = sensor_summary(setup, controller.wrist_filter)
    summary["calibration"] = calibration_summary(scenario, controller.torque_offset)
    if not summary["sensor"]["within_delay_margin"]:  # limit (b) of docs/stability.md
        summary["failures"].append(
            f"the force reading's delay {summary['sensor']['sensor_delay']:.3g} s reaches the "
            f"delay margin {summary['sensor']['delay_margin']:.3g} s (the carry reduced to 1-D)"
        )
        summary["passed"] = False
    extra: dict[str, FloatArray] = {}
    if controller.split is not None:  # friction grasps: grip, margins, slip
        extra, summary["friction"] = friction_log(
            log.true_pads, controller.split, log.steps, scenario.control_dt
        )
    run = CarryRun(setup, log, scene_xml, log.frames, frame_every * scenario.control_dt, summary)
    run.columns.update(extra)
    run.columns.update(certificate)
    return run


def carry_results(run: CarryRun) -> Results:
    """The run as :class:`~tandem.results.Results`: the columns of the module docstring,
    the summary, ``scene.xml`` as a file and, when frames were kept, the recording."""
    _given(run, CarryRun, "run", "run_carry's")
    recording = None
    if run.frames:
        recording = Recording(run.setup.scene.model, run.frames, 1.0 / run.frame_dt)
    return Results(run.columns, run.summary, files={SCENE_FILE: run.scene_xml}, recording=recording)


def save_carry(run: CarryRun, directory: str | Path, *, video: bool = True) -> Path:
    """Write the run into ``directory`` atomically: ``scene.xml``, the figures, the video,
    ``timeseries.csv`` and, last, ``summary.json`` (:meth:`Results.save`). Returns the
    folder."""
    video = flag(video, "video")
    results = carry_results(run)
    folder = results.save(directory, figures=True, video=video)
    if "video" in results.summary:
        run.summary["video"] = results.summary["video"]
    return folder
