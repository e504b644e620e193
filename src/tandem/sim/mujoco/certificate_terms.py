"""The terms of the tracking certificate along a MuJoCo carry, on every row at once: the
controller's references, each arm's task-space errors and kinetic terms, the object's
twist, the bound's power terms and the discretisation's first-order terms of each step
(:mod:`tandem.sim.mujoco.certificate` puts them together; docs/stability.md derives
them). Privileged: everything here is the plant's truth, for a monitor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_motion import feedforward_torques
from tandem.control.carry_references import references_many
from tandem.control.identification import GRAVITY_WORLD
from tandem.control.path import rotation_log
from tandem.robots.terms import ControlTerms

if TYPE_CHECKING:
    from tandem.control.carry_motion import CarryMotion
    from tandem.sim.mujoco.loop import CarryLog
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = [
    "ArmRows",
    "References",
    "arm_terms",
    "at_grasps",
    "frozen_work",
    "hold_work",
    "imbalance",
    "jitter_work",
    "model_torque_error",
    "model_work",
    "rate_on_rows",
    "references_on_rows",
    "rotation_logs",
    "step_rate",
    "target_power",
    "to_row_state",
    "update_work",
]


def arm_terms(arm: Any, chain: Any, q: FloatArray, qd: FloatArray) -> ControlTerms:
    """An arm's ``D, C q̇ + G, G, J`` and pose (fresh arrays) from its C chain or model."""
    if chain is not None:
        values = chain(q, qd)
        if values is not None:
            return ControlTerms(*(np.array(v, dtype=float) for v in values))
    return arm.control_terms(q, qd)


def at_grasps(twist: FloatArray, levers: FloatArray) -> FloatArray:
    """A rigid body's twist (T, 6), or each arm's own (T, N, 6), moved to points at
    ``levers`` (T, N, 3) from where it is given: ``[v + ω × r; ω]`` (T, N, 6)."""
    given = twist[:, None] if twist.ndim == 2 else twist
    out = np.empty((*levers.shape[:2], 6))
    out[..., :3] = given[..., :3] + np.cross(given[..., 3:], levers)
    out[..., 3:] = given[..., 3:]
    return out


def imbalance(
    mass: float,
    inertia: FloatArray,
    refs: References,
    held: FloatArray,
    points: FloatArray,
    centre: FloatArray,
) -> FloatArray:
    """δ of L (T, 6): ``[m (g − a_d) − Σ_k F_h,k; −Σ_k ((p_k − c) × F_h,k + M_h,k) − I α_d]``
    at the object's centre, with the reference's acceleration at it."""
    alpha = refs.object_acceleration
    lever = centre - points[:, 0]
    delta = np.empty((centre.shape[0], 6))
    delta[:, :3] = mass * (GRAVITY_WORLD - alpha[:, :3] - np.cross(alpha[:, 3:], lever))
    delta[:, :3] -= held[:, :, :3].sum(axis=1)
    delta[:, 3:] = -np.cross(points - centre[:, None], held[:, :, :3]).sum(axis=1)
    delta[:, 3:] -= held[:, :, 3:].sum(axis=1) + alpha[:, 3:] @ inertia.T
    return delta


def update_work(t: FloatArray, push: FloatArray, acceleration: FloatArray, h: float) -> FloatArray:
    """Q_j [W] of each step j → j+1 (row j): the semi-implicit integrator's position update.

    MuJoCo moves a position by ``h v_n+1`` in a physics step of ``h`` [s] (the velocity at
    the step's end), where the trapezoid of the bound assumes the step's mean velocity:
    the leader's end-effector advances by ``½ h² J_1 q̈_1`` more than the trapezoid says,
    against the pose spring's force ``K_p e1`` (``push``, (T, 6)), so the step's mean V̇ is
    the trapezoid plus ``−½ h (K_p ē1)ᵀ J_1 q̈_1`` to first order in h, ``acceleration``
    the step's ``J_1 q̈_1`` (T, 6). Its mean over a control period of several physics
    steps is the same expression.

    The wrist springs' two ends move the same way: with ``push`` the springs' ``e_f,k``
    (T, N, 6; the gradient of ``½ e_f,kᵀ K_s⁻¹ e_f,k`` in the deflection) and
    ``acceleration`` each arm's ``J_k q̈_k`` less the step's acceleration ``a_k`` of the
    object's point at grasp k (T, N, 6), the step holds ``−½ h Σ_k ē_f,kᵀ (J_k q̈_k − a_k)``
    more: the end-effector's advance shortens the deflection, the object's lengthens it."""
    out = np.full(t.shape, np.nan)
    if t.size > 1:
        mean = 0.5 * (push[:-1] + push[1:])
        work = (mean * acceleration[:-1]).reshape(t.size - 1, -1).sum(axis=1)
        out[:-1] = -0.5 * h * work
    return out


