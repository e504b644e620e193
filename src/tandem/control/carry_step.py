"""The carry phase's control step in one C call (the 1 kHz path of
:class:`~tandem.control.carry.CarryController`).

One call chains, in C, what the controller's NumPy path does in turn: each arm's terms of
eq 1 (:mod:`tandem.robots.chain`), the wrist sensors and the estimated load, the shares
(θ* of eq 37 for two arms, the simplex optimum for N), the object's minimum-jerk path,
and the laws of eqs 3 and 4 with the split of eq 31, the energies of eqs 32–33 and V of
eq 14. :class:`CarryStep` lays out the parameters once and reads the results back; the
tests hold it to the NumPy path.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem._native import kernel
from tandem.control.carry_plan import CarryCommand
from tandem.control.identification import LoadHold
from tandem.control.path import MinJerkPath, min_jerk, rotation_log

__all__ = ["CarryStep", "PositionResult", "StepResult", "loop_entry"]

_carry_step = kernel("carry_step")
_position_step = kernel("position_step")
_FIXED = 45  # see _kernels_step.c: N, K, the law's 22 numbers, ĉ, F_i, the leader's grasp
_LAW = slice(2, 24)
_MASS = 23
_COM = slice(24, 27)
_SCALARS = 5  # E(θ), E(1/N), V, |e1 position|, the worst force error


RING = 3
"""How many output arrays, with their views, a fused step keeps for reuse: a step's
outputs go into one whose arrays nobody else holds any more (:class:`_Ring`)."""


class _Reusable:
    """Outputs of a kernel, views of one array, that a later step may write again once
    no one else holds any of them: :meth:`free` tells from the arrays' reference counts
    (a caller's command, a view or a buffer of any of them counts), against their counts
    when only this object held them."""

    _arrays: tuple[FloatArray, ...]
    _counts: tuple[int, ...]

    def _hold(self, *arrays: FloatArray) -> None:
        self._arrays = arrays
        self._counts = ()

    def settle(self) -> None:
        """Take the counts of now as those of free arrays (call it once made, before any
        one else can hold them)."""
        self._counts = _references(self._arrays)

    def free(self) -> bool:
        return _references(self._arrays) == self._counts


def _references(arrays: tuple[FloatArray, ...]) -> tuple[int, ...]:
    return tuple([sys.getrefcount(a) for a in arrays])


class StepResult(_Reusable):
    """One step's outputs: views of the one array the kernel wrote."""

    __slots__ = (
        "_arrays", "_counts", "desired", "flat", "held", "load", "offsets", "scalars",
        "shares", "torques", "wrenches",
    )  # fmt: skip

    def __init__(self, flat: FloatArray, sizes: Sequence[int]) -> None:
        count = len(sizes)
        self.flat = flat
        self.torques, at = _torques(flat, sizes)
        self.wrenches = flat[at : at + 6 * count].reshape(count, 6)
        self.desired = flat[at + 6 * count : at + 12 * count].reshape(count, 6)
        at += 12 * count
        self.load = flat[at : at + 6]
        self.offsets = flat[at + 6 : at + 6 + 3 * count].reshape(count, 3)
        at += 6 + 3 * count
        self.shares = flat[at : at + count]
        self.scalars = flat[at + count : at + count + _SCALARS]
        at += count + _SCALARS
        self.held = flat[at : at + 6 * count].reshape(count, 6)
        self._hold(flat, *self.torques, self.wrenches, self.desired, self.load, self.offsets,
                   self.shares, self.scalars, self.held)  # fmt: skip


class _Ring:
    """A few kernel outputs kept for reuse (see :data:`RING`): :meth:`next` gives one
    that nobody else holds, or a new one."""

    def __init__(self, make: Any) -> None:
        self._make = make
        self._kept: list[Any] = []
        self._turn = 0

    def next(self) -> Any:
        kept = self._kept
        for _ in range(len(kept)):
            self._turn = (self._turn + 1) % len(kept)
            # held by the list alone (and getrefcount's argument), and its arrays free
            if sys.getrefcount(kept[self._turn]) == 2 and kept[self._turn].free():
                return kept[self._turn]
        made = self._make()
        made.settle()
        if len(kept) < RING:
            kept.append(made)
            self._turn = len(kept) - 1
        return made


class CarryStep:
    """The fused carry step of one team (see the module docstring).

    Args:
        chains: each arm's chain parameters (:func:`tandem.robots.chain.chain_parameters`).
        law: the law's 22 numbers ``[kp (6), kv (6), 1/k_s (6), kf, 1/k_s, 1/k_r, m̂]``.
        internal: ``F_i`` (6) [N, N m] (two arms; ignored for N > 2).
        grasp_offset_world, grasp_rotation_world: the leader's grasp in the object, world
            axes [m] and 3×3.
        path: the object's centre-of-mass path.
        approach: per arm, ``(start pose, grasp pose)`` (4×4 each): the positioning
            target's line and geodesic before the grasp; the hold's target is the grasp.
        damping: per arm, its joint damping ``d`` (n_k) [N m s/rad] for the feed-forward
            (None: none).
    """

    def __init__(
        self,
        chains: Sequence[FloatArray],
        law: FloatArray,
        internal: FloatArray,
        grasp_offset_world: FloatArray,
        grasp_rotation_world: FloatArray,
        path: MinJerkPath,
        approach: Sequence[tuple[FloatArray, FloatArray]],
        damping: Sequence[FloatArray] | None = None,
    ) -> None:
        segments = len(path.durations)
        fixed = np.zeros(_FIXED + 8 * segments + 3)
        fixed[0], fixed[1] = len(chains), segments
        fixed[_LAW] = law
        fixed[27:33] = internal
        self.plan_internal = np.array(internal, dtype=float)
        """The plan's ``F_i`` (6) [N, N m] (eq 31; :meth:`set_split` restores it)."""
        fixed[33:36] = grasp_offset_world
        fixed[36:45] = np.asarray(grasp_rotation_world, dtype=float).reshape(-1)
        start = float(path.start_time)
        for i, duration in enumerate(path.durations.tolist()):
            a = path.waypoints[i]
            row = fixed[_FIXED + 8 * i : _FIXED + 8 * (i + 1)]
            row[0], row[1], row[2:5], row[5:8] = start, duration, a, path.waypoints[i + 1] - a
            start += duration
        fixed[_FIXED + 8 * segments :] = path.waypoints[-1]
        targets = [_target(start, end) for start, end in approach]
        targets = [
            np.concatenate((a, _target(end, end)))
            for a, (_, end) in zip(targets, approach, strict=True)
        ]
        count = len(chains)
        tracking = np.zeros(19 + 12 * count)  # [ff, blend, t0, T, T_p, split], δ, k_d, Δ, F_p, set
        if damping is None:
            damping = [np.zeros(int(c[0])) for c in chains]
        self._params = np.concatenate([fixed, *targets, tracking, *chains, *damping])
        at = _FIXED + 8 * segments + 3 + 36 * count
        self._tracking = self._params[at : at + 19 + 12 * count]
        self.plan_wrenches = self._tracking[18 + 6 * count : 19 + 12 * count]
        """The plan's grasp wrenches F_p (N × 6, then 1 when set) [N, N m], a view of the
        parameters: the wrenches whose deflection of each wrist places the split's grasp
        points at the next carry step, which the carry step reads and then writes with
        its held wrenches (:class:`~tandem.control.carry_held.HeldPlan` sets them from the
        hold; unset, the readings place the grasp points)."""
        self.sizes = tuple(int(c[0]) for c in chains)
        self._out_size = sum(self.sizes) + 18 * count + 6 + 3 * count + count + _SCALARS
        self._position_size = sum(self.sizes) + 22 * count + 8
        self._steps = _Ring(lambda: StepResult(np.empty(self._out_size), self.sizes))
        self._positions = _Ring(lambda: PositionResult(np.empty(self._position_size), self.sizes))

    @classmethod
    def of_team(
        cls,
        chains: Sequence[Any],
        law: FloatArray,
        plan: Any,
        leader_grasp: tuple[FloatArray, FloatArray],
        poses: Sequence[tuple[FloatArray, FloatArray]],
        damping: Sequence[FloatArray],
        feedforward: bool,
        follower_damping: FloatArray,
    ) -> CarryStep | None:
        """The fused step of a team whose every arm has its chain terms (``chains``: each
        arm's :class:`~tandem.robots.chain.ChainTerms`, or None), with its feed-forward set;
        None when the kernels are not built or an arm has no chain terms. ``plan`` is the
        :class:`~tandem.control.carry_plan.CarryPlan`, ``leader_grasp`` the leader's grasp
        offset and rotation in world axes, the rest as for the constructor."""
        if not (cls.available() and all(c is not None for c in chains)):
            return None
        step = cls(
            [c.params for c in chains], law, plan.internal_wrench, leader_grasp[0],
            leader_grasp[1], plan.path, list(poses), list(damping),
        )  # fmt: skip
        step.set_feedforward(feedforward, follower_damping)
        return step

    @property
    def params(self) -> FloatArray:
        """The kernels' parameter array (the layout of ``_kernels_step.c``), which
        :meth:`set_load`, :meth:`set_feedforward` and :meth:`set_blend` update in place."""
        return self._params

    @classmethod
    def available(cls) -> bool:
        """Whether the C kernels are there."""
        return _carry_step is not None

    def set_load(self, mass: float, com_leader: FloatArray) -> None:
        """The estimated load: ``m̂`` [kg] and ``ĉ`` in the leader's grasp frame [m]."""
        self._params[_MASS] = mass
        self._params[_COM] = com_leader

    def set_feedforward(self, on: bool, damping: FloatArray | None = None) -> None:
        """Whether the torques get the tracking terms: the reference's feed-forward through
        each arm's model (:func:`tandem.control.carry.feedforward`) and the followers'
        damping ``k_d`` (6) [N s/m, N m s/rad] on their twist less the reference's."""
        self._tracking[0] = float(on)
        self._tracking[12:18] = 0.0 if damping is None else damping

    def set_split(self, internal: FloatArray | None) -> None:
        """The next carry steps' split: eq 31 at θ = ½ with ``internal`` as ``F_i`` (6)
        [N, N m] (a split decided outside, the friction grasps' constrained one:
        :mod:`tandem.control.carry_split`), or None: θ* of eq 37 with the plan's ``F_i``."""
        self._tracking[5] = 0.0 if internal is None else 1.0
        self._params[27:33] = self.plan_internal if internal is None else internal

    def set_blend(
        self,
        start: float,
        duration: float,
        offset: FloatArray | None,
        pose_time: float = 0.0,
        pose_offset: FloatArray | None = None,
    ) -> None:
        """The blends of the phase switch (``CarryController._start_blend``): ``F_d,k``
        gets ``(1 − s) Δ_k``, s the min-jerk phase of ``(t − start) / duration``, and the
        leader's target ``(1 − s_p) δ``, s_p that of ``(t − start) / pose_time``.
        ``offset`` Δ (N, 6) [N, N m] (None: no blend), ``pose_offset`` δ (6) [m, rad]."""
        track = self._tracking
        if offset is None:
            track[1:5] = track[6:12] = 0.0  # (track[5] is set_split's)
            track[18 : 18 + 6 * len(self.sizes)] = 0.0
            return
        track[1:5] = (1.0, start, duration, pose_time if pose_offset is not None else 0.0)
        track[6:12] = 0.0 if pose_offset is None else pose_offset
        track[18 : 18 + 6 * len(self.sizes)] = np.asarray(offset, dtype=float).reshape(-1)

    def __call__(
        self,
        t: float,
        qs: tuple[FloatArray, ...],
        qds: tuple[FloatArray, ...],
        readings: tuple[FloatArray, ...],
    ) -> StepResult | None:
        """The step at ``t`` [s] from the encoders and the wrist sensors, or None when the
        kernel leaves the case to the NumPy path."""
        result: StepResult = self._steps.next()
        if _carry_step(self._params, t, qs, qds, readings, result.flat) is None:  # type: ignore[misc]
            return None
        return result

    def command(
        self,
        t: float,
        phase: str,
        readings_to: LoadHold | None,
        approach_time: float,
        joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> CarryCommand | None:
        """The controller's command at ``t`` [s] in ``phase`` ("approach", "identify" or
        "carry"; the grasp's closing is the caller's), or None where the kernels leave
        the case to :class:`~tandem.control.carry.CarryController`'s NumPy path. During
        the identification's reading window, ``readings_to`` gets the step's readings
        summed at the leader's grasp."""
        qs = tuple([q for q, _ in joint_states])
        qds = tuple([qd for _, qd in joint_states])
        readings = tuple(readings)
        if phase == "carry":
            fused = self(t, qs, qds, readings)
            return None if fused is None else self.carry_command(fused)
        if phase == "approach":
            s, ds, _ = min_jerk(t / approach_time)
            result = self.position(False, s, ds / approach_time, qs, qds, readings)
        else:
            result = self.position(True, 0.0, 0.0, qs, qds, readings)
        if result is None:
            return None
        if readings_to is not None:
            readings_to.add(result.total, result.grasps[0])
        energy, position_error = result.scalars.tolist()
        return CarryCommand.positioning(
            list(result.torques), False, phase, energy, position_error, result.wrenches
        )

    @property
    def out_size(self) -> int:
        """The length of a carry step's output array (:class:`StepResult`'s layout)."""
        return self._out_size

    def carry_command(self, fused: StepResult) -> CarryCommand:
        """The carry's command from one fused step's outputs."""
        energy, energy_even, lyapunov, position_error, force_error = fused.scalars.tolist()
        return CarryCommand(
            list(fused.torques), False, "carry", float(fused.shares[0]), fused.desired,
            fused.load, energy, energy_even, lyapunov, position_error, force_error,
            fused.wrenches, fused.offsets, fused.shares, fused.held,
        )  # fmt: skip

    def position(
        self,
        hold: bool,
        s: float,
        rate: float,
        qs: tuple[FloatArray, ...],
        qds: tuple[FloatArray, ...],
        readings: tuple[FloatArray, ...],
    ) -> PositionResult | None:
        """The positioning step before the carry: every arm's PD to its approach target at
        phase ``s`` with rate ``ṡ`` [1/s] (``hold``: to its grasp, at rest), or None when
        the kernel leaves the case to the NumPy path."""
        result: PositionResult = self._positions.next()
        if _position_step(self._params, int(hold), s, rate, qs, qds, readings, result.flat) is None:  # type: ignore[misc]
            return None
        return result


class PositionResult(_Reusable):
    """One positioning step's outputs: views of the one array the kernel wrote."""

    __slots__ = ("_arrays", "_counts", "flat", "grasps", "scalars", "torques", "total", "wrenches")

    def __init__(self, flat: FloatArray, sizes: Sequence[int]) -> None:
        count = len(sizes)
        self.flat = flat
        self.torques, at = _torques(flat, sizes)
        self.wrenches = flat[at : at + 6 * count].reshape(count, 6)
        self.grasps = flat[at + 6 * count : at + 22 * count].reshape(count, 4, 4)
        at += 22 * count
        self.total = flat[at : at + 6]
        """The wrenches summed at the leader's grasp [N, N m]."""
        self.scalars = flat[at + 6 : at + 8]
        """``[Σ_k |B_k|², |e_1 position|]`` [N² m², m]."""
        self._hold(flat, *self.torques, self.wrenches, self.grasps, self.total, self.scalars)


def _torques(flat: FloatArray, sizes: Sequence[int]) -> tuple[list[FloatArray], int]:
    """Each arm's torques (views of the kernel's output) and where the next block starts."""
    torques, at = [], 0
    for n in sizes:
        torques.append(flat[at : at + n])
        at += n
    return torques, at


def _target(start: FloatArray, end: FloatArray) -> FloatArray:
    """The 18 numbers of a positioning target from ``start`` to ``end`` (4×4 poses):
    ``R_start``, ``p_start``, ``p_end − p_start``, ``log(R_end R_startᵀ)``."""
    out = np.empty(18)
    out[:9] = start[:3, :3].reshape(-1)
    out[9:12] = start[:3, 3]
    out[12:15] = end[:3, 3] - start[:3, 3]
    out[15:] = rotation_log(end[:3, :3] @ start[:3, :3].T)
    return out


def loop_entry(controller: Any) -> tuple[CarryStep, LoadHold] | None:
    """A :class:`~tandem.control.carry.CarryController`'s trusted entry for the MuJoCo
    loop's C path (:mod:`tandem.sim.mujoco.fastloop`): its fused step, whose parameters
    that path reads (the controller's own steps set them), and its identification's hold,
    which gets the readings of the steps that path ran. None when the controller's step
    has no fused path (the kernels off, an arm without its chain terms) or a stage that
    path lacks (a wrist filter, a torque offset). With friction grasps' split the fused
    step is its (:class:`~tandem.control.carry_split.ConstrainedStep` for a constrained
    split): that path also holds the grip and logs the split's steps."""
    fused = controller._fused
    if not controller.use_kernels or fused is None:
        return None
    if any(getattr(controller, s, None) is not None for s in ("wrist_filter", "torque_offset")):
        return None
    return fused, controller._id
