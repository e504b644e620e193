"""The MuJoCo control loop: the controller at the control rate, the physics at its own.

Each control period the loop reads the encoders and the wrist sensors, asks the
controller for torques, and holds them for ``substeps`` physics steps. Monitors observe
the loop (they log; they never steer it). A run that blows up stops at the first sign
with one line naming the time and the cause, and keeps what it logged.

Besides what the controller saw and did, each row holds what only the plant knows, named
``true_…`` (privileged; :meth:`~tandem.sim.mujoco.plant.Plant.true_grasps`): the wrench
each gripper exerts on its flange during that control period (``−cfrc_int``), the grasp
points, each wrist's deflection rate (the handle's twist less its flange's,
:func:`~tandem.sim.mujoco.plant.wrist_rates`), the object's twist and centre at the row's
state, and the object's internal wrench, the part of the grasp wrenches in the null
space of the grasp matrix W of eq 29 (:func:`internal_part`); with friction grasps also
the pads' rows (:meth:`~tandem.sim.mujoco.plant.Plant.true_pads_raw`), turned into the
contact wrench, slip and normal force of :attr:`CarryLog.true_pads` at the end.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry import CarryCommand, CarryController
from tandem.sim.mujoco.bounds import MAX_JOINT_SPEED, MAX_WRENCH_FACTOR, Bounds, diverged
from tandem.sim.mujoco.pads import PAD_RAW_WIDTH, PAD_WIDTH
from tandem.sim.mujoco.plant import RAW_WIDTH, Plant, grasp_truth, wrist_rates

__all__ = ["MAX_JOINT_SPEED", "MAX_WRENCH_FACTOR", "CarryLog", "internal_part", "run_loop"]


@dataclass
class CarryLog:
    """What one run logged, one row per control step (see :mod:`tandem.sim.mujoco.run`)."""

    t: FloatArray
    q: list[FloatArray]  # per arm (T, n)
    qd: list[FloatArray]
    tau: list[FloatArray]
    wrench: list[FloatArray]  # per arm (T, 6): F_k as the controller read it
    desired: list[FloatArray]  # per arm (T, 6): F_d,k (eq 31's split)
    held: list[FloatArray]  # per arm (T, 6): what arm k is asked to hold (F_d,k + the blend)
    load: FloatArray  # (T, 6) F̂_o
    offsets: list[FloatArray]  # per arm (T, 3): r_k, its grasp point from the estimated COM
    shares: FloatArray  # (T, N): θ_k, each arm's share of F̂_o
    theta: FloatArray
    energy: FloatArray
    energy_even: FloatArray
    lyapunov: FloatArray
    position_error: FloatArray
    force_error: FloatArray
    phase: list[str]
    grasp_closed: FloatArray
    true_object_position: FloatArray  # (T, 3), privileged: the row's state
    true_object_twist: FloatArray  # (T, 6), privileged: [v, ω] at the centre, world
    true_internal_force: (
        FloatArray  # (T, 3): the leader's reading minus its load share (not privileged)
    )
    true_grasp_wrench: list[FloatArray]  # per arm (T, 6), privileged: F_k the object exerts
    true_weld_wrench: list[FloatArray]  # per arm (T, 6), privileged: the grasp weld's wrench
    true_grasp_point: list[FloatArray]  # per arm (T, 3), privileged: the grasp point [m]
    true_internal_wrench: list[FloatArray]  # per arm (T, 6), privileged: null(W) part of F_k
    true_internal_held: list[FloatArray]  # per arm (T, 6): null(W) part of the held (true W)
    true_wrist_rate: list[FloatArray]  # per arm (T, 6), privileged: δ̇_k, the wrist's rate
    steps: int
    incomplete: bool
    stop_reason: str | None
    wall_time: float
    controller_time: float
    controller_us: FloatArray  # (T,) each control step's controller time [µs]
    frames: list[FloatArray]  # full qpos every frame_every control steps (for the video)
    commanded: list[FloatArray] = field(default_factory=list)  # per arm (T, n): τ commanded
    readings: list[FloatArray] = field(default_factory=list)  # per arm (T, 6): as measured
    true_readings: list[FloatArray] = field(default_factory=list)  # per arm (T, 6): ideal
    sensor_error: list[FloatArray] = field(default_factory=list)  # per arm (T, 6): added
    filtered: list[FloatArray] = field(default_factory=list)  # per arm (T, 6): the laws'
    true_pads: FloatArray = field(default_factory=lambda: np.zeros((0, 0, PAD_WIDTH)))
    """Friction grasps (T, N, 8), privileged: :meth:`Plant.pad_truth` (empty: welds)."""


_SCALARS = ("theta", "energy", "energy_even", "lyapunov", "position_error", "force_error")


def run_loop(
    plant: Plant,
    controller: CarryController,
    *,
    duration: float,
    control_dt: float,
    substeps: int,
    weight_scale: float,
    wall_budget: float = math.inf,
    frame_every: int = 0,
    progress: Callable[[float], None] | None = None,
) -> CarryLog:
    """Run the loop for ``duration`` [s] and return the log.

    Args:
        plant: the physics.
        controller: the carry controller.
        duration: the run's length [s].
        control_dt: the control period [s] (``substeps`` physics steps).
        substeps: physics steps per control period.
        weight_scale: the load's weight [N], for the divergence check on wrenches.
        wall_budget: stop (incomplete) after this many wall-clock seconds.
        frame_every: keep the full ``qpos`` every this many steps for a video (0: none).
        progress: called with the simulated time [s] every 100 steps (an observer).
    """
    rows = round(duration / control_dt) + 1
    sizes = [int(a.nv) for a in plant.scene.arms]
    wrist = getattr(controller, "wrist_filter", None)  # the controller's, when it has one
    table = _Table(sizes, rows, plant.sensors is not None, wrist is not None, plant.friction)
    limit = MAX_WRENCH_FACTOR * max(weight_scale, 10.0)
    run = _Run(
        plant, controller, table, Bounds(sizes, limit), table.bounded(), rows, control_dt,
        substeps, limit, wall_budget, frame_every, progress,
    )  # fmt: skip
    from tandem.sim.mujoco import fastloop  # the C path (fastloop imports nothing of this)

    fast = fastloop.FastLoop.of(run)
    run.start = run.clock()
    # the objects made so far are left out of the collector's scans while the loop runs,
    # so that a full collection does not stall a control step for milliseconds
    gc.freeze()
    try:
        used, reason = fast.run(_reference_step) if fast else _reference_loop(run)
    finally:
        gc.unfreeze()
    log = table.log(
        used, control_dt, run.phases[:used], run.frames,
        incomplete=reason is not None, stop_reason=reason, wall_time=run.clock() - run.start,
    )  # fmt: skip
    if "pads" in table.blocks:  # friction grasps: the pads' figures, all rows at once
        data = table.data[:used]
        log.true_pads = plant.pad_truth(
            data[:, table.blocks["pads"][0]].reshape(used, -1, PAD_RAW_WIDTH),
            data[:, table.blocks["true"][0]].reshape(used, -1, RAW_WIDTH), log.grasp_closed,
        )  # fmt: skip
    return log


@dataclass
class _Run:
    """One run's loop state: what the reference step and the C path share."""

    plant: Plant
    controller: CarryController
    table: _Table
    monitor: Bounds
    bounded: np.ndarray
    rows: int
    control_dt: float
    substeps: int
    limit: float
    wall_budget: float
    frame_every: int
    progress: Callable[[float], None] | None
    phases: list[str] = field(default_factory=list)
    frames: list[FloatArray] = field(default_factory=list)
    clock: Callable[[], float] = time.perf_counter
    start: float = 0.0  # the loop's start on ``clock`` [s]

    def diverged_at(self, step: int) -> str:
        """The stop reason of a recorded row that failed the bounds (:func:`diverged`)."""
        row, blocks = self.table.data[step], self.table.blocks
        states = [(row[q], row[qd]) for q, qd in zip(blocks["q"], blocks["qd"], strict=True)]
        wrenches = row[blocks["wrench"][0]].reshape(-1, 6)
        found = diverged(states, wrenches, [row[tau] for tau in blocks["tau"]], self.limit)
        return f"diverged at t = {step * self.control_dt:.4g} s: {found}"

    def out_of_time(self, step: int) -> str:
        return (
            f"stopped at t = {step * self.control_dt:.4g} s: the wall-clock budget of "
            f"{self.wall_budget:g} s ran out"
        )

    def unstable(self, step: int) -> str:
        return (
            f"diverged at t = {(step + 1) * self.control_dt:.4g} s: MuJoCo met a non-finite "
            "or huge position, velocity or acceleration (a physics step too large for the "
            "stiffness?)"
        )