def frozen_work(t: FloatArray, errors: FloatArray, true: FloatArray, h: float) -> FloatArray:
    """F_j [W] of each step j → j+1 (row j): the wrist wrenches held over a physics step.

    The integrator applies each grasp's wrench ``F_k`` as it is at the start of a physics
    step of ``h`` [s]; the trapezoid takes it as moving with the step. The wrench works on
    arm k's weighted error ``w_k ė_k`` and, reacting, on the object's error at the grasp
    (``errors`` = ``w_k ė_k − ė_y,k``, (T, N, 6)), so the step's mean V̇ is the trapezoid
    plus ``−½ h Σ_k (w_k ė_k − ė_y,k)ᵀ Ḟ_k`` to first order in h (``true`` (T, N, 6) the
    true wrenches, Ḟ_k their step's difference)."""
    out = np.full(t.shape, np.nan)
    if t.size > 1:
        mean = 0.5 * (errors[:-1] + errors[1:])
        out[:-1] = -0.5 * h * np.einsum("tki,tki->t", mean, step_rate(true, t)[:-1])
    return out


class References(NamedTuple):
    """:meth:`~tandem.control.carry_motion.CarryMotion.references` on every row (T, …),
    NaN outside the carry."""

    leader_target: FloatArray  # (T, 4, 4)
    twists: FloatArray  # (T, N, 6)
    accelerations: FloatArray  # (T, N, 6)
    object_velocity: FloatArray  # (T, 3)
    object_rotation: FloatArray  # (T, 3)
    object_acceleration: FloatArray  # (T, 6)


def references_on_rows(
    controller: CarryMotion,
    t: FloatArray,
    rows: np.ndarray,
    held: FloatArray,
    offsets: FloatArray,
    count: int,
) -> References:
    """:func:`~tandem.control.carry_references.references_many` on the carry's rows."""
    shapes = ((4, 4), (count, 6), (count, 6), (3,), (3,), (6,))
    out = References(*(np.full((t.size, *shape), np.nan) for shape in shapes))
    if rows.size:
        refs = references_many(controller, t[rows], held[rows], offsets[rows])
        for column, value in zip(out, refs[:6], strict=True):
            column[rows] = value
    return out


@dataclass(frozen=True)
class ArmRows:
    """One arm's task-space terms on the carry's rows (T, …; NaN elsewhere), the plant's:
    ``error`` ė_k = J q̇ − ẋ_r,k (6), ``momentum`` Λ ė_k (6), ``xi`` J̄ ė_k (n),
    ``kinetic`` ½ ė_kᵀ Λ ė_k [J], ``pose`` (4×4), and the arm's plant terms per row."""

    error: FloatArray
    momentum: FloatArray
    xi: FloatArray
    kinetic: FloatArray
    pose: FloatArray
    terms: list[ControlTerms | None]
    push: FloatArray
    jacobian: FloatArray

    @classmethod
    def of(
        cls, setup: CarrySetup, log: CarryLog, k: int, rows: np.ndarray, twist: FloatArray
    ) -> ArmRows:
        arm = setup.scene.arms[k]
        chain = arm.chain_terms()
        q, qd = log.q[k], log.qd[k]
        size, n = log.t.size, q.shape[1]
        terms: list[ControlTerms | None] = [None] * size
        jac, mass = np.zeros((rows.size, 6, n)), np.zeros((rows.size, n, n))
        pose = np.full((size, 4, 4), np.nan)
        for i, j in enumerate(rows):
            terms[j] = found = arm_terms(arm, chain, q[j], qd[j])
            jac[i], mass[i], pose[j] = found.jacobian, found.mass, found.ee_pose
        error, momentum = np.full((size, 6), np.nan), np.full((size, 6), np.nan)
        xi = np.full((size, n), np.nan)
        if rows.size:
            x = np.linalg.solve(mass, np.swapaxes(jac, 1, 2))  # M⁻¹ Jᵀ (R, n, 6)
            error[rows] = np.einsum("rij,rj->ri", jac, qd[rows]) - twist[rows]
            momentum[rows] = np.linalg.solve(jac @ x, error[rows][..., None])[..., 0]
            xi[rows] = np.einsum("rij,rj->ri", x, momentum[rows])
        push = np.full((size, n), np.nan)
        if rows.size:
            push[rows] = np.einsum("rji,rj->ri", jac, momentum[rows])  # Jᵀ Λ ė = M ξ
        kinetic = 0.5 * np.einsum("ti,ti->t", error, momentum)
        jacobians = np.full((size, 6, n), np.nan)
        jacobians[rows] = jac
        return cls(error, momentum, xi, kinetic, pose, terms, push, jacobians)

    def task_acceleration(self, qd: FloatArray, t: FloatArray) -> FloatArray:
        """``J q̈`` of each step j → j+1 (row j; (T, 6)), ``q̈ = (q̇_j+1 − q̇_j)/Δt`` (the
        step's acceleration) through the step's mean Jacobian (no ``J̇ q̇``)."""
        out = np.full((t.size, 6), np.nan)
        if t.size > 1:
            mean = 0.5 * (self.jacobian[:-1] + self.jacobian[1:])
            out[:-1] = np.einsum("tij,tj->ti", mean, step_rate(qd, t)[:-1])
        return out


