"""The MuJoCo carry loop's C path: many control steps per call, without Python between.

:func:`tandem.sim.mujoco.loop.run_loop` runs its control steps here when it can. One
call of the C kernel ``loop_block`` runs control steps until an event, each as the
reference step in Python (``loop._reference_step``) does it: it reads the encoders,
the wrist sensors and the object's position straight from ``MjData``, calls the
controller's fused step (:class:`~tandem.control.carry_step.CarryStep`: the positioning
before the carry, the carry of eqs 3, 4, 31, 37), clips the torques to the effort limits
(:meth:`~tandem.sim.mujoco.plant.Plant.applied`), writes the log row, tests the bounds
and the wall-clock budget, holds the torques for ``substeps`` calls of MuJoCo's
``mj_step``, writes the privileged rows (:meth:`~tandem.sim.mujoco.plant.Plant.
true_grasps_raw`) and reads MuJoCo's instability counters. With friction grasps it also
holds each gripper's grip motor at the controller's command
(:meth:`~tandem.control.carry_split.CarrySplit.grip_command`: the opening force, the grip
once the grasp closed), writes the pads' rows
(:meth:`~tandem.sim.mujoco.plant.Plant.true_pads_raw`) and, with a constrained split,
takes the carry step in C (:meth:`~tandem.control.carry_split.ConstrainedStep.
loop_pinch`'s arrays; a step whose last active set does not hold is declined, below, and
the controller's own step solves its QP); the split's log of the steps it ran is written
after each call (:meth:`~tandem.control.carry_split.CarrySplit.record_rows`). It returns
to Python:

* for the steps that change the controller's state (the grasp's closing, the carry's
  first step, where the load's estimate and the blends are set) and the run's last
  step: those run the reference step;
* for a step the fused step declines (an input it cannot take, a case the NumPy path
  decides): that step runs the reference step, the controller's NumPy path;
* at a stop: the bounds (the reason is the reference's), the wall-clock budget,
  MuJoCo's instability, or a MuJoCo error (raised as ``mujoco.FatalError``, as the
  bindings raise it).

The identification's readings that the C steps kept are handed to the controller after
each call, in step order, before the carry's first step uses them: the summed wrench to
the load's hold, each arm's wrench (the log's row) to the blend's mean F_h
(:meth:`~tandem.control.carry_held.HeldPlan.hold_reading`). The log is the
reference's row for row (the same numbers: the same kernels, the same MuJoCo calls),
except ``controller_us``: here it is the time of the fused step alone, without the
Python call around it. The progress observer is called from C at the same steps, at the
same point of the step, as the reference calls it; every 100 steps the C path lets other
threads and the signal handlers run, as the interpreter would between Python steps.

When it runs: the C kernels are built, MuJoCo's shared library has ``mj_step`` and the
thread-local log-handler hook (found at run time with ``dlopen``, nothing linked at
build time), the controller is a :class:`~tandem.control.carry.CarryController` with its
fused step, and the plant says its stages are the ideal ones
(:meth:`~tandem.sim.mujoco.plant.Plant.fast_path_supported`) and does not override what
the C path stands in for. Otherwise, or with ``TANDEM_REFERENCE_LOOP=1`` in the
environment, the loop runs the reference step in Python for every control step. A
constrained split runs here only where it has its C build.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tandem._native import kernel
from tandem.control.carry import CarryController
from tandem.control.carry_split import ConstrainedStep
from tandem.control.carry_step import loop_entry
from tandem.sim.mujoco.plant import Plant

__all__ = ["FastLoop", "unavailable"]

_PHASES = ("approach", "identify", "carry", "identify")  # loop_block's phase codes
_COLUMNS = (
    "q", "qd", "tau", "wrench", "desired", "offsets", "held", "shares", "scalars", "load",
    "object", "closed", "us", "true", "twist", "tau_cmd", "pads",
)  # fmt: skip
_PLANT_STAGES = (
    "joint_state", "sensor_reading", "applied", "step", "true_grasps_raw", "unstable",
    "true_object_position", "close_grasp", "grasp_closed", "set_grip", "true_pads_raw",
)  # fmt: skip
Stop = tuple[bool, str | None]  # a step's (whether the run stops, why)
_loop_open = kernel("loop_open")
_loop_block = kernel("loop_block")
_opened: str | None = None  # why the library cannot be used ("" once it can)


def unavailable() -> str | None:
    """Why the C path cannot run in this process (None: it can): no kernels, or
    MuJoCo's shared library without a symbol the path calls."""
    global _opened
    if _loop_open is None:
        return "the C kernels are not built"
    if _opened is None:
        import mujoco

        folder = Path(mujoco.__file__).parent
        found = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
        if not found:
            _opened = f"no MuJoCo shared library in {folder}"
        else:
            answer = _loop_open(str(found[0]))
            _opened = "" if answer is True else str(answer)
    return _opened or None


