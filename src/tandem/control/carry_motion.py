"""What the carry adds to eqs 3 and 4 while the object moves (``CarryGains.feedforward``;
the laws are in :mod:`tandem.control.carry`). :class:`CarryMotion` holds these steps of
:class:`~tandem.control.carry.CarryController`, which sets the state they read.

Each term is named, so that the paper's structure stays visible (off: eqs 3 and 4
exactly):

* the reference's acceleration through each arm's task-space model (eq 2, in Khatib's
  dynamically consistent form for a redundant arm): ``τ_k += J_kᵀ Λ_k a_ref + C_k q̇_k``
  (:func:`feedforward`), so that the closed follower loop reads
  ``Λ2 (ẍ2 − a_ref) + … = (1 + k_f)(F_2 − F_d,2)``: the follower's own inertia no longer
  shows as a force error;
* a smooth blend of ``F_d`` at the switch from the identification hold to the split: at
  the carry's first step t0 the arms hold ``F_h``, the mean of what they read over the
  hold's last :data:`~tandem.control.carry_held.HELD_MEAN_TIME` (no single reading: its
  noise would enter F_d), and the split asks ``F_s(t0)``; their gap
  ``Δ = F_h − F_s(t0)`` (mostly internal, in null(W): the rest is the estimate's error
  against the load the sensors carried at rest) is faded out,
  ``F_d = F_s(t) + (1 − s(τ)) Δ`` with the minimum-jerk phase s of ``τ = (t − t0)/T``,
  and T as short as the blend rates allow; the leader's target likewise starts at its
  end-effector's pose and joins the path's target in ``blend_pose_time``;
* each follower's damping on its end-effector twist less the reference's,
  ``−J_kᵀ k_d (ẋ_k − ẋ_ref,k)`` (the paper engine's follower damping, on the tracking
  error): it damps the object's swing on the leader's compliant wrist, which the pure
  force loop of eq 4 leaves undamped.

F̂_o = m̂ (g − a_ref) is the object's inertial wrench on the path; the path does not
rotate the object (ω = ω̇ = 0), so its rotational part ``I ω̇ + ω × I ω`` is zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tandem._checks import FloatArray, vector
from tandem._so3 import cross3
from tandem.control.carry_held import HeldPlan
from tandem.control.carry_plan import CarryCommand, CarryGains, CarryPlan
from tandem.control.path import min_jerk, rotation_exp, rotation_log
from tandem.control.torque_offset import TorqueOffset
from tandem.control.wrist_filter import WristFilter
from tandem.errors import InputError
from tandem.robots.terms import ControlTerms

if TYPE_CHECKING:
    from tandem.control.carry_step import CarryStep

__all__ = [
    "FEEDFORWARD_DAMPING",
    "CarryMotion",
    "LawReferences",
    "feedforward",
    "feedforward_torques",
]

FEEDFORWARD_DAMPING = 1e-9
"""λ² of the feed-forward's Λ, relative to the mean eigenvalue of J D⁻¹ Jᵀ (a guard
against a singular J; the same number as in the C kernel)."""


def feedforward_torques(
    terms: ControlTerms,
    acceleration: FloatArray,
    damping: FloatArray,
    qd: FloatArray,
    jacobian_dot_qd: FloatArray | None = None,
) -> FloatArray:
    """:func:`feedforward` on checked arguments (the 1 kHz path): the torques [N m] that
    move an arm's end-effector along a reference: eq 2's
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


def feedforward(
    terms: ControlTerms,
    acceleration: FloatArray,
    damping: FloatArray,
    qd: FloatArray,
    jacobian_dot_qd: FloatArray | None = None,
) -> FloatArray:
    """The torques [N m] that move an arm's end-effector along a reference (eq 2's
    task-space model through Jᵀ; :func:`feedforward_torques` is the formula), its
    arguments checked: ``terms`` an arm's :class:`~tandem.robots.terms.ControlTerms`,
    ``acceleration`` and ``jacobian_dot_qd`` 6 finite numbers [m/s², rad/s²], ``damping``
    and ``qd`` one finite number per joint. Raises InputError naming the argument."""
    if not isinstance(terms, ControlTerms):
        raise InputError(f"terms must be an arm's ControlTerms, got {type(terms).__name__}")
    n = terms.mass.shape[0]
    acceleration = vector(acceleration, 6, "acceleration")
    damping, qd = vector(damping, n, "damping"), vector(qd, n, "qd")
    jdot = None if jacobian_dot_qd is None else vector(jacobian_dot_qd, 6, "jacobian_dot_qd")
    for name, value in (("acceleration", acceleration), ("damping", damping), ("qd", qd)):
        if not np.abs(value).max(initial=0.0) <= 1e30:
            raise InputError(f"{name} must hold numbers of at most 1e30, got {value}")
    return feedforward_torques(terms, acceleration, damping, qd, jdot)


