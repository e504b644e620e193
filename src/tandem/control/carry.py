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
eqs 3 and 4, each term named (:mod:`tandem.control.carry_motion`); False: eqs 3 and 4
exactly.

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
from tandem.control.carry_motion import CarryMotion, feedforward
from tandem.control.carry_plan import CarryCommand, CarryGains, CarryPlan
from tandem.control.carry_split import CarrySplit
from tandem.control.carry_step import CarryStep
from tandem.control.identification import GRAVITY_WORLD, LoadHold
from tandem.control.path import (
    interpolate_pose,
    min_jerk,
    rotation_log,
)
from tandem.control.wrist import sensor_grasp, shift_wrench
from tandem.load.pair import pair_basis, pair_energy
from tandem.load.shares import optimal_shares
from tandem.load.theta import optimal_theta
from tandem.robots.terms import ControlTerms

__all__ = ["CarryCommand", "CarryController", "CarryGains", "CarryPlan", "feedforward"]

_pose_pd = kernel("pose_pd")
_team_prepare = kernel("team_prepare")


class CarryController(CarryMotion):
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
        self._follower_damping = np.r_[
            np.full(3, gains.follower_damping), np.full(3, gains.follower_damping_rot)
        ]
        self._fused = CarryStep.of_team(
            self._chains, self._law_params, plan, (self._grasp_offset_world,
            self._grasp_rotation_world), list(zip(self.start_poses, self.grasp_start,
            strict=True)), self._damping, gains.feedforward, self._follower_damping,
        )  # fmt: skip
        """The carry phase in one C call (None: the step's own path)."""
        self._qs: list[FloatArray] = []  # the step's joint angles (the NumPy path's J̇ q̇)
        self._blend: tuple[float, float, FloatArray, float, FloatArray] | None = None
        """The phase switch's blends ``(t0 [s], T [s], Δ (N, 6), T_p [s], δ (6))``, once
        the carry started."""
        self.split: CarrySplit | None = None  # friction grasps (:meth:`use_split`)

    def use_split(self, split: CarrySplit) -> None:
        """Grasp by friction (a constrained ``split`` decides F_d at every carry step)."""
        self.split, self._fused = split, split.fused(self._fused, self)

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
        plan, readings = self.plan, self._filtered(t, readings)  # the wrist filter's, if any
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
        command = self._offset(t, joint_states, self._command(
            t, phase, close, reading_window, joint_states, readings))  # fmt: skip
        self.hold_reading(t, command.wrenches)  # F_h's mean over the hold's tail
        return command if self.split is None else self.split.annotate(command, self._closed)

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
        grasps = self._plan_grasps(dyns, grasps)  # the plan's, from the last held wrenches
        carry = self._carry if self.count == 2 else self._carry_team
        return self._keep_plan(carry(t, dyns, qds, wrenches, grasps))

    def _terms(self, k: int, q: FloatArray, qd: FloatArray) -> ControlTerms:
        """Arm k's ``D, C q̇ + G, G, J`` and pose at ``(q, q̇)``: from its C kernel when it
        has one (arrays valid for this step only), else from its model."""
        chain = self._chains[k]
        if chain is not None:
            terms = chain(q, qd)
            if terms is not None:
                return ControlTerms(*terms)
        return self.arms[k].control_terms(q, qd)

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
        found = None if self.split is None else self.split.cones(dyns, load, offsets, blend)
        if found is not None:  # friction grasps: the constrained split's wrenches
            desired, energy, held, theta = found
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
        target, twist_target = self._leader_target(position, velocity, desired, pose_blend)
        u, error = self._pd(dyn, qd, target, twist_target)
        return u - desired, error


def _norm3(v: FloatArray) -> float:
    return math.sqrt(float(v @ v))
