"""The tracking certificate along a MuJoCo carry: V of eq 14 in the tracking errors, and
V̇ against its bound at every control step (a monitor: nothing here steers the run).

:mod:`tandem.stability.tracking` derives, for the laws with their feed-forward, the
Lyapunov function in the errors against the reference path and wrenches, and its
derivative (eq 14 → eq 20, tracking)::

    V = Σ_k w_k ½ ξ_kᵀ M_k ξ_k + ½ e1ᵀ K_p e1 + ½ ė_yᵀ D_o ė_y + Σ_k ½ e_f,kᵀ K_s⁻¹ e_f,k

    V̇ = D + L + R + P + W + A                                              (the bound)

with ``w_1 = 1``, ``w_k = (1 + k_f)⁻¹`` for a follower, ``ξ_k = q̇_k − J̄_k ẋ_r,k`` (the
joint velocity less the reference twist ``ẋ_r,k`` the arm's damping acts about, through
the dynamically consistent inverse ``J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹``: ``½ ξᵀMξ`` is the task-space
``½ ėᵀΛė`` of eq 14 plus a redundant arm's self-motion), ``e1`` the leader's pose error
against its target (``[x1d − x1; log(R1d R1ᵀ)]``), ``ė_y`` the object's twist at its
centre of mass less the reference's, ``D_o = diag(m I, R I_o Rᵀ)`` and
``e_f,k = F_k − F_h,k``, the true grasp wrench (``true_F``) less the held one (``Fh``).
The bound's terms, each a power [W]:

* ``D = −ė1ᵀ K_v ė1 − Σ_k≥2 w_k ė_kᵀ k_d ė_k ≤ 0`` (``ė_k = J_k q̇_k − ẋ_r,k``): the
  laws' damping, eq 20;
* ``L = ė_yᵀ δ``, ``δ = [m (g − a_d) − Σ_k F_h,k; −Σ_k ((p_k − c) × F_h,k + M_h,k) −
  I α_d]`` with the object's **true** mass m, centre c and grasp points p_k: the
  load-balance work, which holds the work of a wrong mass or centre-of-mass estimate and
  of an inertial wrench that F_h does not carry;
* ``R = Σ_k e_f,kᵀ K_s⁻¹ ρ_k``, ``ρ_k = K_s (G_kᵀ ẏ_d − ẋ_r,k) − Ḟ_h,k``: the reference
  mismatch (the share-rate term: F_d follows θ*(q));
* ``P = (K_p e1)ᵀ (ẋ1d − ẋ_r,1)``: the leader's target moves with its sensor's deflection
  ``k_s⁻¹ F_d,1`` faster than the twist its damping acts about;
* ``W = Σ_k w_k ξ_kᵀ Δτ_k``: the work of the controller's model error, ``Δτ_k`` its
  gravity and feed-forward torques less the plant's (zero when the controller's model is
  the plant's);
* ``A = Σ_k w_k ė_kᵀ Λ_k (a_ff,k − d/dt ẋ_r,k)``: the part of the reference's acceleration
  that the feed-forward does not supply (the sensor deflection's, while the blend moves
  F_h; the whole of it without ``feedforward``), the residual of the proof's
  ``feed_forward`` premise.

The per-step check, from the logged rows j (times t_j, control period Δt): the measured
``V̇_j = (V_j+1 − V_j)/Δt`` (the finite difference of the logged V: it measures what the
plant did, where the analytic V̇ on the logged states would only restate the formula), the
bound over the step by the trapezoid ``B_j = ½(b_j + b_j+1)``, and the numerical
allowance :func:`step_allowance`; the excess is ``V̇_j − B_j − allowance_j``, and the
certificate holds where it is ≤ 0 at every step of the carry after the settling windows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_motion import feedforward_torques
from tandem.control.identification import GRAVITY_WORLD
from tandem.control.path import rotation_log
from tandem.robots.terms import ControlTerms
from tandem.sim.mujoco.parts import HANDLE_INERTIA

if TYPE_CHECKING:
    from tandem.control.carry_motion import CarryMotion
    from tandem.sim.mujoco.loop import CarryLog
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = [
    "CERTIFICATE_COLUMNS",
    "VDOT_KEYS",
    "TrackingEnergy",
    "certificate_summary",
    "object_twist",
    "step_allowance",
    "tracking_energy",
]

CERTIFICATE_COLUMNS = ("Vt", "Vt_D", "Vt_L", "Vt_R", "Vt_P", "Vt_W", "Vt_A", "Vt_allow")
"""The ``timeseries.csv`` columns of the certificate (docs/mujoco.md): V [J], the bound's
terms D, L, R, P, W [W] and the step's allowance [W] (NaN outside the carry)."""