def _reference_loop(run: _Run) -> tuple[int, str | None]:
    """The loop in Python, one :func:`_reference_step` per control step: the reference
    that the C path (:mod:`tandem.sim.mujoco.fastloop`) is held to. Returns the rows
    used and the stop reason."""
    step = 0
    for step in range(run.rows):
        stop, reason = _reference_step(run, step)
        if stop:
            break
    return step + 1, reason


def _reference_step(run: _Run, step: int) -> tuple[bool, str | None]:
    """Control step ``step``: read, control, log, check, then hold the torques for the
    physics steps. Returns whether the run stops there, and why (None: it ended)."""
    plant, table, clock = run.plant, run.table, run.clock
    t = step * run.control_dt
    arms = range(len(table.sizes))
    states = [plant.joint_state(k) for k in arms]
    readings = [plant.sensor_reading(k) for k in arms]
    tick = clock()
    command = run.controller.step(t, states, readings)
    elapsed_us = 1e6 * (clock() - tick)  # the controller's step (not the motors')
    wrist = getattr(run.controller, "wrist_filter", None)  # a controller without one: None
    table.record_sensors(step, command.torques, readings, plant, wrist)
    command.torques = plant.applied(command.torques)
    if command.close_grasp:
        plant.close_grasp()
    if command.grip is not None:  # friction grasps: the grip the controller commands
        plant.set_grip(command.grip)
    table.record(step, states, command, plant.grasp_closed, plant.true_object_position(),
                 elapsed_us, plant.true_object_twist())  # fmt: skip
    run.phases.append(command.phase)
    if run.progress is not None and step % 100 == 0:
        run.progress(t)
    if run.frame_every and step % run.frame_every == 0:
        run.frames.append(plant.data.qpos.copy())
    if not run.monitor.within(table.data[step], run.bounded):
        reason = diverged(states, command.wrenches, command.torques, run.limit)
        if reason is not None:
            return True, f"diverged at t = {t:.4g} s: {reason}"
    if clock() - run.start > run.wall_budget:
        return True, run.out_of_time(step)
    if step == run.rows - 1:
        plant.forward()  # no period follows: the truth of the state reached
        table.record_truth(step, plant)
        return True, None
    plant.step(command.torques, run.substeps)
    table.record_truth(step, plant)
    if plant.unstable():
        return True, run.unstable(step)  # the state reached is MuJoCo's reset, not a row
    return False, None