def hold_work(
    t: FloatArray, torques: list[FloatArray], arms: list[ArmRows], weights: FloatArray
) -> FloatArray:
    """H_j [W] of each step j → j+1 (row j): the zero-order hold's work. The plant holds
    τ_j over the step where the laws would move with the state to τ_j+1, so the step's
    mean V̇ is the trapezoid of the bound plus ``−½ Σ_k w_k ξ̄_kᵀ (τ_k,j+1 − τ_k,j)``
    (ξ̄ the step's mean of ξ_k = J̄_k ė_k), to second order in the step."""
    out = np.full(t.shape, np.nan)
    if t.size < 2:
        return out
    out[:-1] = 0.0
    for w, arm, tau in zip(weights, arms, torques, strict=True):
        mean = 0.5 * (arm.xi[:-1] + arm.xi[1:])
        out[:-1] -= 0.5 * w * np.einsum("ti,ti->t", mean, np.diff(tau, axis=0))
    return out


def model_work(
    setup: CarrySetup,
    log: CarryLog,
    arms: list[ArmRows],
    refs: References,
    weights: FloatArray,
    rows: np.ndarray,
) -> FloatArray:
    """W = Σ_k w_k ξ_kᵀ Δτ_k [W] on the carry's rows (zero when the controller's model is
    the plant's; see :func:`model_torque_error`; the compiled scene's own share is
    :func:`tandem.sim.mujoco.certificate_plant.compiled_work`)."""
    plant_arms, model_arms = setup.scene.arms, setup.controller_arms
    out = np.full(log.t.shape, np.nan)
    out[rows] = 0.0
    if all(a is b for a, b in zip(plant_arms, model_arms, strict=True)):
        return out
    feedforward = setup.gains.feedforward
    for k, (plant_arm, model_arm) in enumerate(zip(plant_arms, model_arms, strict=True)):
        chain = model_arm.chain_terms()
        for j in rows:
            q, qd = log.q[k][j], log.qd[k][j]
            model = arm_terms(model_arm, chain, q, qd)
            acc = refs.accelerations[j, k] if feedforward else None
            plant = arms[k].terms[j]
            assert plant is not None
            tau = model_torque_error(plant, model, acc, q, qd, (model_arm, plant_arm))
            out[j] += weights[k] * float(arms[k].xi[j] @ tau)
    return out