class LawReferences(NamedTuple):
    """What the carry's laws track at one instant (:meth:`CarryMotion.references`)."""

    leader_target: FloatArray
    """The leader's end-effector target pose (4×4): the grasp on the path less its sensor's
    deflection under F_h,1 (eq 16's k_s⁻¹ F_d in 6-D), with the pose blend."""
    twists: FloatArray
    """(N, 6) each arm's reference twist [m/s, rad/s], the one its damping acts about."""
    accelerations: FloatArray
    """(N, 6) each arm's reference acceleration that the feed-forward uses [m/s², rad/s²]
    (zero without ``feedforward``)."""
    object_velocity: FloatArray
    """(3) the object's reference velocity at the leader's grasp [m/s]: the path's and
    the pose blend's (the reference twist at a point x is ``v + ω × (x − p_1)``)."""
    object_rotation: FloatArray
    """(3) the object's reference angular velocity ω [rad/s] (the pose blend's; else 0)."""
    object_acceleration: FloatArray
    """(6) the object's reference ``[a; α]`` at the leader's grasp [m/s², rad/s²]."""
    blend_rates: FloatArray
    """(N, 6) the blend's rate of F_h [N/s, N m/s] (zero without a blend)."""


class CarryMotion(HeldPlan):
    """The motion steps of the carry controller (a base of
    :class:`~tandem.control.carry.CarryController`, which builds the state below)."""

    arms: tuple[Any, ...]
    plan: CarryPlan
    gains: CarryGains
    count: int
    _blend: tuple[float, float, FloatArray, float, FloatArray] | None
    _fused: CarryStep | None
    _grasp_offset_world: FloatArray
    _grasp_rotation_world: FloatArray
    _ks_lin_inv: float
    _kr_inv: float
    _zero6: FloatArray
    _follower_damping: FloatArray
    _damping: list[FloatArray]
    _qs: list[FloatArray]
    _kp: FloatArray
    _ks_inv: FloatArray
    _id: Any
    wrist_filter: WristFilter | None = None
    """What the readings go through before the laws see them (a low-pass and a bias
    estimate, :mod:`tandem.control.wrist_filter`; None: nothing)."""

    def _filtered(self, t: float, readings: Sequence[FloatArray]) -> Sequence[FloatArray]:
        """The readings the laws use at ``t`` [s] (:attr:`wrist_filter`'s, when set)."""
        return readings if self.wrist_filter is None else self.wrist_filter.apply(t, readings)

    torque_offset: TorqueOffset | None = None
    """The joint-torque offset measured at rest before the grasp and added afterwards
    (:mod:`tandem.control.torque_offset`; None: nothing)."""

    def _offset(
        self, t: float, joint_states: Sequence[tuple[FloatArray, FloatArray]], command: Any
    ) -> Any:
        """``command`` with :attr:`torque_offset`'s offsets on its torques, when set."""
        if self.torque_offset is not None:
            gravity = self._terms_gravity
            command.torques = self.torque_offset.apply(t, joint_states, command.torques, gravity)
        return command

    def _terms_gravity(self, k: int, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Arm k's G(q) of the controller's model [N m]."""
        return np.array(self._terms(k, q, qd).gravity)  # type: ignore[attr-defined]

    def _start_blend(
        self, t: float, first: CarryCommand, joint_states: Sequence[tuple[FloatArray, FloatArray]]
    ) -> None:
        """The blend from what the arms held to the split (see the module docstring), from
        the carry's first command without it: Δ = F_h − F_s(t0), F_h the mean reading over
        the hold's tail (:meth:`held_mean`; the first step's reading when the hold had none),
        and T from the blend rates. The plan takes no single reading, so that the sensors'
        noise stays out of F_d (docs/mujoco.md, *The verdict under noise*)."""
        count = self.count
        mean = self.held_mean()
        held_start = first.wrenches if mean is None else mean
        self._plan_from_hold()  # the first command kept its own held wrenches: the hold's
        delta = held_start - first.desired_wrenches  # the first command has no blend
        forces = np.linalg.norm(delta[:, :3], axis=1) / self.gains.blend_force_rate
        moments = np.linalg.norm(delta[:, 3:], axis=1) / self.gains.blend_moment_rate
        duration = 1.875 * float(max(forces.max(), moments.max()))  # max ds/dτ = 15/8
        if not (np.isfinite(delta).all() and math.isfinite(duration)):
            delta, duration = np.zeros((count, 6)), 0.0
        # the leader's target starts where its end-effector is (its pose error is zero at
        # t0) and joins the path's target in T_p: δ = its pose less the path's target
        held = first.desired_wrenches[0] + delta[0]
        pose = self.arms[0].ee_pose(joint_states[0][0])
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
        for k in range(1, self.count):
            reference = self._follower_twist(k, velocity, pose_blend, offsets, deflection)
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
            reference = self._reference_acceleration(k, acceleration, pose_blend, offsets)
            arm = self.arms[k]
            jdot_qd = arm.dynamics(self._qs[k], qd).jacobian_dot_qd
            out.append(tau + feedforward_torques(d, reference, damping, qd, jdot_qd))
        return out

    def _follower_twist(
        self,
        k: int,
        velocity: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None,
        offsets: FloatArray,
        deflection: list[FloatArray],
    ) -> FloatArray:
        """Follower k's reference twist ``ẋ_ref,k`` (6) [m/s, rad/s] (see :meth:`_damp`)."""
        rate = pose_blend[1] if pose_blend is not None else self._zero6
        reference = deflection[k].copy()
        reference[:3] += velocity + rate[:3] + cross3(rate[3:], offsets[k] - offsets[0])
        reference[3:] += rate[3:]
        return reference

    def _reference_acceleration(
        self,
        k: int,
        acceleration: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None,
        offsets: FloatArray,
    ) -> FloatArray:
        """Arm k's reference acceleration ``[a; α]`` (6) [m/s², rad/s²] that the
        feed-forward moves it with (see :meth:`_feedforward`)."""
        reference = np.zeros(6)
        reference[:3] = acceleration
        if pose_blend is not None:
            alpha = pose_blend[2]
            reference[:3] += alpha[:3] + cross3(alpha[3:], offsets[k] - offsets[0])
            reference[3:] = alpha[3:]
        return reference

    def _leader_target(
        self,
        position: FloatArray,
        velocity: FloatArray,
        desired: FloatArray,
        pose_blend: tuple[FloatArray, FloatArray, FloatArray] | None,
    ) -> tuple[FloatArray, FloatArray]:
        """The leader's end-effector target pose (4×4) and the twist its damping acts
        about (6), without the sensor deflection's rate (see ``CarryController._leader``)."""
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
        return target, twist_target

    def references(self, t: float, held: FloatArray, offsets: FloatArray) -> LawReferences:
        """What the laws track at ``t`` [s] of the carry, for a monitor (the tracking V
        of :mod:`tandem.sim.mujoco.certificate`): computed as the step computes them,
        from the plan, the blends of the phase switch (set at the carry's first step)
        and the logged held wrenches ``held`` (N, 6) and grasp offsets ``offsets``
        (N, 3) [m]. Not a law: nothing here changes the controller's state."""
        position, velocity, acceleration = self.plan.path.at(t)
        pose_blend = self._pose_offset(t) if self.gains.feedforward else None
        rates = self._blend_rate(t) if self.gains.feedforward else np.zeros((self.count, 6))
        deflection = [self._deflection_rate(r) for r in rates]
        target, leader_twist = self._leader_target(position, velocity, held[0], pose_blend)
        twists = np.empty((self.count, 6))
        twists[0] = leader_twist
        if self._blend is not None:
            twists[0] += deflection[0]  # the target moves with the sensor's deflection
        accelerations = np.zeros((self.count, 6))
        for k in range(self.count):
            if k > 0:
                twists[k] = self._follower_twist(k, velocity, pose_blend, offsets, deflection)
            if self.gains.feedforward:
                accelerations[k] = self._reference_acceleration(
                    k, acceleration, pose_blend, offsets
                )
        rate = pose_blend[1] if pose_blend is not None else self._zero6
        alpha = pose_blend[2] if pose_blend is not None else self._zero6
        return LawReferences(
            target, twists, accelerations, velocity + rate[:3], rate[3:].copy(),
            np.r_[acceleration + alpha[:3], alpha[3:]], rates,
        )  # fmt: skip

    # --- the monitor's V (not a law) ---------------------------------------------------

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