class _Table:
    """The log as one table, a row per control step (one copy per step into it), read
    back as :class:`CarryLog`'s arrays at the end. Rows not reached stay NaN."""

    def __init__(
        self, sizes: list[int], rows: int, sensors: bool, wrist: bool, pads: bool = False
    ) -> None:
        self.sizes, count = sizes, len(sizes)
        widths = [("q", n) for n in sizes] + [("qd", n) for n in sizes]
        widths += [("tau", n) for n in sizes]
        widths += [("wrench", 6 * count), ("desired", 6 * count), ("offsets", 3 * count)]
        widths += [("held", 6 * count)]
        widths += [("shares", count), ("scalars", len(_SCALARS)), ("load", 6), ("object", 3)]
        widths += [("closed", 1), ("us", 1)]
        controller_blocks = len(widths)
        widths += [("true", RAW_WIDTH * count)]  # Plant.true_grasps_raw's
        widths += [("twist", 6)]  # Plant.true_object_twist's, at the row's state
        widths += [("tau_cmd", n) for n in sizes]  # record_sensors' blocks
        if sensors:  # the sensors as they are: measured, ideal, and what was added
            widths += [("reading", 6 * count), ("true_reading", 6 * count)]
            widths += [("sensor_error", 6 * count)]
        if wrist:
            widths += [("filtered", 6 * count)]
        if pads:  # friction grasps: Plant.true_pads_raw's
            widths += [("pads", PAD_RAW_WIDTH * count)]
        self.blocks: dict[str, list[slice]] = {}
        at = 0
        for index, (name, width) in enumerate(widths):
            if index == controller_blocks:
                self._controller_width = at
            self.blocks.setdefault(name, []).append(slice(at, at + width))
            at += width
        self.data = np.full((rows, at), np.nan)
        truth = self.blocks["true"][0]
        self._truth = self.data[:, truth].reshape(rows, count, RAW_WIDTH)
        self._pads = None
        if pads:
            self._pads = self.data[:, self.blocks["pads"][0]].reshape(rows, count, PAD_RAW_WIDTH)

    def bounded(self) -> np.ndarray:
        """The columns of a row that :class:`Bounds` tests: every arm's joint speeds,
        then torques, then each arm's wrist force (the first three of its wrench)."""
        wrench = self.blocks["wrench"][0].start
        columns = [np.arange(b.start, b.stop) for b in self.blocks["qd"] + self.blocks["tau"]]
        columns += [wrench + 6 * k + np.arange(3) for k in range(len(self.sizes))]
        return np.concatenate(columns)

    def record_sensors(
        self,
        step: int,
        commanded: list[FloatArray],
        readings: list[FloatArray],
        plant: Plant,
        wrist: object,
    ) -> None:
        """The row's commanded torques and, when the sensors or the controller's wrist
        filter are on, the readings as measured, ideal, the error added and filtered."""
        row, blocks = self.data[step], self.blocks
        for k, tau in enumerate(commanded):
            row[blocks["tau_cmd"][k]] = tau
        if "reading" in blocks:
            row[blocks["reading"][0]] = np.concatenate(readings)
            row[blocks["true_reading"][0]] = plant.true_readings().reshape(-1)
            assert plant.sensors is not None
            row[blocks["sensor_error"][0]] = plant.sensors.added.reshape(-1)
        if "filtered" in blocks:
            row[blocks["filtered"][0]] = wrist.last.reshape(-1)  # type: ignore[attr-defined]

    def record_truth(self, step: int, plant: Plant) -> None:
        """The row's privileged blocks from the plant: the grasps' (and the pads')."""
        plant.true_grasps_raw(self._truth[step])
        if self._pads is not None:
            plant.true_pads_raw(self._pads[step])

    def record(
        self,
        step: int,
        states: list[tuple[FloatArray, FloatArray]],
        command: CarryCommand,
        closed: bool,
        true_object_position: FloatArray,
        elapsed_us: float,
        true_object_twist: FloatArray,
    ) -> None:
        self.data[step, self.blocks["twist"][0]] = true_object_twist
        np.concatenate(
            [
                *(q for q, _ in states), *(qd for _, qd in states), *command.torques,
                command.wrenches.reshape(-1), command.desired_wrenches.reshape(-1),
                command.offsets.reshape(-1), command.held.reshape(-1), command.shares,
                (command.theta, command.energy, command.energy_even, command.lyapunov,
                 command.position_error, command.force_error),
                command.load_wrench, true_object_position, (float(closed), elapsed_us),
            ],
            out=self.data[step, : self._controller_width],
        )  # fmt: skip

    def log(
        self,
        used: int,
        control_dt: float,
        phases: list[str],
        frames: list[FloatArray],
        *,
        incomplete: bool,
        stop_reason: str | None,
        wall_time: float,
    ) -> CarryLog:
        data, blocks, count = self.data[:used], self.blocks, len(self.sizes)

        def block(name: str, k: int = 0) -> FloatArray:
            return data[:, blocks[name][k]].copy()

        wrenches = block("wrench").reshape(used, count, 6)
        desired = block("desired").reshape(used, count, 6)
        offsets = block("offsets").reshape(used, count, 3)
        scalars, load, step_us = block("scalars"), block("load"), block("us")[:, 0]
        raw = block("true").reshape(used, count, RAW_WIDTH)
        truth, rates = grasp_truth(raw), wrist_rates(raw)
        points = truth[:, :, 12:15]
        internal = internal_part(truth[:, :, :6], points)
        held = block("held").reshape(used, count, 6)
        internal_held = internal_part(held, points)

        def per_arm(name: str) -> list[FloatArray]:  # a (T, 6 N) block, arm by arm
            if name not in blocks:
                return []
            values = block(name).reshape(used, count, 6)
            return [values[:, k] for k in range(count)]

        return CarryLog(
            t=control_dt * np.arange(used, dtype=np.float64),
            q=[block("q", k) for k in range(count)],
            qd=[block("qd", k) for k in range(count)],
            tau=[block("tau", k) for k in range(count)],
            wrench=[wrenches[:, k] for k in range(count)],
            desired=[desired[:, k] for k in range(count)],
            held=[held[:, k] for k in range(count)],
            load=load,
            offsets=[offsets[:, k] for k in range(count)],
            shares=block("shares"),
            theta=scalars[:, 0],
            energy=scalars[:, 1],
            energy_even=scalars[:, 2],
            lyapunov=scalars[:, 3],
            position_error=scalars[:, 4],
            force_error=scalars[:, 5],
            phase=phases,
            grasp_closed=block("closed")[:, 0],
            true_object_position=block("object"),
            true_object_twist=block("twist"),
            true_internal_force=wrenches[:, 0, :3] - scalars[:, :1] * load[:, :3],
            true_grasp_wrench=[truth[:, k, :6] for k in range(count)],
            true_weld_wrench=[truth[:, k, 6:12] for k in range(count)],
            true_grasp_point=[points[:, k] for k in range(count)],
            true_internal_wrench=[internal[:, k] for k in range(count)],
            true_internal_held=[internal_held[:, k] for k in range(count)],
            true_wrist_rate=[rates[:, k] for k in range(count)],
            steps=used,
            incomplete=incomplete,
            stop_reason=stop_reason,
            wall_time=wall_time,
            controller_time=float(np.nansum(step_us)) * 1e-6,
            controller_us=step_us,
            frames=frames,
            commanded=[block("tau_cmd", k) for k in range(count)],  # NaN: not logged
            readings=per_arm("reading"),
            true_readings=per_arm("true_reading"),
            sensor_error=per_arm("sensor_error"),
            filtered=per_arm("filtered"),
        )


