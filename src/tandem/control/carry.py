"""Two arms carry one object: eqs 3 and 4 in 6-D, fed by the optimal load split (eq 31, 37).

The controller sees what a real cell gives it: each arm's joint state and its wrist
sensor's reading. Its own model of each arm (an :class:`~tandem.robots.ArmModel`) gives
``D``, ``C q̇ + G``, the 6×n world-aligned Jacobian and the end-effector pose.

Conventions (tandem's): ``F_k`` is the wrench the object exerts on end-effector k,
world-aligned at its origin; the sensor reports what the flange applies to the gripper,
in the sensor frame, so ``F_k = −blockdiag(R_k, R_k) · reading``. The laws, with the
desired wrenches ``F_d,k`` of the split as named feed-forwards::

    leader   (eq 3):  τ1 = J1ᵀ [K_p e1 − K_v (ẋ1 − ẋ1d) − F_d,1] + G1,
                      e1 = [x1d − x1; log(R1d R1ᵀ)]
    follower (eq 4):  τ2 = J2ᵀ [k_f (F_2 − F_d,2) − F_d,2] + G2

(the paper's ``k_f (F_d − F_c) + F_d`` with its tension ``F_c = −F_2`` and ``F_d = −F_d,2``).
The closed follower loop is ``D2 ẍ2 + … = (1 + k_f)(F_2 − F_d,2)``: it holds the wrench
the split asks of it. The split is eq 31 with eq 37's θ* at every step::

    F̂_o = m̂ (g − a_ref) (force, at the estimated centre of mass), F_d,1 = θ* W_1⁻¹ F̂_o + F_i,
    F_d,2 = (1 − θ*) W_2⁻¹ F̂_o − W_2⁻¹ W_1 F_i

With ``CarryGains.feedforward`` (the default) the laws get what the motion needs on top of
eqs 3 and 4, each term named, so that the paper's structure stays visible (False: eqs 3
and 4 exactly):

* the reference's acceleration through each arm's task-space model (eq 2, in Khatib's
  dynamically consistent form for a redundant arm): ``τ_k += J_kᵀ Λ_k a_ref + C_k q̇_k``
  (:func:`feedforward`), so that the closed follower loop reads
  ``Λ2 (ẍ2 − a_ref) + … = (1 + k_f)(F_2 − F_d,2)``: the follower's own inertia no longer
  shows as a force error;
* a smooth blend of ``F_d`` at the switch from the identification hold to the split: at
  the carry's first step t0 the arms hold what they read, ``F_h``, and the split asks
  ``F_s(t0)``; their gap ``Δ = F_h − F_s(t0)`` (mostly internal, in null(W): the rest is
  the estimate's error against the load the sensors carried at rest) is faded out,
  ``F_d = F_s(t) + (1 − s(τ)) Δ`` with the minimum-jerk phase s of ``τ = (t − t0)/T``,
  and T as short as the blend rates allow; the leader's target likewise starts at its
  end-effector's pose and joins the path's target in ``blend_pose_time``;
* each follower's damping on its end-effector twist less the reference's,
  ``−J_kᵀ k_d (ẋ_k − ẋ_ref,k)`` (the paper engine's follower damping, on the tracking
  error): it damps the object's swing on the leader's compliant wrist, which the pure
  force loop of eq 4 leaves undamped.

F̂_o = m̂ (g − a_ref) is the object's inertial wrench on the path; the path does not
rotate the object (ω = ω̇ = 0), so its rotational part ``I ω̇ + ω × I ω`` is zero.

The run has three phases: *approach* (both arms position-controlled into the grasp
poses, no load), *identify* (the grippers close, both arms hold still, and the load's
mass, and its centre of mass where the readings allow, is estimated with
:func:`tandem.load.identify_load`), *carry* (the leader tracks the object's
minimum-jerk path through its grasp, the follower holds its share).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tandem._checks import FloatArray
from tandem._native import kernel
from tandem.control.carry_checks import check_controller, check_step, fused_command, step_time
from tandem.control.carry_plan import CarryCommand, CarryGains, CarryPlan
from tandem.control.carry_step import CarryStep
from tandem.control.identification import GRAVITY_WORLD, LoadHold
from tandem.control.path import (
    interpolate_pose,
    min_jerk,
    rotation_exp,
    rotation_log,
)
from tandem.control.wrist import sensor_grasp, shift_wrench
from tandem.load.pair import pair_basis, pair_energy
from tandem.load.shares import optimal_shares
from tandem.load.theta import optimal_theta
from tandem.robots.terms import ControlTerms

__all__ = ["CarryCommand", "CarryController", "CarryGains", "CarryPlan", "feedforward"]

FEEDFORWARD_DAMPING = 1e-9
"""λ² of the feed-forward's Λ, relative to the mean eigenvalue of J D⁻¹ Jᵀ (a guard
against a singular J; the same number as in the C kernel)."""


def feedforward(
    terms: ControlTerms,
    acceleration: FloatArray,
    damping: FloatArray,
    qd: FloatArray,
    jacobian_dot_qd: FloatArray | None = None,
) -> FloatArray:
    """The torques [N m] that move an arm's end-effector along a reference: eq 2's
    task-space model ``Λ ẍ + μ`` mapped through Jᵀ, with ``ẍ`` the reference's
    acceleration, and the model's joint damping.

    ``τ_ff = Jᵀ Λ (ẍ_ref − J̇ q̇ + J D⁻¹ (d ⊙ q̇)) + C q̇``, ``Λ = (J D⁻¹ Jᵀ + λ² I)⁻¹``
    (for a redundant arm the dynamically consistent inverse's Λ,
    :mod:`tandem.robots.opspace`), with ``λ² = FEEDFORWARD_DAMPING · tr(J D⁻¹ Jᵀ)/6``:
    with it alone the end-effector accelerates at ``J q̈ + J̇ q̇ = ẍ_ref``. The joint
    damping is made up for in the task space only: a redundant arm's self-motion keeps
    the plant's damping (cancelling it there would leave the null space undamped).

    Args:
        terms: the arm's ``D``, ``C q̇ + G``, ``G`` and J (6×n, world-aligned).
        acceleration: the end-effector's reference acceleration ``[a; α]`` [m/s², rad/s²]
            (6), world-aligned at its origin.
        damping: the arm's viscous joint damping ``d`` (n) [N m s/rad].
        qd: the joint velocities (n) [rad/s].
        jacobian_dot_qd: ``J̇ q̇`` (6) [m/s², rad/s²] (None: left out).
    """
    jac = terms.jacobian
    tau = terms.bias - terms.gravity
    try:
        x = np.linalg.solve(terms.mass, jac.T)  # D⁻¹ Jᵀ
        inverse = jac @ x
        inverse[np.diag_indices(6)] += FEEDFORWARD_DAMPING * float(np.trace(inverse)) / 6.0
        wanted = acceleration + x.T @ (damping * qd)  # J D⁻¹ (d ⊙ q̇)
        if jacobian_dot_qd is not None:
            wanted = wanted - jacobian_dot_qd
        y = np.linalg.solve(inverse, wanted)
    except np.linalg.LinAlgError:
        return tau
    return tau + jac.T @ y


_pose_pd = kernel("pose_pd")
_team_prepare = kernel("team_prepare")


class CarryController:
    """The two-arm carry controller (see the module docstring).

    Args:
        arms: the controller's models of the leader (0) and the follower (1).
        plan: the task.
        gains: the gains.
        start_poses: each arm's end-effector pose (4×4) at t = 0 (from its encoders).
    """

    def __init__(
        self,
        arms: Sequence[object],
        plan: CarryPlan,
        gains: CarryGains,
        start_poses: Sequence[FloatArray],
    ) -> None:
        check_controller(arms, plan, gains, start_poses)  # checked here, trusted in step
        self.arms = tuple(arms)
        self.plan = plan
        self.gains = gains
        self.start_poses = tuple(np.array(p, dtype=float) for p in start_poses)
        self.count = len(arms)
        self.grasp_start = tuple(plan.grasp_pose(k, plan.object_start) for k in range(self.count))
        self._kp = np.r_[np.full(3, gains.kp), np.full(3, gains.kp_rot)]
        self._kv = np.r_[np.full(3, gains.kv), np.full(3, gains.kv_rot)]
        self._ks_inv = np.r_[
            np.full(3, 1.0 / gains.stiffness), np.full(3, 1.0 / gains.torsional_stiffness)
        ]
        self._closed = False
        leader_in_object = np.eye(4)  # the leader's grasp frame in the object frame
        leader_in_object[:3, :3] = plan.grasp_rotations[0]
        leader_in_object[:3, 3] = plan.grasp_offsets[0]
        self._id = LoadHold(leader_in_object)
        self._zero6 = np.zeros(6)
        self._kr_inv = 1.0 / gains.torsional_stiffness
        self._ks_lin_inv = 1.0 / gains.stiffness
        # the path does not rotate the object: the leader's grasp, in world axes
        start_rotation = plan.object_start[:3, :3]
        self._grasp_offset_world = start_rotation @ plan.grasp_offsets[0]
        self._grasp_rotation_world = start_rotation @ plan.grasp_rotations[0]
        self.use_kernels = _team_prepare is not None
        """Take the C kernels for the carry phase (False: the NumPy path, same results)."""
        self._prepare_params = np.zeros(6)  # [m̂, a_ref (3), 1/k_s, 1/k_r]
        self._prepare_params[4:] = (self._ks_lin_inv, self._kr_inv)
        self._law_params = np.concatenate(
            (self._kp, self._kv, self._ks_inv, [gains.kf, 1.0 / gains.stiffness, self._kr_inv, 0.0])
        )
        self._pd_gains = np.concatenate((self._kp, self._kv))
        self._approach_rotations = [
            rotation_log(self.grasp_start[k][:3, :3] @ self.start_poses[k][:3, :3].T)
            for k in range(self.count)
        ]
        self._damping = [
            np.array(arm.damping, dtype=float) if hasattr(arm, "damping") else np.zeros(int(arm.nv))  # type: ignore[attr-defined]
            for arm in arms
        ]  # each model's viscous joint damping [N m s/rad] (the feed-forward's)
        self._chains = tuple(
            getattr(arm, "chain_terms", lambda: None)() for arm in arms
        )  # the one-pass C kernels of each arm's terms (None: Pinocchio's calls)
        self._fused = (
            CarryStep(
                [c.params for c in self._chains],  # type: ignore[union-attr]
                self._law_params,
                plan.internal_wrench,
                self._grasp_offset_world,
                self._grasp_rotation_world,
                plan.path,
                list(zip(self.start_poses, self.grasp_start, strict=True)),
                self._damping,
            )
            if CarryStep.available() and all(c is not None for c in self._chains)
            else None
        )
        """The carry phase in one C call (None: the step's own path)."""
        self._follower_damping = np.r_[
            np.full(3, gains.follower_damping), np.full(3, gains.follower_damping_rot)
        ]
        if self._fused is not None:
            self._fused.set_feedforward(gains.feedforward, self._follower_damping)
        self._qs: list[FloatArray] = []  # the step's joint angles (the NumPy path's J̇ q̇)
        self._blend: tuple[float, float, FloatArray, float, FloatArray] | None = None
        """The phase switch's blends ``(t0 [s], T [s], Δ (N, 6), T_p [s], δ (6))``, once
        the carry started."""

    # --- estimates ---------------------------------------------------------------------

    @property
    def mass_estimate(self) -> float:
        """m̂ [kg] (0 until the identification ends)."""
        return self._id.mass

    @property
    def com_estimate(self) -> FloatArray:
        """ĉ, the centre of mass in the object frame [m] (0 where not identifiable)."""
        return self._id.com_object

    def assume_load(self, mass: float, com_leader: FloatArray) -> None:
        """Skip the identification: take m̂ [kg] and ĉ (leader grasp frame [m]) as known."""
        self._id.assume(mass, com_leader)
        self._use_estimate()

    def _use_estimate(self) -> None:
        self._prepare_params[0] = self._law_params[21] = self._id.mass
        if self._fused is not None:
            self._fused.set_load(self._id.mass, self._id.com_leader)

    # --- the laws ------------------------------------------------------------------------

    def _pd(
        self, dyn: object, qd: FloatArray, target: FloatArray, target_twist: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The PD wrench ``K_p e − K_v (ẋ − ẋ_d)`` and the 6-D pose error e."""
        pose = dyn.ee_pose  # type: ignore[attr-defined]
        error = np.empty(6)
        error[:3] = target[:3, 3] - pose[:3, 3]
        error[3:] = rotation_log(target[:3, :3] @ pose[:3, :3].T)
        twist = dyn.jacobian @ qd  # type: ignore[attr-defined]
        return self._kp * error - self._kv * (twist - target_twist), error

    def step(
        self,
        t: float,
        joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> CarryCommand:
        """The torques for the next control period, from encoders and wrist sensors."""
        t = t if isinstance(t, float) and math.isfinite(t) else step_time(t)
        plan = self.plan
        if t >= plan.carry_time and not self._id.done:
            self._id.finish()  # the carry starts: the load's estimate from the readings
            self._use_estimate()
        if t < plan.close_time:
            phase = "approach"
        else:
            phase = "identify" if t < plan.carry_time else "carry"
        close = phase == "identify" and not self._closed
        self._closed = self._closed or close
        reading_window = plan.close_time + 0.5 * plan.identify_time <= t < plan.carry_time
        if phase == "carry" and self._blend is None and self.gains.feedforward:
            first = self._command(t, phase, close, False, joint_states, readings)
            self._start_blend(t, first, joint_states)
        return self._command(t, phase, close, reading_window, joint_states, readings)

    def _start_blend(
        self, t: float, first: CarryCommand, joint_states: Sequence[tuple[FloatArray, FloatArray]]
    ) -> None:
        """The blend from what the arms held to the split (see the module docstring), from
        the carry's first command without it: Δ, and T from the blend rates."""
        count = self.count
        delta = first.wrenches - first.desired_wrenches  # the first command has no blend
        forces = np.linalg.norm(delta[:, :3], axis=1) / self.gains.blend_force_rate
        moments = np.linalg.norm(delta[:, 3:], axis=1) / self.gains.blend_moment_rate
        duration = 1.875 * float(max(forces.max(), moments.max()))  # max ds/dτ = 15/8
        if not (np.isfinite(delta).all() and math.isfinite(duration)):
            delta, duration = np.zeros((count, 6)), 0.0
        # the leader's target starts where its end-effector is (its pose error is zero at
        # t0) and joins the path's target in T_p: δ = its pose less the path's target
        held = first.desired_wrenches[0] + delta[0]
        pose = self.arms[0].ee_pose(joint_states[0][0])  # type: ignore[attr-defined]
        position, _, _ = self.plan.path.at(t)
        offset = np.empty(6)
        target = position + self._grasp_offset_world - held[:3] * self._ks_lin_inv
        offset[:3] = pose[:3, 3] - target
        offset[3:] = rotation_log(
            rotation_exp(held[3:] * self._kr_inv) @ pose[:3, :3] @ self._grasp_rotation_world.T
        )
        pose_time = self.gains.blend_pose_time
        if not np.isfinite(offset).all():
            offset[:] = 0.0
        self._blend = (t, duration, delta, pose_time, offset)
        if self._fused is not None:
            self._fused.set_blend(t, duration, delta, pose_time, offset)

    def _blend_offset(self, t: float) -> FloatArray | None:
        """``(1 − s) Δ`` (N, 6) at ``t`` [s], or None without a blend."""
        if self._blend is None:
            return None
        start, duration, delta = self._blend[:3]
        s = min_jerk((t - start) / duration)[0] if duration > 0.0 else 1.0
        return (1.0 - s) * delta

    def _blend_rate(self, t: float) -> FloatArray:
        """``d/dt (1 − s) Δ`` (N, 6) at ``t`` [s] (zero without a blend): how fast the blend
        moves F_d, and so each sensor's deflection ``k_s⁻¹ f``, ``k_r⁻¹ n``."""
        if self._blend is None or not self._blend[1] > 0.0:
            return np.zeros((self.count, 6))
        start, duration, delta = self._blend[:3]
        return -(min_jerk((t - start) / duration)[1] / duration) * delta

    def _deflection_rate(self, rate: FloatArray) -> FloatArray:
        """The end-effector's twist relative to its gripper (6) when F_k changes at
        ``rate`` (6): ``−[k_s⁻¹ ḟ; k_r⁻¹ ṅ]``."""
        return -np.r_[rate[:3] * self._ks_lin_inv, rate[3:] * self._kr_inv]

    def _pose_offset(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray] | None:
        """The leader's target offset ``(1 − s_p) δ`` (6) at ``t`` [s], its rate (6) and
        its acceleration (6), or None without a blend."""
        if self._blend is None or not self._blend[3] > 0.0:
            return None
        start, _, _, duration, offset = self._blend
        s, ds, dds = min_jerk((t - start) / duration)
        return (1.0 - s) * offset, -(ds / duration) * offset, -(dds / duration**2) * offset

    def _command(
        self,
        t: float,
        phase: str,
        close: bool,
        reading_window: bool,
        joint_states: Sequence[tuple[FloatArray, FloatArray]],
        readings: Sequence[FloatArray],
    ) -> CarryCommand:
        """The step's command in ``phase`` (see :meth:`step`)."""
        plan = self.plan
        if self.use_kernels and self._fused is not None:
            command = fused_command(
                self._fused, t, phase, self._id if reading_window else None, plan.approach_time,
                joint_states, readings,
            )  # fmt: skip
            if command is not None:
                command.close_grasp = close
                return command
        joint_states, readings = check_step(self.arms, joint_states, readings)  # as arrays
        dyns = [self._terms(k, q, qd) for k, (q, qd) in enumerate(joint_states)]
        qds = [qd for _, qd in joint_states]
        self._qs = [q for q, _ in joint_states]  # for the feed-forward's J̇ q̇
        wrenches, grasps = self._sense(
            dyns, readings, grasps=reading_window or t >= plan.carry_time
        )
        if phase == "approach":
            s, ds, _ = min_jerk(t / plan.approach_time)
            targets = [
                interpolate_pose(
                    self.start_poses[k], self.grasp_start[k], s, ds / plan.approach_time,
                    rotation=self._approach_rotations[k],
                )
                for k in range(self.count)
            ]  # fmt: skip
        elif phase == "identify":
            targets = [(self.grasp_start[k], self._zero6) for k in range(self.count)]
            if reading_window:
                assert grasps is not None
                total = wrenches[0].copy()
                for k in range(1, self.count):
                    total += shift_wrench(wrenches[k], grasps[k][:3, 3] - grasps[0][:3, 3])
                self._id.add(total, grasps[0])
        if phase != "carry":
            torques, errors = [], []
            for k in range(self.count):
                tau, e = self._position(dyns[k], qds[k], *targets[k])
                torques.append(tau)
                errors.append(e)
            energy = float(sum(float(d.bias @ d.bias) for d in dyns))
            return CarryCommand.positioning(
                torques, close, phase, energy, _norm3(errors[0][:3]), wrenches
            )
        assert grasps is not None
        if self.count == 2:
            return self._carry(t, dyns, qds, wrenches, grasps)
        return self._carry_team(t, dyns, qds, wrenches, grasps)

    def _terms(self, k: int, q: FloatArray, qd: FloatArray) -> ControlTerms:
        """Arm k's ``D, C q̇ + G, G, J`` and pose at ``(q, q̇)``: from its C kernel when it
        has one (arrays valid for this step only), else from its model."""
        chain = self._chains[k]
        if chain is not None:
            terms = chain(q, qd)
            if terms is not None:
                return ControlTerms(*terms)
        return self.arms[k].control_terms(q, qd)  # type: ignore[attr-defined]

    def _sense(
        self, dyns: list, readings: Sequence[FloatArray], *, grasps: bool
    ) -> tuple[FloatArray, tuple[FloatArray, ...] | None]:
        """The wrenches ``F_k`` (N, 6) and, when asked, the grasp poses (4×4) from the
        readings (:func:`~tandem.control.wrist.sensor_grasp`)."""
        if not grasps and self.use_kernels and _team_prepare is not None:
            count = self.count
            wrenches, load, offsets = np.empty((count, 6)), np.empty(6), np.empty((count, 3))
            done = _team_prepare(
                tuple(d.ee_pose for d in dyns), tuple(readings), self._id.com_leader,
                self._prepare_params, wrenches, load, offsets,
            )  # fmt: skip
            if done is not None:
                return wrenches, None
        sensed = [
            sensor_grasp(r, d.ee_pose, self._ks_lin_inv, self._kr_inv)
            for r, d in zip(readings, dyns, strict=True)
        ]
        return np.stack([w for w, _ in sensed]), tuple(g for _, g in sensed)

    def _position(
        self, dyn: object, qd: FloatArray, target: FloatArray, target_twist: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``(τ, e)`` of the positioning law ``τ = Jᵀ [K_p e − K_v (ẋ − ẋ_d)] + G``."""
        jacobian, gravity = dyn.jacobian, dyn.gravity  # type: ignore[attr-defined]
        if self.use_kernels and _pose_pd is not None:
            tau, error = np.empty(gravity.shape[0]), np.empty(6)
            done = _pose_pd(
                jacobian, gravity, dyn.ee_pose, qd, target, target_twist, self._pd_gains,  # type: ignore[attr-defined]
                tau, error,
            )  # fmt: skip
            if done is not None:
                return tau, error
        u, error = self._pd(dyn, qd, target, target_twist)
        return jacobian.T @ u + gravity, error

    def _carry(
        self, t: float, dyns: list, qds: list, wrenches: FloatArray, grasps: tuple
    ) -> CarryCommand:
        plan, gains = self.plan, self.gains
        position, velocity, acceleration = plan.path.at(t)
        lead, follow = dyns[0], dyns[1]
        p1, p2 = grasps[0][:3, 3], grasps[1][:3, 3]
        # F̂_o at the estimated centre of mass, and the grasp points relative to it (eq 29)
        com_world = grasps[0][:3, :3] @ self._id.com_leader + p1
        load = np.zeros(6)
        load[:3] = self._id.mass * (GRAVITY_WORLD - acceleration)
        offsets = np.stack((p1 - com_world, p2 - com_world))
        internal = plan.internal_wrench
        theta = float(
            optimal_theta(
                (lead.bias, follow.bias), (lead.jacobian, follow.jacobian), load, internal,
                offsets=offsets,
            )
        )  # fmt: skip
        moved, internal2 = pair_basis(load, internal, offsets)
        desired = np.empty((2, 6))
        desired[0] = theta * moved[0] + internal
        desired[1] = (1.0 - theta) * moved[1] + internal2
        blend = self._blend_offset(t)
        held = desired if blend is None else desired + blend  # what the arms are asked to hold
        # eqs 32–33 at θ* and at ½: τ_k(θ) = c_k − θ_k a_k, a_k = J_kᵀ W_k⁻¹ F_o
        jt1 = lead.jacobian.T @ np.stack((moved[0], internal), axis=1)
        jt2 = follow.jacobian.T @ np.stack((moved[1], internal2), axis=1)
        c1, c2 = lead.bias - jt1[:, 1], follow.bias - jt2[:, 1]
        energy = pair_energy(c1, jt1[:, 0], c2, jt2[:, 0], theta)
        energy_even = pair_energy(c1, jt1[:, 0], c2, jt2[:, 0], 0.5)
        pose_blend = self._pose_offset(t)
        deflection = [self._deflection_rate(r) for r in self._blend_rate(t)]
        u1, e1 = self._leader(lead, qds[0], position, velocity, held[0], pose_blend)
        if pose_blend is not None or self._blend is not None:
            u1 += self._kv * deflection[0]  # the target moves with the sensor's deflection
        u2 = gains.kf * (wrenches[1] - held[1]) - held[1]  # eq 4, feed-forward −F_d,2
        ef = wrenches - held
        torques = [lead.jacobian.T @ u1 + lead.gravity, follow.jacobian.T @ u2 + follow.gravity]
        if gains.feedforward:
            self._damp(torques, dyns, qds, velocity, pose_blend, offsets, deflection)
            torques = self._feedforward(torques, dyns, qds, acceleration, pose_blend, offsets)
        return CarryCommand(
            torques=torques,
            close_grasp=False,
            phase="carry",
            theta=theta,
            desired_wrenches=desired,
            load_wrench=load,
            energy=energy,
            energy_even=energy_even,
            lyapunov=self._lyapunov(dyns, qds, e1, ef),
            position_error=_norm3(e1[:3]),
            force_error=_norm3(ef[1, :3]),
            wrenches=wrenches,
            offsets=offsets,
            shares=np.array((theta, 1.0 - theta)),
            held_wrenches=None if blend is None else held,
        )

    def _carry_team(
        self, t: float, dyns: list, qds: list, wrenches: FloatArray, grasps: tuple
    ) -> CarryCommand:
        """The carry of one leader and N − 1 ≥ 2 followers: the shares θ_k of F̂_o that
        minimise Σ|τ_k|² on the simplex (:func:`tandem.load.optimal_shares`), each arm's
        desired wrench ``F_d,k = θ_k W_k⁻¹ F̂_o``; the leader runs eq 3, each follower eq 4.
        (``load.internal_wrench`` is a two-arm key: N-arm carries use none.)"""
        plan, gains, count = self.plan, self.gains, self.count
        position, velocity, acceleration = plan.path.at(t)
        points = np.stack([g[:3, 3] for g in grasps])
        com_world = grasps[0][:3, :3] @ self._id.com_leader + points[0]
        load = np.zeros(6)
        load[:3] = self._id.mass * (GRAVITY_WORLD - acceleration)
        offsets = points - com_world
        shares = np.asarray(
            optimal_shares(
                [d.bias for d in dyns], [d.jacobian for d in dyns], load, offsets=offsets
            ),
            dtype=float,
        )
        moved = np.empty((count, 6))  # W_k⁻¹ F̂_o: the load at grasp k
        moved[:, :3] = load[:3]
        moved[:, 3:] = load[3:] - np.cross(offsets, load[:3])
        desired = shares[:, None] * moved
        blend = self._blend_offset(t)
        held = desired if blend is None else desired + blend  # what the arms are asked to hold
        loads = [d.jacobian.T @ m for d, m in zip(dyns, moved, strict=True)]
        energy = sum(
            float(np.sum((d.bias - s * a) ** 2))
            for d, s, a in zip(dyns, shares, loads, strict=True)
        )
        energy_even = sum(
            float(np.sum((d.bias - a / count) ** 2)) for d, a in zip(dyns, loads, strict=True)
        )
        pose_blend = self._pose_offset(t)
        deflection = [self._deflection_rate(r) for r in self._blend_rate(t)]
        u1, e1 = self._leader(dyns[0], qds[0], position, velocity, held[0], pose_blend)
        if pose_blend is not None or self._blend is not None:
            u1 += self._kv * deflection[0]  # the target moves with the sensor's deflection
        torques = [dyns[0].jacobian.T @ u1 + dyns[0].gravity]
        for k in range(1, count):
            u = gains.kf * (wrenches[k] - held[k]) - held[k]  # eq 4
            torques.append(dyns[k].jacobian.T @ u + dyns[k].gravity)
        if gains.feedforward:
            self._damp(torques, dyns, qds, velocity, pose_blend, offsets, deflection)
            torques = self._feedforward(torques, dyns, qds, acceleration, pose_blend, offsets)
        ef = wrenches - held
        return CarryCommand(
            torques=torques,
            close_grasp=False,
            phase="carry",
            theta=float(shares[0]),
            desired_wrenches=desired,
            load_wrench=load,
            energy=energy,
            energy_even=energy_even,
            lyapunov=self._lyapunov(dyns, qds, e1, ef),
            position_error=_norm3(e1[:3]),
            force_error=max(_norm3(ef[k, :3]) for k in range(1, count)),
            wrenches=wrenches,
            offsets=offsets,
            shares=shares,
            held_wrenches=None if blend is None else held,
        )

    def _leader(
        self,
        dyn: object,
        qd: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        desired: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Eq 3's task wrench with its feed-forward −F_d,1, and the pose error e1.

        The leader places the object: its end-effector target is the grasp target on the
        path less the deflection its sensor will have under F_d,1 (eq 16's k_s⁻¹ F_d, in
        6-D); the path does not rotate the object. ``pose_blend`` (the offset, its rate
        and acceleration of :meth:`_pose_offset`) moves the target from where the leader
        held at the carry's start onto the path.
        """
        target = np.empty((4, 4))
        twist_target = np.zeros(6)
        twist_target[:3] = velocity
        target[:3, 3] = position + self._grasp_offset_world - desired[:3] * self._ks_lin_inv
        grasp_rotation = self._grasp_rotation_world
        if pose_blend is not None:
            offset, rate, _ = pose_blend
            target[:3, 3] += offset[:3]
            grasp_rotation = rotation_exp(offset[3:]) @ grasp_rotation
            twist_target += rate
        target[:3, :3] = rotation_exp(desired[3:] * -self._kr_inv) @ grasp_rotation
        u, error = self._pd(dyn, qd, target, twist_target)
        return u - desired, error

    def _damp(
        self,
        torques: list,
        dyns: list,
        qds: list,
        velocity: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None,
        offsets: FloatArray,
        deflection: list[FloatArray],
    ) -> None:
        """Each follower's damping ``−J_kᵀ k_d (J_k q̇_k − ẋ_ref,k)`` added to its torques;
        ``ẋ_ref,k`` the object's reference twist at grasp k (the path's velocity, and the
        pose blend's rate about the leader's grasp) and the twist of the deflection that
        the blend of F_d,k asks of its sensor (:meth:`_deflection_rate`)."""
        rate = pose_blend[1] if pose_blend is not None else self._zero6
        for k in range(1, self.count):
            reference = deflection[k].copy()
            reference[:3] += velocity + rate[:3] + np.cross(rate[3:], offsets[k] - offsets[0])
            reference[3:] += rate[3:]
            jacobian = dyns[k].jacobian
            torques[k] -= jacobian.T @ (self._follower_damping * (jacobian @ qds[k] - reference))

    def _feedforward(
        self,
        torques: list,
        dyns: list,
        qds: list,
        acceleration: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None,
        offsets: FloatArray,
    ) -> list[FloatArray]:
        """Each arm's torques plus :func:`feedforward` along the object's reference: the
        path's acceleration and, during the pose blend, its rotation ``α`` about the
        leader's grasp (``α × r_k`` at grasp k; the centripetal term is second order)."""
        out = []
        for k, (tau, d, damping, qd) in enumerate(
            zip(torques, dyns, self._damping, qds, strict=True)
        ):
            reference = np.zeros(6)
            reference[:3] = acceleration
            if pose_blend is not None:
                alpha = pose_blend[2]
                reference[:3] += alpha[:3] + np.cross(alpha[3:], offsets[k] - offsets[0])
                reference[3:] = alpha[3:]
            arm = self.arms[k]
            jdot_qd = arm.dynamics(self._qs[k], qd).jacobian_dot_qd  # type: ignore[attr-defined]
            out.append(tau + feedforward(d, reference, damping, qd, jdot_qd))
        return out

    def _lyapunov(self, dyns: list, qds: list, e1: FloatArray, ef: FloatArray) -> float:
        """V of eq 14 with the object (a star of sensors, docs/mujoco.md) [J].

        ``½ q̇1ᵀD1q̇1 + ½ e1ᵀK_p e1 + (1 + k_f)⁻¹ ½ q̇2ᵀD2q̇2 + Σ_k ½ e_f,kᵀ K_s⁻¹ e_f,k
        + ½ m̂ |v̂_o|²``, with ``e_f,k = F_k − F_d,k`` from the readings and the object's
        velocity estimated by the leader's end-effector velocity.
        """
        qd1 = qds[0]
        velocity = dyns[0].jacobian[:3] @ qd1
        followers = sum(float(qd @ (d.mass @ qd)) for d, qd in zip(dyns[1:], qds[1:], strict=True))
        return 0.5 * (
            float(qd1 @ (dyns[0].mass @ qd1))
            + float(e1 @ (self._kp * e1))
            + followers / (1.0 + self.gains.kf)
            + float(np.sum(ef * ef * self._ks_inv))
            + self._id.mass * float(velocity @ velocity)
        )


def _norm3(v: FloatArray) -> float:
    return math.sqrt(float(v @ v))
