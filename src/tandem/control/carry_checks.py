"""The carry controller's argument checks: at construction, and at the step's boundary.

:class:`~tandem.control.carry.CarryController` checks what it is built from once
(:func:`check_controller`: the arms, the plan, the gains and the start poses) and trusts
it in the 1 kHz step. The step's own arguments change every period; they are checked
where it costs nothing: the time with one comparison (:func:`step_time`), and the joint
states and readings only on the step's NumPy path (:func:`check_step`), which the fused C
step falls back to for any input it cannot take, a non-finite one included (its outputs
are checked finite in C). :func:`check_gain_fields` is
:class:`~tandem.control.carry_plan.CarryGains`' own type check. Each problem is a
:class:`~tandem.errors.TandemError` (an ``InputError``, ``ShapeError`` or ``GainError``)
with one line naming the argument.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from tandem._checks import FloatArray, matrix, pose, positive, shown, vector
from tandem.errors import GainError, InputError, ShapeError
from tandem.robots.model import ArmModel

__all__ = [
    "MAX_CARRY_ARMS",
    "MAX_READING",
    "check_controller",
    "check_gain_fields",
    "check_step",
    "fused_command",
    "step_time",
]

MAX_CARRY_ARMS = 64
"""The most arms a carry takes (the grasp's geometry caps it: ``MAX_ARMS``)."""
MAX_READING = 1e150
"""The largest magnitude of a wrist reading or joint state entry [N, N m, rad, rad/s]: the
laws square them (eq 14's springs, the energies of eqs 32–33), which stays finite below
this; far beyond any sensor's range."""

_PLAN = (
    "grasp_offsets", "grasp_rotations", "object_start", "path", "approach_time",
    "close_time", "identify_time", "internal_wrench",
)  # fmt: skip


def _real(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def check_gain_fields(gains: object) -> None:
    """Each field of a ``CarryGains`` is a real number (``feedforward``: a bool); the
    ranges are the gains' own checks. Raises :class:`GainError` naming the field."""
    if not dataclasses.is_dataclass(gains) or isinstance(gains, type):
        raise GainError(f"gains must be a CarryGains, got {shown(gains, 60)}")
    for field in dataclasses.fields(gains):
        value = getattr(gains, field.name)
        if field.name == "feedforward":
            if not isinstance(value, bool | np.bool_):
                raise GainError(f"CarryGains.feedforward must be True or False, got {shown(value)}")
        elif field.name != "kf" and not _real(value):  # kf: a scalar or matrix, checked
            raise GainError(
                f"CarryGains.{field.name} must be a real number, got {shown(value, 60)} "
                f"({type(value).__name__})"
            )


def check_controller(
    arms: Sequence[object], plan: object, gains: object, start_poses: Sequence[Any]
) -> None:
    """What a carry controller is built from (see :class:`~tandem.control.carry.
    CarryController`). Raises InputError, ShapeError or GainError naming the argument."""
    if isinstance(arms, str | bytes) or not isinstance(arms, Sequence):
        raise InputError(f"arms must be a sequence of arm models, got {shown(arms, 60)}")
    if len(arms) < 2:
        raise GainError(f"a carry needs a leader and at least one follower, got {len(arms)} arms")
    if len(arms) > MAX_CARRY_ARMS:
        raise InputError(f"a carry takes at most {MAX_CARRY_ARMS} arms, got {len(arms)}")
    for k, arm in enumerate(arms):
        if not isinstance(arm, ArmModel):
            raise InputError(
                f"arms[{k}] must be an arm model (tandem.robots.ArmModel), got {shown(arm, 60)}"
            )
    check_gain_fields(gains)
    _check_plan(plan, len(arms))
    if isinstance(start_poses, str | bytes) or not isinstance(start_poses, Sequence | np.ndarray):
        raise ShapeError(f"start_poses must be one 4×4 pose per arm, got {shown(start_poses, 60)}")
    if len(start_poses) != len(arms):
        raise ShapeError(
            f"start_poses must be one pose per arm ({len(arms)}), got {len(start_poses)}"
        )
    for k, value in enumerate(start_poses):
        pose(value, f"start_poses[{k}]")


def _check_plan(plan: object, count: int) -> None:
    missing = [name for name in _PLAN if not hasattr(plan, name)]
    if missing or not hasattr(getattr(plan, "path", None), "at"):
        raise InputError(f"plan must be a CarryPlan, got {shown(plan, 60)}")
    p: Any = plan
    for name in ("grasp_offsets", "grasp_rotations"):
        if len(getattr(p, name)) != count:
            raise ShapeError(f"plan.{name} must have one entry per arm ({count})")
    for k in range(count):
        vector(p.grasp_offsets[k], 3, f"plan.grasp_offsets[{k}]")
        rotation = matrix(p.grasp_rotations[k], 3, 3, f"plan.grasp_rotations[{k}]")
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
            raise ShapeError(f"plan.grasp_rotations[{k}] must be a rotation matrix")
    pose(p.object_start, "plan.object_start")
    vector(p.internal_wrench, 6, "plan.internal_wrench")
    positive(p.approach_time, "plan.approach_time")
    positive(p.identify_time, "plan.identify_time")
    if not positive(p.close_time, "plan.close_time") >= p.approach_time:
        raise InputError(
            f"plan.close_time must be ≥ plan.approach_time ({p.approach_time}), got {p.close_time}"
        )


def step_time(t: object) -> float:
    """The step's time ``t`` [s] as a float: a finite real number (the step's caller
    tests the common case, a finite float, itself). Raises InputError."""
    if not _real(t) or not math.isfinite(float(t)):  # type: ignore[arg-type]
        raise InputError(f"t must be a finite time [s], got {shown(t, 60)}")
    return float(t)  # type: ignore[arg-type]


def check_step(
    arms: Sequence[Any], joint_states: Sequence[Any], readings: Sequence[Any]
) -> tuple[Sequence[Any], Sequence[Any]]:
    """One step's joint states ``(q, q̇)`` per arm (nv each) and wrist readings (6 each):
    one per arm, finite, and within :data:`MAX_READING`; returned as they are when they are
    float arrays (a few array operations), else as checked float arrays (lists, integers).

    Raises:
        ShapeError, InputError: naming the entry (``readings[1]``, ``joint_states[0].qd``).
    """
    try:
        arrays = [*(s[0] for s in joint_states), *(s[1] for s in joint_states), *readings]
        expected = [(arm.nv,) for arm in arms] * 2 + [(6,)] * len(arms)
        if [a.shape for a in arrays] == expected and len(joint_states) == len(arms):
            values = np.concatenate(arrays)
            if values.dtype.kind == "f" and np.abs(values).max() <= MAX_READING:
                return joint_states, readings
    except (TypeError, ValueError, IndexError, AttributeError):
        pass
    return _checked(arms, joint_states, readings)


def _checked(
    arms: Sequence[Any], joint_states: Sequence[Any], readings: Sequence[Any]
) -> tuple[list[tuple[FloatArray, FloatArray]], list[FloatArray]]:
    """The step's arguments checked one by one, as float arrays; the first problem is
    raised, naming its entry."""
    count = len(arms)
    for name, values in (("joint_states", joint_states), ("readings", readings)):
        if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
            raise ShapeError(f"{name} must be one entry per arm ({count}), got {shown(values, 60)}")
        if len(values) != count:
            raise ShapeError(f"{name} must be one entry per arm ({count}), got {len(values)}")
    states, sensed = [], []
    for k, arm in enumerate(arms):
        state = joint_states[k]
        if not isinstance(state, Sequence | np.ndarray) or len(state) != 2:
            raise ShapeError(f"joint_states[{k}] must be a pair (q, qd), got {shown(state, 60)}")
        q, qd = (
            _bounded(vector(value, int(arm.nv), f"joint_states[{k}].{part}"), part, k)
            for part, value in (("q", state[0]), ("qd", state[1]))
        )
        states.append((q, qd))
        sensed.append(_bounded(vector(readings[k], 6, f"readings[{k}]"), "", k))
    return states, sensed


def _bounded(values: FloatArray, part: str, k: int) -> FloatArray:
    largest = float(np.abs(values).max())
    if not largest <= MAX_READING:
        name = f"joint_states[{k}].{part}" if part else f"readings[{k}]"
        raise InputError(f"{name} holds {largest:.3g}, beyond the {MAX_READING:g} a step takes")
    return values


def fused_command(fused: Any, *args: Any) -> Any:
    """``fused.command(*args)`` (:meth:`~tandem.control.carry_step.CarryStep.command`), or
    None for arguments it cannot even unpack (joint states that are not pairs, a reading
    that is no sequence): the step's NumPy path, which :func:`check_step` guards, then
    names what is wrong. Free in the common case (a ``try`` costs nothing)."""
    try:
        return fused.command(*args)
    except (TypeError, ValueError, IndexError):
        return None