def rotation_logs(rotations: FloatArray) -> FloatArray:
    """:func:`~tandem.control.path.rotation_log` of a stack of rotations (R, 3, 3) → (R, 3)
    (vectorised; the scalar formula near a half turn)."""
    r = rotations
    axis2 = np.stack(
        (r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]), axis=1
    )
    cos_angle = np.clip(0.5 * (np.trace(r, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    angle = np.arccos(cos_angle)
    small = cos_angle > 1.0 - 1e-12
    scale = np.where(small, 0.5, angle / (2.0 * np.sin(np.where(small, 1.0, angle))))
    out = scale[:, None] * axis2
    for i in np.flatnonzero(cos_angle <= -0.99):
        out[i] = rotation_log(r[i])
    return out


def jitter_work(
    t: FloatArray, arms: list[ArmRows], weights: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """N_j [W] of each step j → j+1 (row j), and the bound N̄_j ≥ |N_j| the allowance takes:
    the zero-order hold's remainder where the torques jump from one step to the next by
    more than the state moves them (the wrist readings' white noise through eq 4's
    ``k_f F̃``). With the step's task-space acceleration ``a_j = (ė_j+1 − ė_j)/Δt``
    constant over it, the kinetic term of V changes by ``Δt ½ (ė_j + ė_j+1)ᵀ Λ a_j``,
    which the trapezoid of the rows' powers with the hold's work H gives less
    ``¼ Δt a_jᵀ Λ (a_j − a_j+1)``::

        N_j = ¼ Σ_k w_k Δė_k,jᵀ (Δp_k,j − Δp_k,j+1) / Δt,    p_k = Λ_k ė_k

    (Λ's own change over a step is of the next order). For smooth torques it is of
    second order in the step; under noise its mean is the noise's heating,
    ``¼ Δt Σ_k w_k E[a_kᵀ Λ_k a_k] ≥ 0``, of the order σ² (docs/stability.md). Its
    remainder scales with the jumps themselves, not with their product, which two
    near-equal or crossed jumps can cancel: the allowance takes it at
    ``N̄_j = ¼ Σ_k w_k |Δė_k,j| |Δp_k,j − Δp_k,j+1| / Δt`` (Cauchy–Schwarz)."""
    out, bound = np.full(t.shape, np.nan), np.full(t.shape, np.nan)
    if t.size < 3:
        return out, bound
    out[:-1] = bound[:-1] = 0.0
    step = np.diff(t)
    for w, arm in zip(weights, arms, strict=True):
        rate, push = np.diff(arm.error, axis=0), np.diff(arm.momentum, axis=0)
        change = push[:-1] - push[1:]
        out[:-2] += 0.25 * w * np.einsum("ti,ti->t", rate[:-1], change) / step[:-1]
        bound[:-2] += (0.25 * w * np.linalg.norm(rate[:-1], axis=1)
                       * np.linalg.norm(change, axis=1) / step[:-1])  # fmt: skip
    return out, bound


def step_rate(values: FloatArray, t: FloatArray) -> FloatArray:
    """Each step's rate of ``values`` (T, …): row j holds ``(x_j+1 − x_j)/Δt`` (NaN at
    the last row)."""
    out = np.full(values.shape, np.nan)
    if t.size > 1:
        out[:-1] = np.diff(values, axis=0) / np.diff(t).reshape(-1, *([1] * (values.ndim - 1)))
    return out


def rate_on_rows(values: FloatArray, t: FloatArray, rows: np.ndarray) -> FloatArray:
    """The time derivative of ``values`` (T, …) on the carry's rows (central differences
    inside, second-order one-sided at the ends where three rows allow), NaN elsewhere."""
    out = np.full(values.shape, np.nan)
    if rows.size > 1:
        if rows.size > 2:
            out[rows] = np.gradient(values[rows], t[rows], axis=0, edge_order=2)
        else:
            out[rows] = np.gradient(values[rows], t[rows], axis=0)
    return out


def to_row_state(values: FloatArray, rows: np.ndarray, fraction: float) -> FloatArray:
    """Values (T, …) logged ``fraction`` of a row's period after its state (the period's
    last physics step, with several per period), moved back to the row's state on the
    carry's rows: ``x_j − fraction (x_j − x_j−1)`` (the next step's difference at the
    carry's first row); unchanged for ``fraction`` 0, and at the log's last row, whose
    truth is its own state's (no period follows it)."""
    if not fraction > 0.0 or rows.size < 2:
        return values
    out = values.copy()
    steps = np.diff(values[rows], axis=0)
    moved = rows[1:] if rows[-1] < values.shape[0] - 1 else rows[1:-1]
    out[moved] -= fraction * steps[: moved.size]
    out[rows[0]] -= fraction * steps[0]
    return out


def target_power(
    t: FloatArray,
    positions: FloatArray,
    rotations: FloatArray,
    push: FloatArray,
    twist: FloatArray,
) -> FloatArray:
    """P = (K_p e1)ᵀ (ẋ1d − ẋ_r,1) [W] on consecutive rows: the target's own twist ẋ1d by
    central differences of its poses (``log(R_j+1 R_j−1ᵀ)`` for the rotation; one-sided
    at the ends), ``rotations`` (R, 3, 3)."""
    rate = np.empty((t.size, 6))
    rate[:, :3] = np.gradient(positions, t, axis=0)
    index = np.arange(t.size)
    before, after = np.maximum(index - 1, 0), np.minimum(index + 1, t.size - 1)
    turns = np.einsum("tij,tkj->tik", rotations[after], rotations[before])
    rate[:, 3:] = rotation_logs(turns) / (t[after] - t[before])[:, None]
    return np.einsum("ti,ti->t", push, rate - twist)


def model_torque_error(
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