def internal_part(wrenches: FloatArray, points: FloatArray) -> FloatArray:
    """The internal part of grasp wrenches: their projection onto the null space of W.

    ``wrenches`` (T, N, 6) [N, N m] at the grasp points ``points`` (T, N, 3) [m], one grasp
    per row: returns ``(I − W⁺W) F`` per row, (T, N, 6), with W of eq 29
    (:func:`tandem.load.grasp.grasp_matrix`; ``W⁺ = Wᵀ (W Wᵀ)⁻¹``). The null space of W
    (no net force, no net moment) and so this projection do not depend on W's reference
    point; the points' centroid is taken, for conditioning. A row with a non-finite
    entry gives NaN.
    """
    rows, count = wrenches.shape[:2]
    offsets = points - points.mean(axis=1, keepdims=True)
    grasp = np.zeros((rows, 6, 6 * count))
    for k in range(count):
        block = grasp[:, :, 6 * k : 6 * k + 6]
        block[:, 0, 0] = block[:, 1, 1] = block[:, 2, 2] = 1.0
        block[:, 3, 3] = block[:, 4, 4] = block[:, 5, 5] = 1.0
        x, y, z = offsets[:, k, 0], offsets[:, k, 1], offsets[:, k, 2]
        block[:, 3, 1], block[:, 3, 2] = -z, y  # [r ×] below the identity (eq 29)
        block[:, 4, 0], block[:, 4, 2] = z, -x
        block[:, 5, 0], block[:, 5, 1] = -y, x
    flat = wrenches.reshape(rows, 6 * count)
    good = np.isfinite(flat).all(axis=1) & np.isfinite(offsets).all(axis=(1, 2))
    out = np.full((rows, 6 * count), np.nan)
    if good.any():
        w, f = grasp[good], flat[good]
        total = np.einsum("tij,tj->ti", w, f)
        gram = np.einsum("tij,tkj->tik", w, w)
        out[good] = f - np.einsum("tji,tj->ti", w, np.linalg.solve(gram, total[..., None])[..., 0])
    return out.reshape(rows, count, 6)