def _supported(run: Any) -> bool:
    """Whether ``run``'s plant and controller are those the C path implements."""
    plant, controller = run.plant, run.controller
    if os.environ.get("TANDEM_REFERENCE_LOOP", "") not in ("", "0") or unavailable():
        return False
    if type(controller) is not CarryController or not isinstance(plant, Plant):
        return False
    if any(getattr(type(plant), name) is not getattr(Plant, name) for name in _PLANT_STAGES):
        return False
    entry = loop_entry(controller)
    if entry is None or not plant.fast_path_supported():
        return False
    split = controller.split  # a constrained split runs in C where it has its C build
    return split is None or not split.constrained or _pinch(entry[0]) is not None


def _pinch(fused: Any) -> tuple[Any, ...] | None:
    """The constrained split's arrays for ``loop_block`` (None: not a constrained step)."""
    return fused.loop_pinch() if isinstance(fused, ConstrainedStep) else None


class FastLoop:
    """One run's C path: the layout of its arrays, built once (see the module docstring).

    Use :meth:`of`, which gives None when the run takes the reference step throughout.
    """

    def __init__(self, run: Any) -> None:
        self.state = run
        plant, controller, table = run.plant, run.controller, run.table
        entry = loop_entry(controller)
        assert entry is not None  # FastLoop.of checked it
        self.fused, self.hold_to = entry
        scene, model, data = plant.scene, plant.model, plant.data
        plan = controller.plan
        self.close_time, self.carry_time = float(plan.close_time), float(plan.carry_time)
        window = plan.close_time + 0.5 * plan.identify_time  # as CarryController.step
        header = [
            len(table.sizes), run.control_dt, run.substeps, self.close_time, self.carry_time,
            window, plan.approach_time, run.limit, run.wall_budget, 0.0, run.frame_every,
            0.0, table.data.shape[1], scene.object_body, scene.dof_object, scene.qpos_object,
        ]  # fmt: skip
        blocks = table.blocks
        header += [blocks[name][0].start if name in blocks else -1 for name in _COLUMNS]
        roots = model.body_rootid[list(scene.handle_body)]
        split = controller.split  # friction grasps: the grip held, the split's steps logged
        grips = (split.grip_command(False), split.grip_command(True)) if split else ((), ())
        flanges = model.body_parentid[list(scene.handle_body)]
        for k, (n, handle, root) in enumerate(zip(table.sizes, scene.handle_body, roots,
                                                  strict=True)):  # fmt: skip
            header += [n, handle, int(root)]
            if split is None:
                header += [-1, -1, -1, 0.0, 0.0]
            else:
                header += [*scene.pad_bodies[k], scene.grip_actuator[k]]
                header += [float(grips[0][k]), float(grips[1][k])]
            header += [int(flanges[k])]
        self.split = split
        self.pinch = _pinch(self.fused)
        low, high = plant.effort_limits
        joints = [np.concatenate(scene.qpos_arm), np.concatenate(scene.dof_arm)]
        joints += [np.concatenate(scene.actuator_arm), low, high]
        sensors = [np.asarray(s, dtype=float) for s in scene.sensor_arm]
        self.layout = np.concatenate([np.array(header, dtype=float), *joints, *sensors])
        self.views = (
            data.qpos, data.qvel, data.sensordata, data.ctrl, data.cfrc_ext, data.cfrc_int,
            data.xpos, data.subtree_com, data.xmat, data.cvel,
        )  # fmt: skip
        number = data.warning.number  # a live view of MuJoCo's counters
        self.warnings = tuple(
            int(number.ctypes.data) + int(w) * number.strides[0] for w in plant.bad_state_warnings
        )
        self.addresses = (int(model._address), int(data._address))
        rows = run.rows
        self.hold = np.zeros((rows, 22))
        frames = (rows - 1) // run.frame_every + 1 if run.frame_every else 0
        self.frames = np.zeros((frames, model.nq))
        self.codes = np.zeros(rows)
        steps = np.arange(rows) * run.control_dt
        # the steps whose controller state changes: the grasp's closing, the carry's start
        self.python_steps = {
            int(np.argmax(steps >= time)) for time in (self.close_time, self.carry_time)
            if steps[-1] >= time
        }  # fmt: skip
        self.python_steps.add(rows - 1)

    @classmethod
    def of(cls, run: Any) -> FastLoop | None:
        """The C path of ``run`` (``loop._Run``), or None where it does not apply."""
        return cls(run) if _supported(run) else None

    def run(self, reference: Callable[[Any, int], Stop]) -> tuple[int, str | None]:
        """Run the loop to its end or stop; ``reference`` is the reference step. Returns
        the rows used and the stop reason (None: the run ended)."""
        run, step = self.state, 0
        while True:
            if step in self.python_steps:
                stop, reason = reference(run, step)
                step += 1
                if stop:
                    return step, reason
                continue
            end = min(s for s in self.python_steps if s > step)
            next_step, event, message = self._block(step, end)
            if event == 1:  # the fused step declined: the controller's own path
                stop, reason = reference(run, next_step)
                if stop:
                    return next_step + 1, reason
                next_step += 1
            elif event >= 2:
                return next_step, self._stop(next_step - 1, event, message)
            step = next_step

    def _block(self, first: int, stop: int) -> tuple[int, int, str | None]:
        """``loop_block`` over steps first … stop − 1, then what its rows owe Python: the
        phases, the identification's readings and the frames."""
        run = self.state
        self.layout[9] = run.wall_budget - (run.clock() - run.start)  # the budget left
        self.layout[11] = float(run.plant.grasp_closed)
        assert _loop_block is not None  # FastLoop.of checked it
        next_step, event, message = _loop_block(
            self.layout, self.fused.params, self.views, run.table.data, self.hold,
            self.frames, self.codes, *self.addresses, self.warnings, first, stop, run.progress,
            self.pinch,
        )  # fmt: skip
        done = next_step  # the rows written: first … done − 1
        codes = self.codes[first:done].astype(int).tolist()
        run.phases.extend(_PHASES[c] for c in codes)
        if self.split is not None and done > first:  # the split's log of these steps
            desired = run.table.data[first:done, run.table.blocks["desired"][0]]
            self.split.record_rows(
                desired.reshape(done - first, -1, 6), self.codes[first:done] == 2,
                bool(self.layout[11]),
            )  # fmt: skip
        wrench = run.table.blocks["wrench"][0]  # the hold's F_k, for the blend's F_h
        for i, code in enumerate(codes):
            if code == 3:
                row = self.hold[first + i]
                self.hold_to.add(row[:6].copy(), row[6:].reshape(4, 4).copy())
                step = first + i
                run.controller.hold_reading(
                    step * run.control_dt, run.table.data[step, wrench].reshape(-1, 6)
                )
        if run.frame_every:
            every = run.frame_every
            for index in range(-(-first // every), -(-done // every)):
                run.frames.append(self.frames[index].copy())
        return next_step, event, message

    def _stop(self, step: int, event: int, message: str | None) -> str:
        """The stop reason of an event at ``step`` (a MuJoCo error is raised)."""
        if event == 2:
            return str(self.state.diverged_at(step))
        if event == 3:
            return str(self.state.out_of_time(step))
        if event == 4:
            return str(self.state.unstable(step))
        import mujoco

        raise mujoco.FatalError(message)
