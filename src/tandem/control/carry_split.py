"""The carry's split with friction grasps: the grip, the friction margins it planned, and
the constrained distribution that keeps every grasp inside its friction cone (the pinch
grasps' model and their margin: :mod:`tandem.control.pinch`).

:class:`CarrySplit` serves the controller: the grip command, the margins of every step's
desired wrenches, and, with ``distribution = "constrained"``, the desired wrenches
themselves: the distribution that minimises the energy of eq 32–33 and the internal
wrench's, ``Σ|τ_k|² + w |y|²`` (``y`` below; without ``w`` the optimum rides the cones'
edge and jumps from one side of it to the other as the arms move), subject to
``W F = F̂_o`` (eq 28/29), the arms' torque limits, and every grasp's margin at least
``margin`` (the pinch's usages at ``1 − margin``, the friction norm replaced by the
inscribed polygon of ``facets`` sides, so the linearisation never allows more than the
model: :func:`~tandem.control.pinch.pinch_rows`). It is the QP of
:func:`tandem.load.build_distribution` in the coordinates ``y = F_1 − P_1``
(``P_k = ½ W_k⁻¹ F̂_o``) with the pinch's rows added (a push contact's
:class:`~tandem.load.limits.FrictionCone` bounds the normal force by the grasp's own
``f_n``; a pinch's comes from the grip), built without the library's checks for the 1 kHz
loop: in C where the kernels are built (``pinch_split``, which first tries the previous
step's active set and accepts it when its KKT point is feasible with multipliers of the
right signs: then it is the optimum), else in NumPy, and solved by DAQP otherwise.
:meth:`CarrySplit.problem` gives the same QP as a
:class:`~tandem.load.problem.DistributionProblem` (the tests hold the two to each other).
Where the QP has no solution the step keeps the paper's split (eq 31).

In the loop the split feeds the fused C carry step (:class:`ConstrainedStep`): eq 31 at
θ = ½ with ``F_i = y``, which is ``F*`` itself, so the laws, energies and V are the fused
step's (and the NumPy path's, :meth:`CarrySplit.cones`, takes the same split).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import daqp
import numpy as np

from tandem._checks import FloatArray
from tandem._native import kernel
from tandem.control.carry_step import StepResult
from tandem.control.pinch import (
    KernelArrays,
    PinchGrasps,
    QPBuffers,
    contact_bases,
    cross3,
    friction_margins,
    margins,
    pinch_rows,
)
from tandem.errors import InputError
from tandem.load.limits import NO_BOUND

__all__ = [
    "DISTRIBUTIONS",
    "CarrySplit",
    "ConstrainedStep",
    "PinchGrasps",
    "contact_bases",
    "friction_margins",
    "pinch_rows",
]

DISTRIBUTIONS = ("paper", "constrained")
"""``[load] distribution``: eq 31/37's split with the fixed F_i, or the constrained one."""
_daqp_solve = daqp.solve
_pinch_split = kernel("pinch_split")
_pinch_step = kernel("pinch_step")
_pinch_carry = kernel("pinch_carry")


