"""The MuJoCo control loop: the controller at the control rate, the physics at its own.

Each control period the loop reads the encoders and the wrist sensors, asks the
controller for torques, and holds them for ``substeps`` physics steps. Monitors observe
the loop (they log; they never steer it). A run that blows up stops at the first sign
with one line naming the time and the cause, and keeps what it logged.
"""

from __future__ import annotations

import math
import time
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


def _allocate(rows: int, sizes: list[int]) -> dict[str, object]:
    return {
        "q": [np.full((rows, n), np.nan) for n in sizes],
        "qd": [np.full((rows, n), np.nan) for n in sizes],
        "tau": [np.full((rows, n), np.nan) for n in sizes],
        "wrench": [np.full((rows, 6), np.nan) for _ in sizes],
        "desired": [np.full((rows, 6), np.nan) for _ in sizes],
        "offsets": [np.full((rows, 3), np.nan) for _ in sizes],
    }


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
    """
    rows = round(duration / control_dt) + 1
    arms = len(plant.scene.arms)
    sizes = [int(a.nv) for a in plant.scene.arms]
    buf = _allocate(rows, sizes)
    scalars = {
        name: np.full(rows, np.nan)
        for name in (
            "t",
            "theta",
            "energy",
            "energy_even",
            "lyapunov",
            "position_error",
            "force_error",
            "grasp_closed",
        )
    }
    load = np.full((rows, 6), np.nan)
    obj = np.full((rows, 3), np.nan)
    internal = np.full((rows, 3), np.nan)
    phases: list[str] = []
    frames: list[FloatArray] = []
    limit = MAX_WRENCH_FACTOR * max(weight_scale, 10.0)
    start = time.perf_counter()
    control_time = 0.0
    step_us = np.full(rows, np.nan)
    reason: str | None = None
    step = 0
    for step in range(rows):
        t = step * control_dt
        states = [plant.joint_state(k) for k in range(arms)]
        readings = [plant.sensor_reading(k) for k in range(arms)]
        tick = time.perf_counter()
        command = controller.step(t, states, readings)
        spent = time.perf_counter() - tick
        control_time += spent
        step_us[step] = 1e6 * spent
        scalars["t"][step] = t
        for k in range(arms):
            buf["q"][k][step] = states[k][0]  # type: ignore[index]
            buf["qd"][k][step] = states[k][1]  # type: ignore[index]
            buf["tau"][k][step] = command.torques[k]  # type: ignore[index]
            buf["wrench"][k][step] = command.wrenches[k]  # type: ignore[index]
            buf["desired"][k][step] = command.desired_wrenches[k]  # type: ignore[index]
            buf["offsets"][k][step] = command.offsets[k]  # type: ignore[index]
        for name in ("theta", "energy", "energy_even", "lyapunov", "position_error", "force_error"):
            scalars[name][step] = getattr(command, name)
        if command.close_grasp:
            plant.close_grasp()
        scalars["grasp_closed"][step] = float(plant.grasp_closed)  # in force for this period
        load[step] = command.load_wrench
        obj[step] = plant.true_object_pose()[:3, 3]
        internal[step] = _internal_force(command.wrenches, command.load_wrench, command.theta)
        phases.append(command.phase)
        if frame_every and step % frame_every == 0:
            frames.append(plant.data.qpos.copy())
        reason = _diverged(plant, states, command.wrenches, limit)
        if reason is not None:
            reason = f"diverged at t = {t:.4g} s: {reason}"
            break
        if time.perf_counter() - start > wall_budget:
            reason = f"stopped at t = {t:.4g} s: the wall-clock budget of {wall_budget:g} s ran out"
            break
        if step == rows - 1:
            break
        plant.step(command.torques, substeps)
        if plant.unstable():
            reason = (
                f"diverged at t = {t + control_dt:.4g} s: MuJoCo met a non-finite or huge "
                "acceleration (a physics step too large for the stiffness?)"
            )
            step += 1
            break
    used = step + 1
    wall = time.perf_counter() - start

    def cut(a: FloatArray) -> FloatArray:
        return a[:used]

    return CarryLog(
        t=cut(scalars["t"]),
        q=[cut(a) for a in buf["q"]],  # type: ignore[attr-defined]
        qd=[cut(a) for a in buf["qd"]],  # type: ignore[attr-defined]
        tau=[cut(a) for a in buf["tau"]],  # type: ignore[attr-defined]
        wrench=[cut(a) for a in buf["wrench"]],  # type: ignore[attr-defined]
        desired=[cut(a) for a in buf["desired"]],  # type: ignore[attr-defined]
        load=cut(load),
        offsets=[cut(a) for a in buf["offsets"]],  # type: ignore[attr-defined]
        theta=cut(scalars["theta"]),
        energy=cut(scalars["energy"]),
        energy_even=cut(scalars["energy_even"]),
        lyapunov=cut(scalars["lyapunov"]),
        position_error=cut(scalars["position_error"]),
        force_error=cut(scalars["force_error"]),
        phase=phases[:used],
        grasp_closed=cut(scalars["grasp_closed"]),
        true_object_position=cut(obj),
        true_internal_force=cut(internal),
        steps=used,
        incomplete=reason is not None,
        stop_reason=reason,
        wall_time=wall,
        controller_time=control_time,
        controller_us=cut(step_us),
        frames=frames,
    )


def _internal_force(wrenches: FloatArray, load: FloatArray, theta: float) -> FloatArray:
    """The force part of ``F_1 − θ F̂_o``: what arm 1 squeezes beyond its share."""
    return wrenches[0, :3] - theta * load[:3]


def _diverged(
    plant: Plant, states: list[tuple[FloatArray, FloatArray]], wrenches: FloatArray, limit: float
) -> str | None:
    for k, (q, qd) in enumerate(states):
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            return f"arm {k}'s joint state is not finite"
        speed = float(np.abs(qd).max())
        if speed > MAX_JOINT_SPEED:
            return f"arm {k}'s joint speed reached {speed:.3g} rad/s (limit {MAX_JOINT_SPEED:g})"
    magnitude = float(np.abs(wrenches[:, :3]).max())
    if not math.isfinite(magnitude) or magnitude > limit:
        return f"a wrist force reached {magnitude:.3g} N (limit {limit:.3g} N)"
    return None