@dataclass(frozen=True)
class TrackingEnergy:
    """V in the tracking errors and its bound's terms along a run (NaN outside the carry).

    Attributes:
        V: the tracking V [J] (T,).
        terms: V's terms [J]: ``leader`` (kinetic and pose), ``followers``, ``object``,
            ``springs`` (T,) each.
        dissipation, load_balance, reference, target, model, acceleration: the bound's D,
            L, R, P, W, A [W].
        allowance: :func:`step_allowance` of each step [W] (T,): row j holds step j → j+1.
    """

    V: FloatArray
    terms: dict[str, FloatArray]
    dissipation: FloatArray
    load_balance: FloatArray
    reference: FloatArray
    target: FloatArray
    model: FloatArray
    acceleration: FloatArray
    allowance: FloatArray

    @property
    def bound(self) -> FloatArray:
        """``b = D + L + R + P + W + A`` at each row [W]."""
        return (
            self.dissipation + self.load_balance + self.reference + self.target + self.model
            + self.acceleration
        )  # fmt: skip

    def columns(self) -> dict[str, FloatArray]:
        """The certificate's CSV columns (:data:`CERTIFICATE_COLUMNS`)."""
        values = (self.V, self.dissipation, self.load_balance, self.reference, self.target,
                  self.model, self.acceleration, self.allowance)  # fmt: skip
        return dict(zip(CERTIFICATE_COLUMNS, values, strict=True))

    def excess(self, t: FloatArray) -> FloatArray:
        """Per step j → j+1 (row j; NaN where either row is outside the carry), the
        measured V̇ less the trapezoid of the bound and the allowance [W]."""
        out = np.full(t.shape, np.nan)
        measured = np.diff(self.V) / np.diff(t)
        bound = self.bound
        out[:-1] = measured - 0.5 * (bound[:-1] + bound[1:]) - self.allowance[:-1]
        return out


def step_allowance(vdot: FloatArray, bound: FloatArray, dt: float) -> FloatArray:
    """The numerical allowance of each step j → j+1 [W], from the step size alone.

    The controller holds its torques for the control period Δt (zero-order hold) and the
    samples are Δt apart, so within a step neither V̇ nor the bound is resolved: what the
    trapezoid ``½(b_j + b_j+1)`` cannot represent is bounded, to first order in Δt, by
    how much V̇ and the bound change over one step, ``½ (|V̇_j+1 − V̇_j| + |b_j+1 − b_j|)``,
    with ``V̇_j`` the forward difference of V. It shrinks with Δt on a smooth run; a jolt
    within a step shows in it, and the check is then as loose as the sampling is coarse.
    ``dt`` [s] is the control period (the row spacing; it sets the scale of both)."""
    out = np.full(bound.shape, np.nan)
    if bound.size < 3 or not dt > 0.0:
        return out
    slope = np.abs(np.diff(vdot))  # |V̇_j+1 − V̇_j| over rows j = 0 … T−3
    change = np.abs(np.diff(bound))
    out[:-2] = 0.5 * (slope + change[:-1])
    out[-2] = 0.5 * change[-1]
    return out


def _terms(arm: Any, chain: Any, q: FloatArray, qd: FloatArray) -> ControlTerms:
    """An arm's ``D, C q̇ + G, G, J`` and pose (fresh arrays) from its C chain or model."""
    if chain is not None:
        values = chain(q, qd)
        if values is not None:
            return ControlTerms(*(np.array(v, dtype=float) for v in values))
    return arm.control_terms(q, qd)


