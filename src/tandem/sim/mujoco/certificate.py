"""The tracking certificate along a MuJoCo carry: V of eq 14 in the tracking errors, and
V̇ against its bound at every control step (a monitor: nothing here steers the run).

:mod:`tandem.stability.tracking` derives, for the laws with their feed-forward, the
Lyapunov function in the errors against the reference path and wrenches, and its
derivative (eq 14 → eq 20, tracking)::

    V = Σ_k w_k ½ ξ_kᵀ M_k ξ_k + ½ e1ᵀ K_p e1 + ½ ė_yᵀ D_o ė_y + Σ_k ½ e_f,kᵀ K_s⁻¹ e_f,k

    V̇ = D + L + R + P + W + A + S                                          (the bound)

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
  the plant's, but for the compiled scene's rounding of the arms' inertial parameters:
  :func:`~tandem.sim.mujoco.certificate_plant.compiled_work`), with the torque offset
  the controller adds and the plant's joint friction beyond the models' (its Coulomb
  part at its bound; :func:`unmodelled_work`);
* ``A = Σ_k w_k ė_kᵀ Λ_k (a_ff,k − d/dt ẋ_r,k)``: the part of the reference's acceleration
  that the feed-forward does not supply (the sensor deflection's, while the blend moves
  F_h; the whole of it without ``feedforward``), the residual of the proof's
  ``feed_forward`` premise;
* ``S = Σ_k≥2 k_f w_k ė_kᵀ (F̃_k − F_k)``: the sensing, eq 4 on the reading F̃ (``F``)
  rather than the true wrench, with the wrists' turn
  (:func:`~tandem.sim.mujoco.certificate_wrists.turn_work`) and the grasps' give,
  ``Σ_k e_f,kᵀ (δ̇_k − (ẏ_k − ẋ_f,k))`` (δ̇_k the gripper's twist less its flange's): the
  gripper moves with the object only to within its soft weld
  (:func:`~tandem.sim.mujoco.certificate_wrists.weld_work`).

The plant is integrated in steps, so each step j → j+1 adds the discretisation's
first-order terms ``H_j`` (docs/stability.md, *The certificate on a sampled plant*): the
zero-order hold of the torques, the semi-implicit position update against the leader's
pose spring and against the wrist springs, the wrist wrenches held over each physics
step, and the hold's remainder where the torques jitter from step to step
(:func:`~tandem.sim.mujoco.certificate_terms.jitter_work`: the readings' noise)
(:mod:`tandem.sim.mujoco.certificate_terms`); and the wrist dampers' share of ``ė_f``
(``F_k = K_s δ_k + B_s δ̇_k``, δ̇_k the gripper's twist less its flange's), on the step's
own change of δ̇_k (:func:`~tandem.sim.mujoco.certificate_wrists.damper_work`).
The object's twist, the wrists' deflection rates and the object's centre are the plant's
own at each row's state (privileged), not differences of logged positions: under noise a
difference spreads each step's jolt over its neighbours, which the per-step check would
see as V̇ leaving its bound.
The per-step check, from the logged rows j (times t_j, control period Δt): the measured
``V̇_j = (V_j+1 − V_j)/Δt`` (the finite difference of the logged V: it measures what the
plant did, where the analytic V̇ on the logged states would only restate the formula), the
step's bound ``B_j = ½(b_j + b_j+1) + H_j``, and the numerical allowance
:func:`step_allowance`; the excess is ``V̇_j − B_j − allowance_j``, and the certificate
holds where it is ≤ 0 at every step of the carry after the settling windows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from tandem._checks import FloatArray
from tandem.sim.mujoco.certificate_plant import compiled_centre, compiled_object, compiled_work
from tandem.sim.mujoco.certificate_terms import (
    ArmRows,
    at_grasps,
    frozen_work,
    hold_work,
    imbalance,
    jitter_work,
    model_work,
    rate_on_rows,
    references_on_rows,
    rotation_logs,
    step_rate,
    target_power,
    to_row_state,
    update_work,
)
from tandem.sim.mujoco.certificate_wrists import damper_work, turn_work, weld_work

if TYPE_CHECKING:
    from tandem.control.carry_motion import CarryMotion
    from tandem.sim.mujoco.loop import CarryLog
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = [
    "CERTIFICATE_COLUMNS",
    "VDOT_KEYS",
    "WORK_KEYS",
    "TrackingEnergy",
    "certificate_summary",
    "step_allowance",
    "tracking_energy",
    "unchecked_summary",
]

CERTIFICATE_COLUMNS = (
    "Vt", "Vt_D", "Vt_L", "Vt_R", "Vt_P", "Vt_W", "Vt_A", "Vt_S", "Vt_H", "Vt_allow",
)  # fmt: skip
"""The ``timeseries.csv`` columns of the certificate (docs/mujoco.md): V [J], the bound's
terms D, L, R, P, W, A, S [W], the step's hold work H [W] and allowance [W] (NaN outside
the carry)."""


@dataclass(frozen=True)
class TrackingEnergy:
    """V in the tracking errors and its bound's terms along a run (NaN outside the carry).

    Attributes:
        V: the tracking V [J] (T,).
        terms: V's terms [J]: ``leader`` (kinetic and pose), ``followers``, ``object``,
            ``springs`` (T,) each.
        dissipation, load_balance, reference, target, model, acceleration, sensing: the
            bound's D, L, R, P, W, A, S [W].
        hold: the step's terms H [W] (T,): row j holds step j → j+1 (the zero-order
            hold's work, :func:`hold_work`, the discretisation's other first-order terms
            and the wrist dampers' :func:`damper_work`).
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
    sensing: FloatArray
    hold: FloatArray
    allowance: FloatArray
    parts: dict[str, FloatArray] = field(default_factory=dict)
    """What the cell's imperfections add to the bound [W] (T,), named: ``model`` (W's
    model error), ``offset`` (W's torque offset), ``friction`` (W's joint friction),
    ``reading`` (S's reading less the truth: noise, bias, filter, latency) and ``jitter``
    (H's torque jitter, the noise's heating)."""

    @property
    def bound(self) -> FloatArray:
        """``b = D + L + R + P + W + A + S`` at each row [W]."""
        return (
            self.dissipation + self.load_balance + self.reference + self.target + self.model
            + self.acceleration + self.sensing
        )  # fmt: skip

    def columns(self) -> dict[str, FloatArray]:
        """The certificate's CSV columns (:data:`CERTIFICATE_COLUMNS`)."""
        values = (self.V, self.dissipation, self.load_balance, self.reference, self.target,
                  self.model, self.acceleration, self.sensing, self.hold,
                  self.allowance)  # fmt: skip
        return dict(zip(CERTIFICATE_COLUMNS, values, strict=True))

    def excess(self, t: FloatArray) -> FloatArray:
        """Per step j → j+1 (row j; NaN where either row is outside the carry), the
        measured V̇ less the step's bound (:meth:`step_bound`), the allowance and the
        measured V̇'s own rounding, ``4 ε (|V_j| + |V_j+1|)/Δt`` (ε the float's epsilon)
        [W]."""
        out = np.full(t.shape, np.nan)
        step = np.diff(t)
        rounding = 4.0 * np.finfo(float).eps * (np.abs(self.V[:-1]) + np.abs(self.V[1:])) / step
        out[:-1] = np.diff(self.V) / step - self.step_bound()[:-1] - self.allowance[:-1]
        out[:-1] -= rounding
        return out

    def step_bound(self) -> FloatArray:
        """The bound of each step j → j+1 (row j) [W]: the trapezoid ``½(b_j + b_j+1)``
        plus the hold's work ``H_j``."""
        out = np.full(self.V.shape, np.nan)
        bound = self.bound
        out[:-1] = 0.5 * (bound[:-1] + bound[1:]) + self.hold[:-1]
        return out


