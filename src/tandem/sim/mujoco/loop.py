"""The MuJoCo control loop: the controller at the control rate, the physics at its own.

Each control period the loop reads the encoders and the wrist sensors, asks the
controller for torques, and holds them for ``substeps`` physics steps. Monitors observe
the loop (they log; they never steer it). A run that blows up stops at the first sign
with one line naming the time and the cause, and keeps what it logged.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry import CarryController
from tandem.sim.mujoco.plant import Plant

__all__ = ["CarryLog", "run_loop"]

MAX_JOINT_SPEED = 50.0  # [rad/s]: far above any arm's rating
MAX_WRENCH_FACTOR = 100.0  # a sensor reading above this many times the load's weight


@dataclass
class CarryLog:
    """What one run logged, one row per control step (see :mod:`tandem.sim.mujoco.run`)."""

    t: FloatArray
    q: list[FloatArray]  # per arm (T, n)
    qd: list[FloatArray]
    tau: list[FloatArray]
    wrench: list[FloatArray]  # per arm (T, 6): F_k as the controller read it
    desired: list[FloatArray]  # per arm (T, 6): F_d,k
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
    true_object_position: FloatArray  # (T, 3), privileged
    true_internal_force: FloatArray  # (T, 3), privileged: the sensors' forces minus the load share
    steps: int
    incomplete: bool
    stop_reason: str | None
    wall_time: float
    controller_time: float
    controller_us: FloatArray  # (T,) each control step's controller time [µs]
    frames: list[FloatArray]  # full qpos every frame_every control steps (for the video)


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
    arms = range(len(plant.scene.arms))
    sizes = [int(a.nv) for a in plant.scene.arms]
    q_log = [np.full((rows, n), np.nan) for n in sizes]
    qd_log = [np.full((rows, n), np.nan) for n in sizes]
    tau_log = [np.full((rows, n), np.nan) for n in sizes]
    wrench_log = np.full((rows, len(sizes), 6), np.nan)
    desired_log = np.full((rows, len(sizes), 6), np.nan)
    offsets_log = np.full((rows, len(sizes), 3), np.nan)
    shares_log = np.full((rows, len(sizes)), np.nan)
    scalar_log = np.full((rows, len(_SCALARS)), np.nan)
    load_log = np.full((rows, 6), np.nan)
    object_log = np.full((rows, 3), np.nan)
    closed_log = np.zeros(rows)
    step_us = np.full(rows, np.nan)
    phases: list[str] = []
    frames: list[FloatArray] = []
    limit = MAX_WRENCH_FACTOR * max(weight_scale, 10.0)
    monitor = _Bounds(sizes, limit)
    clock = time.perf_counter
    start = clock()
    reason: str | None = None
    step = 0
    # the objects made so far are left out of the collector's scans while the loop runs,
    # so that a full collection does not stall a control step for milliseconds
    gc.freeze()
    try:
        for step in range(rows):
            t = step * control_dt
            states = [plant.joint_state(k) for k in arms]
            readings = [plant.sensor_reading(k) for k in arms]
            tick = clock()
            command = controller.step(t, states, readings)
            command.torques = [plant.applied(k, command.torques[k]) for k in arms]
            step_us[step] = 1e6 * (clock() - tick)
            for k in arms:
                q_log[k][step] = states[k][0]
                qd_log[k][step] = states[k][1]
                tau_log[k][step] = command.torques[k]
            wrench_log[step] = command.wrenches
            desired_log[step] = command.desired_wrenches
            offsets_log[step] = command.offsets
            shares_log[step] = command.shares
            scalar_log[step] = (
                command.theta, command.energy, command.energy_even, command.lyapunov,
                command.position_error, command.force_error,
            )  # fmt: skip
            load_log[step] = command.load_wrench
            if command.close_grasp:
                plant.close_grasp()
            closed_log[step] = plant.grasp_closed  # in force for this period
            object_log[step] = plant.true_object_position()
            phases.append(command.phase)
            if progress is not None and step % 100 == 0:
                progress(t)
            if frame_every and step % frame_every == 0:
                frames.append(plant.data.qpos.copy())
            if not monitor.within(states, command.torques, command.wrenches):
                reason = _diverged(states, command.wrenches, command.torques, limit)
            if reason is not None:
                reason = f"diverged at t = {t:.4g} s: {reason}"
                break
            if clock() - start > wall_budget:
                reason = (
                    f"stopped at t = {t:.4g} s: the wall-clock budget of {wall_budget:g} s ran out"
                )
                break
            if step == rows - 1:
                break
            plant.step(command.torques, substeps)
            if plant.unstable():
                reason = (
                    f"diverged at t = {t + control_dt:.4g} s: MuJoCo met a non-finite or huge "
                    "position, velocity or acceleration (a physics step too large for the "
                    "stiffness?)"
                )
                step += 1
                break
    finally:
        gc.unfreeze()
    used = step + 1
    wall = clock() - start
    scalars = scalar_log[:used]
    wrenches = wrench_log[:used]
    return CarryLog(
        t=control_dt * np.arange(used, dtype=np.float64),
        q=[a[:used] for a in q_log],
        qd=[a[:used] for a in qd_log],
        tau=[a[:used] for a in tau_log],
        wrench=[wrenches[:, k] for k in arms],
        desired=[desired_log[:used, k] for k in arms],
        load=load_log[:used],
        offsets=[offsets_log[:used, k] for k in arms],
        shares=shares_log[:used],
        theta=scalars[:, 0],
        energy=scalars[:, 1],
        energy_even=scalars[:, 2],
        lyapunov=scalars[:, 3],
        position_error=scalars[:, 4],
        force_error=scalars[:, 5],
        phase=phases[:used],
        grasp_closed=closed_log[:used],
        true_object_position=object_log[:used],
        true_internal_force=wrenches[:, 0, :3] - scalars[:, :1] * load_log[:used, :3],
        steps=used,
        incomplete=reason is not None,
        stop_reason=reason,
        wall_time=wall,
        controller_time=float(np.nansum(step_us)) * 1e-6,
        controller_us=step_us[:used],
        frames=frames,
    )


class _Bounds:
    """One vectorised test of the step's joint speeds, torques and wrist forces against
    their limits (NaN fails it); :func:`_diverged` says what crossed, when one did."""

    def __init__(self, sizes: list[int], force_limit: float) -> None:
        count = len(sizes)
        huge = np.finfo(np.float64).max  # a torque need only be finite
        limits = [np.full(n, MAX_JOINT_SPEED) for n in sizes]
        limits += [np.full(n, huge) for n in sizes]
        limits.append(np.full(3 * count, force_limit))
        self._limits = np.concatenate(limits)
        self._values = np.empty_like(self._limits)

    def within(
        self,
        states: list[tuple[FloatArray, FloatArray]],
        torques: list[FloatArray],
        wrenches: FloatArray,
    ) -> bool:
        values = self._values
        np.concatenate(
            [*(qd for _, qd in states), *torques, wrenches[:, :3].reshape(-1)], out=values
        )
        np.abs(values, out=values)
        return bool((values <= self._limits).all())


def _diverged(
    states: list[tuple[FloatArray, FloatArray]],
    wrenches: FloatArray,
    torques: list[FloatArray],
    limit: float,
) -> str | None:
    """What blew up, or None. A NaN fails every comparison, so ``not x <= limit`` is
    true for it too."""
    for k, tau in enumerate(torques):
        if not np.isfinite(tau).all():
            return f"the controller commanded a non-finite torque to arm {k}"
    for k, (_, qd) in enumerate(states):
        speed = float(np.abs(qd).max())
        if not speed <= MAX_JOINT_SPEED:
            return f"arm {k}'s joint speed reached {speed:.3g} rad/s (limit {MAX_JOINT_SPEED:g})"
    magnitude = float(np.abs(wrenches[:, :3]).max())
    if not magnitude <= limit:
        return f"a wrist force reached {magnitude:.3g} N (limit {limit:.3g} N)"
    return None
