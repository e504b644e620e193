"""Run a ``mujoco`` scenario into results: columns, summary, ``scene.xml`` and frames.

``timeseries.csv`` gets one row per control step: ``t``; per arm ``q{a}_i``, ``qd{a}_i``,
``tau{a}_i`` (a = 1 the leader, 2 the follower; ``tau`` is the torque held during that
control period); ``F{a}_j`` (the wrist wrench ``F_k`` as the controller read it) and
``Fd{a}_j`` (its desired wrench); ``r{a}_j`` (its grasp point relative to the
estimated centre of mass, world [m]: eq 29's offsets); ``Fo_j`` (the estimated load
``F̂_o``); ``theta``,
``energy`` and ``energy_even`` (``Σ_k |B_k − J_kᵀ F_k|²`` of eqs 32–33 at θ* and at ½);
``V``; ``position_error``, ``force_error``; ``grasp_closed``; and the privileged
``obj_x, obj_y, obj_z`` (the object's true centre of mass).

Replaying: load ``scene.xml``, reset to its keyframe ``initial``, and for each row set
``ctrl`` to the row's ``tau1_*, tau2_*`` (actuators in that order), set the grasps to
the row's ``grasp_closed`` (``eq_active`` of ``arm{k}/grasp`` on and of ``fixture`` off
when it is 1: the state in force during that control period), and take
``physics_substeps`` steps; the next row's ``q*``, ``qd*`` are the state reached.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tandem._checks import FloatArray, flag, positive, shown
from tandem.errors import InputError
from tandem.results import SCENE_FILE, Recording, Results
from tandem.scenario.base import MAX_MAGNITUDE, MIN_MAGNITUDE
from tandem.scenario.mujoco import MujocoScenario
from tandem.sim.mujoco.loop import CarryLog, run_loop
from tandem.sim.mujoco.messages import mujoco_messages
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.setup import CarrySetup, build_setup

__all__ = [
    "CarryRun",
    "carry_columns",
    "carry_results",
    "run_carry",
    "run_carry_setup",
    "save_carry",
]

SETTLE_FRACTION = 0.1  # the last 10 % of the hold after the path is "settled"
V_RISE_RTOL = 0.05
"""How far V may climb back above its running minimum during the final hold, relative to
V at the start of the hold. V here is computed from the sensor readings, which carry the
sensors' damping and the grippers' inertia; F_d follows θ*(q); and a load estimate that
is off by δm leaves the load-balance work ẋ_oᵀ(w − Σ F_d) of the N-arm derivation: so V is
exact only at rest, and the check allows this much (the summary reports the rise)."""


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
    return columns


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
    plant = Plant(setup.scene)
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
    summary = _summary(setup, log, controller.mass_estimate)
    summary["com_estimate_object"] = [float(c) for c in controller.com_estimate]
    return CarryRun(setup, log, scene_xml, log.frames, frame_every * scenario.control_dt, summary)


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _summary(setup: CarrySetup, log: CarryLog, mass_estimate: float) -> dict[str, Any]:
    s = setup.scenario
    plan = setup.plan
    carry = np.array([p == "carry" for p in log.phase])
    hold = carry & (log.t >= plan.path.end_time)
    settled = hold & (
        log.t >= log.t[-1] - SETTLE_FRACTION * max(log.t[-1] - plan.path.end_time, 0.0)
    )
    target = plan.path.waypoints[-1]
    final_error = float(np.linalg.norm(log.true_object_position[-1] - target))
    ratio = log.energy[carry] / log.energy_even[carry] if carry.any() else np.array([math.nan])
    max_ratio = float(np.max(ratio)) if carry.any() else math.nan
    total_ratio = (
        float(log.energy[carry].sum() / log.energy_even[carry].sum()) if carry.any() else math.nan
    )
    weight = -s.object.mass * 9.81
    static = settled if settled.any() else hold
    balance = float(np.mean(sum(w[static, 2] for w in log.wrench))) if static.any() else math.nan
    force_error = float(np.max(log.force_error[settled])) if settled.any() else math.nan
    internal = log.true_internal_force[carry] if carry.any() else np.full((1, 3), np.nan)
    internal_error = float(np.max(np.linalg.norm(internal - plan.internal_wrench[:3], axis=1)))
    v_hold = log.lyapunov[hold]
    climb = float((v_hold - np.minimum.accumulate(v_hold)).max()) if v_hold.size else math.nan
    v0 = float(v_hold[0]) if v_hold.size else math.nan
    v_ok = bool(v_hold.size > 1 and climb <= V_RISE_RTOL * v0 + 1e-12)
    failures: list[str] = []
    if log.incomplete:
        failures.append(log.stop_reason or "the run stopped early")
    if not final_error < 5e-3:
        failures.append(f"final object error {final_error:.3g} m ≥ 5 mm")
    if not force_error < 1.0:
        failures.append(f"force error after settling {force_error:.3g} N ≥ 1 N")
    if not v_ok:
        failures.append(
            f"V rose by {climb:.3g} J during the final hold (allowed: {V_RISE_RTOL:g} V0)"
            if v_hold.size > 1
            else "no final hold to certify"
        )
    if carry.any() and not max_ratio <= 1.0 + 1e-9:
        failures.append("the optimal split cost more than the even one at some step")
    wall = log.wall_time
    return {
        "passed": not failures,
        "incomplete": log.incomplete,
        "stop_reason": log.stop_reason,
        "failures": failures,
        "scenario": {
            "name": s.name,
            "description": s.description,
            "engine": s.engine,
            "models": [a.model for a in s.arms],
            "duration": s.duration,
            "control_dt": s.control_dt,
        },
        "physics_dt": s.physics_dt,
        "control_dt": s.control_dt,
        "t_end": float(log.t[-1]),
        "wall_time": wall,
        "realtime_factor": float(log.t[-1] / wall) if wall > 0 else None,
        "controller_step_mean_us": 1e6 * log.controller_time / max(log.steps, 1),
        "true_object_mass": s.object.mass,
        "mass_estimate": mass_estimate,
        "mass_error_fraction": abs(mass_estimate - s.object.mass) / s.object.mass,
        "com_estimate_object": None,
        "final_object_error": final_error,
        "final_force_error": _finite(force_error),
        "max_internal_force_error": _finite(internal_error),
        "static_sensor_sum_z": _finite(balance),
        "weight_z": weight,
        "sensor_balance_error_fraction": _finite(abs(balance - weight) / abs(weight)),
        "energy_ratio_optimal_vs_even": _finite(total_ratio),
        "max_energy_ratio_step": _finite(max_ratio),
        "theta_final": _finite(float(log.theta[-1])),
        "shares_final": [float(x) for x in log.shares[-1]],
        "V0": _finite(v0),
        "V_final": _finite(float(v_hold[-1])) if v_hold.size else None,
        "V_nonincreasing_in_hold": v_ok,
        "max_V_rise_in_hold": _finite(climb),
        "grasp_time": plan.close_time,
        "carry_start": plan.carry_time,
        "hold_start": plan.path.end_time,
        "physics_substeps": setup.substeps,
        "model_error": _model_error(setup),
    }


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


def _model_error(setup: CarrySetup) -> dict[str, Any]:
    """The ``model_error`` table of the summary: the scenario's fractions and frictions,
    and what was drawn per arm (empty lists when the controller's model is the plant's)."""
    error = setup.scenario.model_error
    drawn = setup.inertia_errors
    return {
        **error.model_dump(),
        "mass_factors": [dict(d.mass_factor) for d in drawn],
        "com_shifts": [{k: list(v) for k, v in d.com_shift.items()} for d in drawn],
        "armature_factors": [list(d.armature_factor) for d in drawn],
    }