def tracking_energy(setup: CarrySetup, log: CarryLog, controller: CarryMotion) -> TrackingEnergy:
    """V in the tracking errors and the bound's terms at every carry row of ``log``.

    The arms' M, J, G are the plant's (``setup.scene.arms``: privileged, as V is the
    plant's energy); the references are the controller's own
    (:meth:`~tandem.control.carry_motion.CarryMotion.references`, after the run); the
    wrenches the true ones (``true_grasp_wrench``), the object's state its true twist and
    centre of mass. Rows outside the carry hold NaN."""
    s, gains = setup.scenario, setup.gains
    t = log.t
    rows = np.flatnonzero([p == "carry" for p in log.phase])
    count = len(log.q)
    nan = np.full(t.shape, np.nan)
    weights = np.r_[1.0, np.full(count - 1, 1.0 / (1.0 + gains.kf))]
    kp = np.r_[np.full(3, gains.kp), np.full(3, gains.kp_rot)]
    kv = np.r_[np.full(3, gains.kv), np.full(3, gains.kv_rot)]
    ks_inv = np.r_[np.full(3, 1.0 / gains.stiffness), np.full(3, 1.0 / gains.torsional_stiffness)]
    damping = np.r_[np.full(3, gains.follower_damping), np.full(3, gains.follower_damping_rot)]
    damping = damping if gains.feedforward else np.zeros(6)
    plant_arms = setup.scene.arms
    model_arms = setup.controller_arms
    wrong = any(a is not b for a, b in zip(plant_arms, model_arms, strict=True))
    chains = [arm.chain_terms() for arm in plant_arms]
    model_chains = [arm.chain_terms() for arm in model_arms] if wrong else chains
    held = np.stack(log.held, axis=1)  # (T, N, 6)
    true = np.stack(log.true_grasp_wrench, axis=1)
    points = np.stack(log.true_grasp_point, axis=1)
    offsets = np.stack(log.offsets, axis=1)
    mass = s.object.mass
    body = setup.scene.body
    inertia = body.rotation_world @ np.diag(body.inertia + count * HANDLE_INERTIA)
    inertia = inertia @ body.rotation_world.T  # about the centre of mass, world axes
    twists = object_twist(t, log.true_object_position, points, rows)
    out = {name: nan.copy() for name in ("leader", "followers", "object", "springs")}
    power = {name: nan.copy() for name in ("D", "L", "R", "W", "A")}
    targets = np.full((t.size, 6), np.nan)  # the leader's target: position, rotation vector
    target_rotations: list[FloatArray] = []
    leader_push = np.full((t.size, 6), np.nan)  # K_p e1 (6)
    leader_twist = np.full((t.size, 6), np.nan)
    ref_velocity, ref_rotation = np.full((t.size, 3), np.nan), np.full((t.size, 3), np.nan)
    ref_acceleration = np.full((t.size, 6), np.nan)
    ref_twists = np.full((t.size, count, 6), np.nan)
    momenta = np.full((t.size, count, 6), np.nan)  # w_k Λ_k ė_k
    ff_accelerations = np.full((t.size, count, 6), np.nan)
    for j in rows:
        refs = controller.references(float(t[j]), held[j], offsets[j])
        kinetic = np.zeros(count)
        dissipation = 0.0
        work = 0.0
        for k in range(count):
            q, qd = log.q[k][j], log.qd[k][j]
            terms = _terms(plant_arms[k], chains[k], q, qd)
            jac, m = terms.jacobian, terms.mass
            x = np.linalg.solve(m, jac.T)  # M⁻¹ Jᵀ
            error = jac @ qd - refs.twists[k]  # ė_k
            solved = np.linalg.solve(jac @ x, error)  # Λ ė_k
            kinetic[k] = 0.5 * float(error @ solved)
            momenta[j, k] = weights[k] * solved
            xi = x @ solved  # J̄ ė_k: the joint motion of the task error
            dissipation -= float(error @ ((kv if k == 0 else damping * weights[k]) * error))
            if k == 0:
                pose = terms.ee_pose
                e1 = np.r_[
                    refs.leader_target[:3, 3] - pose[:3, 3],
                    rotation_log(refs.leader_target[:3, :3] @ pose[:3, :3].T),
                ]
                leader_push[j] = kp * e1
                kinetic[0] += 0.5 * float(e1 @ (kp * e1))
                targets[j, :3] = refs.leader_target[:3, 3]
                leader_twist[j] = refs.twists[0]
            if wrong:
                model = _terms(model_arms[k], model_chains[k], q, qd)
                acc = refs.accelerations[k] if gains.feedforward else None
                pair = (model_arms[k], plant_arms[k])
                work += weights[k] * float(xi @ _model_torque_error(terms, model, acc, q, qd, pair))
        target_rotations.append(refs.leader_target[:3, :3])
        out["leader"][j] = kinetic[0]
        out["followers"][j] = float(kinetic[1:] @ weights[1:])
        power["D"][j] = dissipation
        power["W"][j] = work
        ref_velocity[j], ref_rotation[j] = refs.object_velocity, refs.object_rotation
        ref_acceleration[j], ref_twists[j] = refs.object_acceleration, refs.twists
        ff_accelerations[j] = refs.accelerations
    centre, leader_point = log.true_object_position, points[:, 0]
    lever = centre - leader_point  # from the leader's grasp to the centre of mass
    error_y = twists.copy()  # the object's twist less the reference's at its centre
    error_y[:, :3] -= ref_velocity + np.cross(ref_rotation, lever)
    error_y[:, 3:] -= ref_rotation
    out["object"] = 0.5 * (
        mass * np.einsum("ti,ti->t", error_y[:, :3], error_y[:, :3])
        + np.einsum("ti,ij,tj->t", error_y[:, 3:], inertia, error_y[:, 3:])
    )
    alpha = ref_acceleration
    delta = np.empty((t.size, 6))
    delta[:, :3] = mass * (GRAVITY_WORLD - alpha[:, :3] - np.cross(alpha[:, 3:], lever))
    delta[:, :3] -= held[:, :, :3].sum(axis=1)
    delta[:, 3:] = -np.cross(points - centre[:, None], held[:, :, :3]).sum(axis=1)
    delta[:, 3:] -= held[:, :, 3:].sum(axis=1) + alpha[:, 3:] @ inertia.T
    power["L"] = np.einsum("ti,ti->t", error_y, delta)
    ef = true - held
    out["springs"] = 0.5 * np.einsum("tki,i,tki->t", ef, ks_inv, ef)
    grasp_twist = np.empty_like(held)  # G_kᵀ ẏ_d at the true grasp points
    grasp_twist[..., :3] = ref_velocity[:, None] + np.cross(
        ref_rotation[:, None], points - leader_point[:, None]
    )
    grasp_twist[..., 3:] = ref_rotation[:, None]
    ref_rows = (grasp_twist - ref_twists) / ks_inv
    held_rate = _rate(held, t, rows)
    power["R"] = np.einsum("tki,i,tki->t", ef, ks_inv, ref_rows - held_rate)
    power["A"] = np.einsum("tki,tki->t", momenta, ff_accelerations - _rate(ref_twists, t, rows))
    target_power = nan.copy()
    if rows.size > 1:
        target_power[rows] = _target_power(t[rows], targets[rows, :3], target_rotations,
                                           leader_push[rows], leader_twist[rows])  # fmt: skip
    value = out["leader"] + out["followers"] + out["object"] + out["springs"]
    bound = power["D"] + power["L"] + power["R"] + target_power + power["W"] + power["A"]
    vdot = np.full(t.shape, np.nan)
    vdot[:-1] = np.diff(value) / np.diff(t) if t.size > 1 else vdot[:-1]
    dt = s.control_dt
    allowance = step_allowance(vdot[:-1], bound, dt) if t.size > 1 else nan.copy()
    return TrackingEnergy(
        V=value,
        terms=out,
        dissipation=power["D"],
        load_balance=power["L"],
        reference=power["R"],
        target=target_power,
        model=power["W"],
        acceleration=power["A"],
        allowance=allowance,
    )