def step_allowance(bound: FloatArray, *first_order: FloatArray) -> FloatArray:
    """The numerical allowance of each step j → j+1 (row j) [W].

    ``½ |b_j+1 − b_j|``: the bound is sampled at the rows, and within a step it can move
    anywhere between its two ends (a kink of the path's jerk, a central difference
    across it), which the trapezoid ``½ (b_j + b_j+1)`` misses by at most half their gap;
    plus ``Σ_i |d_i,j|`` over the discretisation's first-order terms ``first_order``
    ((T,) each, row j holding step j → j+1): each is an estimate to first order in the
    step of a physics error, whose remainder (of the next order in ``h ω``) is allowed up
    to the estimate's own size."""
    out = np.full(bound.shape, np.nan)
    if bound.size < 2:
        return out
    out[:-1] = 0.5 * np.abs(np.diff(bound))
    for term in first_order:
        out[:-1] += np.abs(term[:-1])
    return out


def tracking_energy(setup: CarrySetup, log: CarryLog, controller: CarryMotion) -> TrackingEnergy:
    """V in the tracking errors and the bound's terms at every carry row of ``log``.

    The arms' M, J, G are the plant's (``setup.scene.arms``: privileged, as V is the
    plant's energy; W holds what the compiled scene's rounding changes, and the object's
    mass and inertia are the compiled scene's, :mod:`~tandem.sim.mujoco.certificate_plant`);
    the references are the controller's own
    (:meth:`~tandem.control.carry_motion.CarryMotion.references`, after the run); the
    wrenches the true ones (``true_grasp_wrench``), the wrists' deflection rates the true
    ones (``true_wrist_rate``), the object's state its true twist and centre of mass at
    each row's state (``true_object_twist``, ``true_object_position``). Rows outside the
    carry hold NaN."""
    s, gains = setup.scenario, setup.gains
    t = log.t
    rows = np.flatnonzero([p == "carry" for p in log.phase])
    # a run stopped early (its wall budget, a divergence) holds no truth at its last row
    truth = np.stack(log.true_grasp_point, axis=1)[rows]
    rows = rows[
        np.isfinite(truth).all(axis=(1, 2))
        & np.isfinite(log.true_object_position[rows]).all(axis=1)
    ]
    count = len(log.q)
    weights = np.r_[1.0, np.full(count - 1, 1.0 / (1.0 + gains.kf))]
    kp = np.r_[np.full(3, gains.kp), np.full(3, gains.kp_rot)]
    kv = np.r_[np.full(3, gains.kv), np.full(3, gains.kv_rot)]
    ks_inv = np.r_[np.full(3, 1.0 / gains.stiffness), np.full(3, 1.0 / gains.torsional_stiffness)]
    damping = np.r_[np.full(3, gains.follower_damping), np.full(3, gains.follower_damping_rot)]
    damping = damping if gains.feedforward else np.zeros(6)
    laws = [kv] + [damping * w for w in weights[1:]]  # D's weight per arm
    held = np.stack(log.held, axis=1)  # (T, N, 6)
    # a row's true wrench and grasp point are its period's last physics step's (the state
    # at t_j + Δt − h): back to the row's state by the step's difference
    lag = s.control_dt - s.physics_dt
    true = to_row_state(np.stack(log.true_grasp_wrench, axis=1), rows, lag / s.control_dt)
    points = to_row_state(np.stack(log.true_grasp_point, axis=1), rows, lag / s.control_dt)
    rates = to_row_state(np.stack(log.true_wrist_rate, axis=1), rows, lag / s.control_dt)
    refs = references_on_rows(controller, t, rows, held, np.stack(log.offsets, axis=1), count)
    arms = [ArmRows.of(setup, log, k, rows, refs.twists[:, k]) for k in range(count)]
    accelerations = [a.task_acceleration(qd, t) for a, qd in zip(arms, log.qd, strict=True)]
    ee_twists = np.stack([a.error for a in arms], axis=1) + refs.twists  # J_k q̇_k
    h = s.physics_dt
    out: dict[str, FloatArray] = {"leader": arms[0].kinetic.copy()}
    out["followers"] = np.sum([w * a.kinetic for w, a in zip(weights[1:], arms[1:], strict=True)],
                              axis=0, initial=0.0)  # fmt: skip
    power: dict[str, FloatArray] = {}
    power["D"] = -np.sum([np.einsum("ti,i,ti->t", a.error, law, a.error)
                          for a, law in zip(arms, laws, strict=True)], axis=0)  # fmt: skip
    e1, targets = np.full((t.size, 6), np.nan), np.full((t.size, 3, 3), np.nan)
    if rows.size:
        pose, target = arms[0].pose[rows], refs.leader_target[rows]
        e1[rows, :3] = target[:, :3, 3] - pose[:, :3, 3]
        e1[rows, 3:] = rotation_logs(np.einsum("tij,tkj->tik", target[:, :3, :3], pose[:, :3, :3]))
        targets[rows] = target[:, :3, :3]
    out["leader"] += 0.5 * np.einsum("ti,i,ti->t", e1, kp, e1)
    power["W"] = model_work(setup, log, arms, refs, weights, rows)
    power["W"] += compiled_work(setup, log, arms, weights, rows)  # the scene as compiled
    parts = {"model": power["W"].copy()}
    parts["offset"], parts["friction"] = unmodelled_work(setup, log, controller, arms, weights)
    power["W"] = power["W"] + parts["offset"] + parts["friction"]
    wrench = np.stack(log.wrench, axis=1)
    power["S"] = np.sum(  # the laws' reading less the truth: eq 4's k_f (F_k − F_h,k) term
        [gains.kf * weights[k] * np.einsum("ti,ti->t", arms[k].error, wrench[:, k] - true[:, k])
         for k in range(1, count)], axis=0, initial=0.0,
    )  # fmt: skip
    mass, inertia = compiled_object(setup)  # the plant's: the scene as MuJoCo compiled it
    # the plant's centre of mass: the object body's origin moved by the compiled scene's
    # digits, and the true twist there
    offset_c = compiled_centre(setup)
    centre = log.true_object_position + offset_c
    twists = np.full((t.size, 6), np.nan)
    twists[rows] = log.true_object_twist[rows]
    twists[:, :3] += np.cross(twists[:, 3:], offset_c)
    lever = centre - points[:, 0]  # from the leader's grasp to the centre of mass
    error_y = twists.copy()  # the object's twist less the reference's at its centre
    error_y[:, :3] -= refs.object_velocity + np.cross(refs.object_rotation, lever)
    error_y[:, 3:] -= refs.object_rotation
    out["object"] = 0.5 * (
        mass * np.einsum("ti,ti->t", error_y[:, :3], error_y[:, :3])
        + np.einsum("ti,ij,tj->t", error_y[:, 3:], inertia, error_y[:, 3:])
    )
    power["L"] = np.einsum("ti,ti->t", error_y, imbalance(mass, inertia, refs, held,
                                                           points, centre))  # fmt: skip
    ef = true - held
    out["springs"] = 0.5 * np.einsum("tki,i,tki->t", ef, ks_inv, ef)
    handles = at_grasps(twists, points - centre[:, None])  # the object's twist at each grasp
    parts["reading"] = power["S"].copy()
    power["S"] += turn_work(setup, ef, true, ee_twists, rates)
    ee_origins = np.stack([a.pose[:, :3, 3] for a in arms], axis=1)
    power["S"] += weld_work(ef, rates, handles, ee_twists, points - ee_origins)
    grasp_twist = at_grasps(  # G_kᵀ ẏ_d at the true grasp points
        np.c_[refs.object_velocity, refs.object_rotation], points - points[:, :1]
    )
    ref_rows = (grasp_twist - refs.twists) / ks_inv
    power["R"] = np.einsum("tki,i,tki->t", ef, ks_inv, ref_rows - rate_on_rows(held, t, rows))
    momenta = np.stack([w * a.momentum for w, a in zip(weights, arms, strict=True)], axis=1)
    power["A"] = np.einsum(
        "tki,tki->t", momenta, refs.accelerations - rate_on_rows(refs.twists, t, rows)
    )
    power["P"] = np.full(t.shape, np.nan)
    if rows.size > 1:
        power["P"][rows] = target_power(
            t[rows], refs.leader_target[rows, :3, 3], targets[rows], kp * e1[rows],
            refs.twists[rows, 0],
        )  # fmt: skip
    jitter = jitter_work(t, arms, weights)
    steps = (  # the discretisation's first-order terms of each step
        hold_work(t, log.tau, arms, weights),
        update_work(t, kp * e1, accelerations[0], h),
        # the wrist springs, between the end-effector and the object's point at the grasp
        update_work(t, ef, np.stack(accelerations, axis=1) - step_rate(handles, t), h),
        frozen_work(t, weights[None, :, None] * (ee_twists - refs.twists) - (handles - grasp_twist),
                     true, h),
        jitter[0],
    )  # fmt: skip
    # the wrist dampers on the step's own change of δ̇: exact for the springs' quadratic
    # term, not a first-order estimate, so no share of the allowance
    dampers = damper_work(setup, ef, ks_inv, rates, t)
    value = out["leader"] + out["followers"] + out["object"] + out["springs"]
    bound = np.sum([power[k] for k in ("D", "L", "R", "P", "W", "A", "S")], axis=0)
    offset = np.sum(  # D's first-order sensitivity to the integrator's velocity offset
        [h * np.abs(np.einsum("ti,i,ti->t", a.error, law, acc))
         for a, law, acc in zip(arms, laws, accelerations, strict=True)], axis=0,
    )  # fmt: skip
    return TrackingEnergy(
        V=value, terms=out, dissipation=power["D"], load_balance=power["L"],
        reference=power["R"], target=power["P"], model=power["W"], acceleration=power["A"],
        sensing=power["S"], hold=np.sum(steps, axis=0) + dampers,
        allowance=step_allowance(bound, *steps[:-1], jitter[1], offset),
        parts={**parts, "jitter": jitter[0]},
    )  # fmt: skip