class CarrySplit:
    """The controller's friction-grasp part (see the module docstring).

    Args:
        grasps: the pinch grasps.
        distribution: ``"paper"`` (eq 31/37, the margins only logged) or
            ``"constrained"``.
        torque_limits: per arm ``|τ_k| ≤ limit`` (n_k,) [N m] (the constrained split's).
    """

    def __init__(
        self, grasps: PinchGrasps, distribution: str, torque_limits: Sequence[FloatArray]
    ) -> None:
        if distribution not in DISTRIBUTIONS:
            raise InputError(f'distribution must be "paper" or "constrained", got {distribution!r}')
        self.grasps = grasps
        self.constrained = distribution == "constrained"
        self.distribution = distribution
        limits = np.concatenate([np.asarray(t, dtype=float) for t in torque_limits])
        self._limits = np.minimum(limits, NO_BOUND)  # an unlimited joint: DAQP's "no bound"
        rows = [pinch_rows(grasps, k) for k in range(grasps.normals.shape[0])]
        self._rows = rows
        self._lower_rows = np.concatenate([r[1] for r in rows])
        self._upper_rows = np.concatenate([r[2] for r in rows])
        self._weight = grasps.internal_weight * np.eye(6)  # w |y|² on the internal wrench
        self._buffers = QPBuffers(rows[0][0], rows[1][0].shape[0], [len(t) for t in torque_limits])
        self._kernel = (
            KernelArrays(rows, self._lower_rows, self._upper_rows, self._limits.size)
            if _pinch_split is not None and len(rows) == 2
            else None
        )  # the C build and warm start (None: the NumPy build)
        self._desired: list[FloatArray] = []  # every control step's desired wrenches
        self.grips: list[FloatArray] = []
        """The grip commanded at every control step (per arm) [N]."""
        self.solved: list[bool] = []
        """Per step: whether the constrained QP gave the step's desired wrenches."""
        self._nan6 = np.full((grasps.normals.shape[0], 6), np.nan)
        self._solved = False
        self.internal = np.zeros(6)
        """The last solved split's ``y = F*_1 − ½ W_1⁻¹ F̂_o`` [N, N m]: eq 31's ``F_i`` at
        θ = ½."""
        self._bases = contact_bases(grasps.normals)
        count = grasps.normals.shape[0]
        self._grips = (np.full(count, -grasps.open_force), np.full(count, grasps.grip))
        for grip in self._grips:
            grip.flags.writeable = False

    def grip_command(self, closed: bool) -> FloatArray:
        """Each gripper's grip [N]: ``G`` once the grasp closed, else the opening force
        (read-only: the same array every step)."""
        return self._grips[1] if closed else self._grips[0]

    def annotate(self, command: Any, closed: bool) -> Any:
        """A control step's command (a :class:`~tandem.control.carry_plan.CarryCommand`)
        with its grip, the step logged (:meth:`record`)."""
        command.grip = self.grip_command(closed)
        carrying = command.phase == "carry"
        self.record(command.desired_wrenches if carrying else None, command.grip)
        return command

    def cones(
        self, dyns: Sequence[Any], load: FloatArray, offsets: FloatArray, blend: FloatArray | None
    ) -> tuple[FloatArray, float, FloatArray, float] | None:
        """The NumPy path's constrained split (:meth:`distribute`) from the arms' terms
        ``dyns`` (their ``bias`` and ``jacobian``): the desired wrenches, their energy, the
        wrenches held (with the phase switch's ``blend``, None: none) and θ = ½ (eq 31's
        form kept at θ = ½, as the fused step takes it: :meth:`fused`); None where the QP
        has no solution or the split is the paper's (which then stays)."""
        if not self.constrained:
            return None
        found = self.distribute(
            (dyns[0].bias, dyns[1].bias), (dyns[0].jacobian, dyns[1].jacobian), load, offsets
        )
        if found is None:
            return None
        desired, energy = found
        return desired, energy, desired if blend is None else desired + blend, 0.5

    def fused(self, step: Any, controller: Any) -> Any:
        """The controller's fused C step (a :class:`~tandem.control.carry_step.CarryStep`)
        with this split: :class:`ConstrainedStep` for a constrained split, else ``step``."""
        return ConstrainedStep(step, self, controller) if self.constrained else step

    def record(self, desired: FloatArray | None, grip: FloatArray) -> None:
        """Log one control step: its desired wrenches (None: not carrying), the grip and
        whether the constrained QP gave them."""
        solved, self._solved = self._solved, False
        self._desired.append(self._nan6 if desired is None else desired.copy())
        self.grips.append(grip)
        self.solved.append(solved)

    def record_rows(self, desired: FloatArray, carrying: np.ndarray, closed: bool) -> None:
        """Log control steps that the MuJoCo loop's C path ran, in order: each row's
        desired wrenches ``desired`` (R, N, 6), whether it carried ``carrying`` (R,; a C
        carry step of a constrained split is its QP's optimum), the grip of ``closed``."""
        grip = self.grip_command(closed)
        for row, carry in zip(desired, carrying.tolist(), strict=True):
            self._desired.append(row.copy() if carry else self._nan6)
        self.grips.extend([grip] * len(carrying))
        self.solved.extend(bool(c) and self.constrained for c in carrying.tolist())
        if self.constrained and carrying.any() and self._kernel is not None:
            self.internal = self._kernel.out[13:19]  # the last step's y, as _finish keeps it

    @property
    def margins(self) -> FloatArray:
        """``(T, N)`` the friction margin of every logged step's desired wrenches
        (:func:`friction_margins` with the grip of the grasps; NaN before the carry)."""
        g = self.grasps
        if not self._desired:
            return np.zeros((0, g.normals.shape[0]))
        desired = np.stack(self._desired)
        return margins(desired, self._bases, g.friction, g.grip, g.pad_size)

    def _matrices(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
               FloatArray, FloatArray]:  # fmt: skip
        """The QP in ``y = F_1 − P_1``: ``H, g, A, lower, upper``, ``τ = c − G y``, and the
        particular ``P`` (2, 6) with ``F_2 = P_2 − M y``; see the module docstring."""
        b = self._buffers
        r1, r2, f_o, m_o = offsets[0], offsets[1], load[:3], load[3:]
        particular = b.particular  # P_1 = ½ W_1⁻¹ F_o; then F_2 = W_2⁻¹ (F_o − W_1 F_1)
        particular[:, :3] = 0.5 * f_o
        particular[0, 3:] = 0.5 * (m_o - cross3(r1, f_o))
        particular[1, 3:] = 0.5 * (m_o - cross3(r2, f_o))
        d = (r1 - r2).tolist()
        shift = b.shift  # M = W_2⁻¹ W_1: its lower-left block [d]×
        shift[3, 1], shift[3, 2], shift[4, 0] = -d[2], d[1], d[2]
        shift[4, 2], shift[5, 0], shift[5, 1] = -d[0], -d[1], d[0]
        j1, j2 = jacobians
        n1, g_map, constraints = b.n1, b.g_map, b.constraints
        g_map[:n1] = j1.T
        np.matmul(j2.T, shift, out=g_map[n1:])
        np.negative(g_map[n1:], out=g_map[n1:])
        c = b.c
        np.subtract(biases[0], particular[0] @ j1, out=c[:n1])
        np.subtract(biases[1], particular[1] @ j2, out=c[n1:])
        constraints[: c.size] = g_map
        np.matmul(self._rows[1][0], shift, out=b.rows2)
        np.negative(b.rows2, out=constraints[b.at2 :])
        lower, upper = b.lower, b.upper
        np.subtract(c, self._limits, out=lower[: c.size])
        np.add(c, self._limits, out=upper[: c.size])
        np.matmul(b.rows1, particular[0], out=b.moved[: b.rows1.shape[0]])
        np.matmul(self._rows[1][0], particular[1], out=b.moved[b.rows1.shape[0] :])
        np.subtract(self._lower_rows, b.moved, out=lower[c.size :])  # −1e30 rows stay −1e30
        np.subtract(self._upper_rows, b.moved, out=upper[c.size :])
        hessian = g_map.T @ g_map + self._weight
        gradient = -(c @ g_map)
        return hessian, gradient, constraints, lower, upper, c, g_map, particular

    def distribute(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> tuple[FloatArray, float] | None:  # fmt: skip
        """The constrained desired wrenches ``(2, 6)`` [N, N m] and their energy
        ``Σ|τ_k|²`` [N² m²], or None where the QP has no solution.

        With the C kernels the QP is built in C, which first tries the previous step's
        active set (its KKT system: accepted when every row holds and every multiplier has
        its sign, which makes it the optimum of this strictly convex QP); else DAQP solves
        it and its active set is kept for the next step."""
        k = self._kernel
        done = None
        if k is not None and _pinch_split is not None:
            done = _pinch_split(
                (biases[0], biases[1]), (jacobians[0], jacobians[1]), load, offsets, k.rows,
                k.bounds, self._limits, k.active, *k.qp, k.out, self.grasps.internal_weight,
            )  # fmt: skip
        if done is None:
            return self._solve(self._matrices(biases, jacobians, load, offsets), offsets)
        return self._finish(bool(done), offsets)

    def _finish(self, done: bool, offsets: FloatArray) -> tuple[FloatArray, float] | None:
        """The kernel's answer: its optimum when the active set held (``done``), else its
        QP solved by DAQP."""
        k = self._kernel
        assert k is not None
        if done:
            self._solved = True
            self.internal = k.out[13:19]
            return k.out[:12].reshape(2, 6).copy(), float(k.out[12])
        a, lo, up, c, g_map, particular, hessian, gradient = k.qp
        return self._solve((hessian, gradient, a, lo, up, c, g_map, particular), offsets)

    def _solve(
        self, qp: tuple[FloatArray, ...], offsets: FloatArray
    ) -> tuple[FloatArray, float] | None:
        """The QP ``(H, g, A, lower, upper, c, G, P)`` solved by DAQP (its active set kept
        for the kernel's next warm start)."""
        hessian, gradient, constraints, lower, upper, c, g_map, particular = qp
        y, _, exitflag, info = _daqp_solve(hessian, gradient, constraints, upper, lower, eps_prox=0)
        if exitflag <= 0 or not np.isfinite(y).all():
            return None
        k = self._kernel
        if k is not None and constraints.shape[0] == k.active.size:  # the next warm start
            values = constraints @ y
            at_upper = np.abs(values - upper) <= np.abs(values - lower)
            k.active[:] = np.where(info["lam"] != 0.0, np.where(at_upper, 1.0, -1.0), 0.0)
        self._solved = True
        self.internal = y
        desired = particular.copy()
        desired[0] += y
        desired[1, :3] -= y[:3]
        desired[1, 3:] -= y[3:] + cross3(offsets[0] - offsets[1], y[:3])
        tau = c - g_map @ y
        return desired, float(tau @ tau)

    def problem(
        self, biases: Sequence[FloatArray], jacobians: Sequence[FloatArray], load: FloatArray,
        offsets: FloatArray,
    ) -> object:  # fmt: skip
        """The same QP as a :class:`~tandem.load.problem.DistributionProblem` (its
        ``y`` is this split's ``F_1 − P_1``), for :func:`tandem.load.solve_distribution`."""
        from tandem.load.problem import DistributionProblem

        hessian, gradient, constraints, lower, upper, c, g_map, particular = (
            a.copy() for a in self._matrices(biases, jacobians, load, offsets)
        )  # the step's arrays are reused: the problem keeps its own
        d = offsets[0] - offsets[1]
        basis = np.zeros((12, 6))  # F = P + Z y: F_1 = P_1 + y, F_2 = P_2 − M y
        basis[:6] = np.eye(6)
        basis[6:9, :3] = -np.eye(3)
        basis[9:, :3] = -np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        basis[9:, 3:] = -np.eye(3)
        sizes = tuple(j.shape[1] for j in jacobians)
        rows = constraints.shape[0] - c.size
        return DistributionProblem(  # its "wrench" is the particular P itself (W⁺ = I)
            hessian=hessian, gradient=gradient, constraints=constraints, lower=lower,
            upper=upper, wrench=particular.reshape(-1).copy(), pseudo_inverse=np.eye(12),
            basis=basis, energy_offset=float(c @ c), torques_at_zero=c, torque_map=g_map,
            sizes=sizes,
            segments=(("torque", 0, sizes[0]), ("torque", 1, sizes[1]), ("friction", 0, rows)),
        )  # fmt: skip


class ConstrainedStep:
    """The fused C carry step with the constrained split: each carry step solves the QP
    (:meth:`CarrySplit.distribute`) on the arms' terms and the load at that step, then
    the kernel takes eq 31 at θ = ½ with ``F_i = F*_1 − ½ W_1⁻¹ F̂_o``, which is the
    split ``F*`` itself (:meth:`~tandem.control.carry_step.CarryStep.set_split`); where
    the QP has no solution, θ* of eq 37 with the plan's ``F_i``. Everything else is the
    wrapped step's.

    Args:
        step: the controller's :class:`~tandem.control.carry_step.CarryStep`.
        split: the constrained split.
        controller: the :class:`~tandem.control.carry.CarryController` (its arms' terms,
            load estimate, path and sensor parameters).
    """

    def __init__(self, step: Any, split: CarrySplit, controller: Any) -> None:
        self._step, self._split, self._controller = step, split, controller
        self._prepare = kernel("team_prepare")
        self._wrenches, self._load, self._offsets = np.empty((2, 6)), np.empty(6), np.empty((2, 3))
        self._params = np.empty(6)  # team_prepare's [m̂, a_ref (3), 1/k_s, 1/k_r]
        self._carry_out: FloatArray | None = None  # pinch_carry's carry step
        self._tail: tuple[Any, ...] = ()  # pinch_carry's arguments after the state's

    def __getattr__(self, name: str) -> Any:
        return getattr(self._step, name)

    def loop_pinch(self) -> tuple[Any, ...] | None:
        """The arrays the MuJoCo loop's C path takes this split's carry step with (the
        C kernel ``pinch_carry_core`` on the same arrays as :meth:`command`'s one call:
        the load, the grasp points, the QP's and the warm start's, the internal wrench's
        weight), or None where the split has no C build."""
        k = self._split._kernel
        if _pinch_carry is None or k is None:
            return None
        return (
            self._load, self._offsets, k.rows, k.bounds, self._split._limits, k.active, *k.qp,
            k.out, float(self._split.grasps.internal_weight),
        )  # fmt: skip

    def command(
        self, t: float, phase: str, readings_to: Any, approach_time: float,
        joint_states: Sequence[tuple[FloatArray, FloatArray]], readings: Sequence[FloatArray],
    ) -> Any:  # fmt: skip
        """:meth:`~tandem.control.carry_step.CarryStep.command` with the constrained split
        in the carry (None: the NumPy path decides the step)."""
        if phase != "carry":
            return self._step.command(t, phase, readings_to, approach_time, joint_states, readings)
        command = self._in_one_call(t, joint_states, readings)
        if command is not None:
            return command
        internal = self._in_c(t, joint_states, readings)
        if internal is None:
            internal = self._internal(t, joint_states, readings)
        if internal is None:
            return None
        self._step.set_split(internal if internal.size else None)
        command = self._step.command(t, phase, readings_to, approach_time, joint_states, readings)
        self._step.set_split(None)  # the parameters as planned again (pinch_carry reads F_i)
        k = self._split._kernel
        if command is not None and k is not None:
            # E(½) of eqs 32–33 with the plan's F_i, as the NumPy path logs it (the kernel's
            # is the split's own at θ = ½): τ = c − G F_i in the QP's coordinates
            tau = k.qp[3] - k.qp[4] @ self._step.plan_internal
            command.energy_even = float(tau @ tau)
        return command

    def _in_one_call(
        self, t: float, joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> Any:  # fmt: skip
        """The whole carry step in one C call (``pinch_carry``: the QP's warm start, then
        the fused step at its split), or None where that does not apply (a layout, or an
        active set that did not hold: then :meth:`_in_c` solves the QP the call built)."""
        split, step = self._split, self._step
        k = split._kernel
        if _pinch_carry is None or k is None or len(joint_states) != 2:
            return None
        out = self._carry_out
        if out is None or out.size != step.out_size:
            out = self._carry_out = np.empty(step.out_size)
            self._tail = (
                k.rows, k.bounds, split._limits, k.active, *k.qp, k.out,
                split.grasps.internal_weight, out,
            )  # fmt: skip
        done = _pinch_carry(
            step.params, t, (joint_states[0][0], joint_states[1][0]),
            (joint_states[0][1], joint_states[1][1]), tuple(readings), self._load, self._offsets,
            *self._tail,
        )  # fmt: skip
        if not done:
            return None
        split._finish(True, self._offsets)
        return step.carry_command(StepResult(out, step.sizes))

    def _in_c(
        self, t: float, joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> FloatArray | None:  # fmt: skip
        """:meth:`_internal` with the terms, the load and the QP's build in C (the kernel
        ``pinch_step`` at the fused step's parameters), or None where it does not apply."""
        split = self._split
        k = split._kernel
        if _pinch_step is None or k is None or len(joint_states) != 2:
            return None
        done = _pinch_step(
            self._step.params, t, (joint_states[0][0], joint_states[1][0]),
            (joint_states[0][1], joint_states[1][1]), tuple(readings), self._load, self._offsets,
            k.rows, k.bounds, split._limits, k.active, *k.qp, k.out, split.grasps.internal_weight,
        )  # fmt: skip
        if done is None:
            return None
        found = split._finish(bool(done), self._offsets)
        return np.zeros(0) if found is None else split.internal

    def _internal(
        self, t: float, joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> FloatArray | None:  # fmt: skip
        """``F_i`` of the step's constrained split, an empty array where its QP has no
        solution, or None where the kernels cannot compute the step's terms."""
        c = self._controller
        if self._prepare is None or len(joint_states) != 2:
            return None
        terms = []  # each arm's (D, C q̇ + G, G, J, pose): its chain kernel's, else its model's
        for k, (q, qd) in enumerate(joint_states):
            chain = c._chains[k]
            found = None if chain is None else chain(q, qd)
            terms.append(c._terms(k, q, qd) if found is None else found)
        params = self._params
        params[:] = c._prepare_params
        params[1:4] = c.plan.path.at(t)[2]  # the reference acceleration: F̂_o = m̂ (g − a)
        load, offsets = self._load, self._offsets
        done = self._prepare(
            (terms[0][4], terms[1][4]), tuple(readings), c._id.com_leader, params,
            self._wrenches, load, offsets,
        )  # fmt: skip
        if done is None:
            return None
        split = self._split
        found = split.distribute(
            (terms[0][1], terms[1][1]), (terms[0][3], terms[1][3]), load, offsets
        )
        return np.zeros(0) if found is None else split.internal  # F*_1 − ½ W_1⁻¹ F̂_o