def _rate(values: FloatArray, t: FloatArray, rows: np.ndarray) -> FloatArray:
    """The time derivative of ``values`` (T, …) on the carry's rows (central differences
    inside, one-sided at the ends), NaN elsewhere."""
    out = np.full(values.shape, np.nan)
    if rows.size > 1:
        out[rows] = np.gradient(values[rows], t[rows], axis=0)
    return out


def object_twist(
    t: FloatArray, centre: FloatArray, points: FloatArray, rows: np.ndarray
) -> FloatArray:
    """The object's twist ``[v; ω]`` at its centre of mass (T, 6) [m/s, rad/s] on the
    carry's rows, from the logged true positions alone (``obj_*``, ``true_p{a}_*``):
    ``v`` by central differences of the centre, ``ω`` the least-squares (minimum-norm)
    solution of ``ṙ_k = ω × r_k`` over the grasps' levers ``r_k = p_k − c`` (the grippers
    are welded to the object). Two grasps leave the spin about the line through them
    unseen; its share of V is the object's inertia about that line (a beam's smallest)."""
    out = np.full((t.size, 6), np.nan)
    if rows.size < 2:
        return out
    levers = points[rows] - centre[rows, None, :]  # (R, N, 3)
    out[rows, :3] = np.gradient(centre[rows], t[rows], axis=0)
    lever_rates = np.gradient(levers, t[rows], axis=0)
    # Σ_k [r_k]×ᵀ [r_k]× ω = Σ_k r_k × ṙ_k  (from ṙ = ω × r)
    gram = np.einsum("rk,ij->rij", np.einsum("rki,rki->rk", levers, levers), np.eye(3))
    gram -= np.einsum("rki,rkj->rij", levers, levers)
    moment = np.cross(levers, lever_rates).sum(axis=1)
    inverse = np.linalg.pinv(gram, rcond=1e-6, hermitian=True)
    out[rows, 3:] = np.einsum("rij,rj->ri", inverse, moment)
    return out