def unmodelled_work(
    setup: CarrySetup, log: CarryLog, controller: CarryMotion, arms: list[ArmRows],
    weights: FloatArray,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Two torques the laws and the model error's Δτ leave out [W] (T,) each, added to W:
    the joint-torque offset the controller adds from the grasp on
    (:mod:`tandem.control.torque_offset`: ``Σ_k w_k ξ_kᵀ τ_off,k``, ramped in as it is),
    and the plant's joint friction beyond the models' (``[model_error]``): its viscous
    part d exactly, ``−d Σ_k w_k ξ_kᵀ q̇_k``, and its Coulomb part c, which the log does
    not hold, at its bound: ``|τ_f,i| ≤ c`` on each joint, so its work
    ``Σ_k w_k ξ_kᵀ τ_f,k ≤ c Σ_k w_k Σ_i |ξ_k,i|`` (zero without friction)."""
    from tandem.control.torque_offset import RAMP_TIME

    t = log.t
    offset_power, friction = np.zeros(t.shape), np.zeros(t.shape)
    found = getattr(controller, "torque_offset", None)
    offsets = None if found is None else found.offsets
    share = np.clip((t - setup.plan.close_time) / RAMP_TIME, 0.0, 1.0)
    error = setup.scenario.model_error
    for k, (w, arm) in enumerate(zip(weights, arms, strict=True)):
        if offsets is not None:
            offset_power += w * share * (arm.xi @ offsets[k])
        viscous = np.einsum("ti,ti->t", arm.xi, log.qd[k])
        friction += w * (error.joint_coulomb * np.abs(arm.xi).sum(axis=1)
                         - error.joint_viscous * viscous)  # fmt: skip
    return offset_power, friction


def certificate_summary(
    energy: TrackingEnergy, t: FloatArray, counted: np.ndarray, path_end: float
) -> tuple[dict[str, Any], list[str]]:
    """The summary keys of the certificate in motion and its failure, if any: the worst
    excess of the measured V̇ over its bound [W] on the counted steps (both rows counted),
    when and in which phase (``"path"`` before the path ends, ``"hold"`` after), and the
    first counted step whose excess is positive (null when none is): where a carry left
    its certificate, which the worst excess of a diverging run comes long after."""
    excess = energy.excess(t)
    mask = np.asarray(counted, dtype=bool).copy()
    mask[:-1] &= counted[1:]
    mask[-2:] = False  # the log's last row holds the final state's own truth, no step's
    summary: dict[str, Any] = unchecked_summary()
    if not mask.any():
        return summary, []
    picked = np.where(mask, excess, -np.inf)
    picked = np.where(np.isnan(picked), np.inf, picked)
    j = int(np.argmax(picked))
    phase = _phase(float(t[j]), path_end)
    value = float(excess[j])
    above = np.flatnonzero(picked > 0.0)
    first = float(t[above[0]]) if above.size else None
    measured = (energy.V[j + 1] - energy.V[j]) / (t[j + 1] - t[j])
    bound_terms = {
        "D": energy.dissipation, "L": energy.load_balance, "R": energy.reference,
        "P": energy.target, "W": energy.model, "A": energy.acceleration, "S": energy.sensing,
        "H": energy.hold, **energy.parts,
    }  # fmt: skip
    step = np.r_[np.diff(t), 0.0]
    summary.update(
        certificate_work={
            name: float(np.sum((term * step)[mask])) for name, term in bound_terms.items()
        },
        max_Vdot_excess=_finite(value),
        max_Vdot_excess_t=float(t[j]),
        max_Vdot_excess_phase=phase,
        max_Vdot_excess_measured=_finite(float(measured)),
        max_Vdot_excess_bound=_finite(float(energy.step_bound()[j])),
        max_Vdot_excess_allowance=_finite(float(energy.allowance[j])),
        Vdot_within_certificate=bool(value <= 0.0),
        max_tracking_V=_finite(float(np.nanmax(energy.V[mask]))),
        first_Vdot_excess_t=first,
        first_Vdot_excess_phase=None if first is None else _phase(first, path_end),
    )
    failures = []
    if first is not None:
        failures.append(
            f"V̇ above its certificate in the carry from t = {first:.4g} s "
            f"({summary['first_Vdot_excess_phase']}), by at most {value:.3g} W (measured "
            f"{measured:.3g} W, bound {energy.step_bound()[j]:.3g} W, allowance "
            f"{energy.allowance[j]:.3g} W; t = {t[j]:.4g} s, {phase})"
        )
    return summary, failures


WORK_KEYS = ("D", "L", "R", "P", "W", "A", "S", "H", "model", "offset", "friction", "reading",
             "jitter")  # fmt: skip
"""The keys of the summary's ``certificate_work``: the bound's terms, then the parts."""


def unchecked_summary() -> dict[str, Any]:
    """The certificate's summary keys where it is not checked: null, ``certificate_work``'s
    values null."""
    return {**dict.fromkeys(VDOT_KEYS), "certificate_work": dict.fromkeys(WORK_KEYS)}


VDOT_KEYS = (
    "max_Vdot_excess", "max_Vdot_excess_t", "max_Vdot_excess_phase", "max_Vdot_excess_measured",
    "max_Vdot_excess_bound", "max_Vdot_excess_allowance", "Vdot_within_certificate",
    "max_tracking_V", "first_Vdot_excess_t", "first_Vdot_excess_phase", "certificate_work",
)  # fmt: skip
"""The summary keys :func:`certificate_summary` adds."""


def _phase(t: float, path_end: float) -> str:
    """``"path"`` before the path's end [s], ``"hold"`` after."""
    return "path" if t < path_end else "hold"


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