def _target_power(
    t: FloatArray,
    positions: FloatArray,
    rotations: list[FloatArray],
    push: FloatArray,
    twist: FloatArray,
) -> FloatArray:
    """P = (K_p e1)ᵀ (ẋ1d − ẋ_r,1) [W] on consecutive rows: the target's own twist ẋ1d by
    central differences of its poses (``log(R_j+1 R_j−1ᵀ)`` for the rotation)."""
    rate = np.empty((t.size, 6))
    rate[:, :3] = np.gradient(positions, t, axis=0)
    for i in range(t.size):
        before, after = max(i - 1, 0), min(i + 1, t.size - 1)
        rate[i, 3:] = rotation_log(rotations[after] @ rotations[before].T) / (t[after] - t[before])
    return np.einsum("ti,ti->t", push, rate - twist)


def _model_torque_error(
    plant: ControlTerms,
    model: ControlTerms,
    acceleration: FloatArray | None,
    q: FloatArray,
    qd: FloatArray,
    arms: tuple[Any, Any],
) -> FloatArray:
    """Δτ_k: an arm's gravity compensation and feed-forward (``acceleration``, None
    without it) as the controller's model ``arms[0]`` gives them, less the same with the
    plant's ``arms[1]`` [N m] (the laws' Jᵀ terms agree: the kinematics are exact)."""
    tau = model.gravity - plant.gravity
    if acceleration is not None:
        jdot = arms[1].dynamics(q, qd).jacobian_dot_qd
        tau = tau + feedforward_torques(
            model, acceleration, np.array(arms[0].damping, dtype=float), qd, jdot
        ) - feedforward_torques(
            plant, acceleration, np.array(arms[1].damping, dtype=float), qd, jdot
        )  # fmt: skip
    return tau


def certificate_summary(
    energy: TrackingEnergy, t: FloatArray, counted: np.ndarray, path_end: float
) -> tuple[dict[str, Any], list[str]]:
    """The summary keys of the certificate in motion and its failure, if any: the worst
    excess of the measured V̇ over its bound [W] on the counted steps (both rows counted),
    when and in which phase (``"path"`` before the path ends, ``"hold"`` after)."""
    excess = energy.excess(t)
    mask = np.asarray(counted, dtype=bool).copy()
    mask[:-1] &= counted[1:]
    mask[-1] = False
    summary: dict[str, Any] = dict.fromkeys(VDOT_KEYS)
    if not mask.any():
        return summary, []
    picked = np.where(mask, excess, -np.inf)
    picked = np.where(np.isnan(picked), np.inf, picked)
    j = int(np.argmax(picked))
    phase = "path" if t[j] < path_end else "hold"
    value = float(excess[j])
    measured = (energy.V[j + 1] - energy.V[j]) / (t[j + 1] - t[j])
    summary.update(
        max_Vdot_excess=_finite(value),
        max_Vdot_excess_t=float(t[j]),
        max_Vdot_excess_phase=phase,
        max_Vdot_excess_measured=_finite(float(measured)),
        max_Vdot_excess_bound=_finite(float(0.5 * (energy.bound[j] + energy.bound[j + 1]))),
        max_Vdot_excess_allowance=_finite(float(energy.allowance[j])),
        Vdot_within_certificate=bool(value <= 0.0),
        max_tracking_V=_finite(float(np.nanmax(energy.V[mask]))),
    )
    failures = []
    if not value <= 0.0:
        failures.append(
            f"V̇ above its certificate in the carry by {value:.3g} W (measured {measured:.3g} W, "
            f"bound {summary['max_Vdot_excess_bound']:.3g} W, allowance "
            f"{summary['max_Vdot_excess_allowance']:.3g} W; t = {t[j]:.4g} s, {phase})"
        )
    return summary, failures


VDOT_KEYS = (
    "max_Vdot_excess", "max_Vdot_excess_t", "max_Vdot_excess_phase", "max_Vdot_excess_measured",
    "max_Vdot_excess_bound", "max_Vdot_excess_allowance", "Vdot_within_certificate",
    "max_tracking_V",
)  # fmt: skip
"""The summary keys :func:`certificate_summary` adds."""


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
