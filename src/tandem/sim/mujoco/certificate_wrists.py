"""The wrists' terms of the tracking certificate along a MuJoCo carry, on every row at
once: a wrist is a spring and a damper between the flange and the gripper (a ball joint's
torsional spring and three slides), and the gripper holds the object through its grasp.
The bound takes the dampers' share of the springs' rate on each step's own change of the
deflection rate, the torsional springs' turn with the end-effector that carries them, and
the grasps' give (docs/stability.md, *The wrist dampers*, *The wrists' turn*, *The grasps'
give*). Privileged: the plant's truth, for a monitor."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tandem._checks import FloatArray
from tandem.sim.mujoco.certificate_terms import at_grasps, step_rate

if TYPE_CHECKING:
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = ["damper_work", "turn_work", "weld_work"]


def damper_work(
    setup: CarrySetup,
    ef: FloatArray,
    ks_inv: FloatArray,
    relative: FloatArray,
    t: FloatArray,
) -> FloatArray:
    """The wrist dampers' term [W] of each step j → j+1 (row j): ``F_k`` is the spring's
    and the damper's wrench, ``K_s δ_k + B_s δ̇_k``, so ``e_f,k`` moves by ``B_s Δδ̇_k``
    besides the spring's part, and the springs' term ``½ e_f,kᵀ K_s⁻¹ e_f,k`` by
    ``ē_f,kᵀ K_s⁻¹ B_s Δδ̇_k`` over the step (ē_f,k the step's mean; exact for the
    quadratic term): ``Σ_k ē_f,kᵀ K_s⁻¹ B_s (δ̇_k,j+1 − δ̇_k,j)/Δt``. ``relative``
    (T, N, 6) is δ̇_k, the wrist's own deflection rate (the plant's ``true_wrist_rate``:
    the gripper's twist less its flange's, the rate the dampers act on). The step's own
    difference, not a trapezoid of the rows' rates: under the readings' noise δ̇_k jumps
    at every step, and a central difference at the rows spreads each jump over its
    neighbours (an error of the order ``e_f,k`` times the jump, which a steady force
    error, a model error's, makes first order in the noise)."""
    damping = np.array(
        [np.r_[np.full(3, g.compliance.damping), np.full(3, g.compliance.torsional_damping)]
         for g in setup.scene.grasps]
    )  # fmt: skip
    out = np.full(t.shape, np.nan)
    if t.size > 1:
        mean = 0.5 * (ef[:-1] + ef[1:])
        rate = step_rate(relative, t)[:-1]
        out[:-1] = np.einsum("tki,i,ki,tki->t", mean, ks_inv, damping, rate)
    return out


def turn_work(
    setup: CarrySetup,
    ef: FloatArray,
    true: FloatArray,
    ee_twists: FloatArray,
    relative: FloatArray,
) -> FloatArray:
    """The torsional springs' turn [W] of each row: a wrist's moment is its ball joint's,
    ``M_k = k_r θ_k + b_r ω_rel,k`` with ``θ_k`` the handle's rotation from the flange,
    carried in the end-effector's frame, so in the world its spring part
    ``M_s,k = k_r θ_k`` turns with the end-effector, and ``θ_k`` moves with the relative
    spin through SO(3)'s left Jacobian (``θ̇ = J_l⁻¹(θ) ω_rel``)::

        Ṁ_s,k = k_r ω_rel,k + ω_EE,k × M_s,k − ½ M_s,k × ω_rel,k
                + c(θ) k_r⁻¹ M_s,k × (M_s,k × ω_rel,k),   c = 1/θ² − (1 + cos θ)/(2θ sin θ)

    where the bound's other terms take ``k_r ω_rel,k`` alone (R and the kinetic cross
    terms; the damper's ``b_r ω̇_rel,k`` is :func:`damper_work`'s). V̇ then holds
    ``Σ_k k_r⁻¹ e_m,kᵀ (Ṁ_s,k − k_r ω_rel,k)`` more (``e_m,k`` the moment's part of
    ``e_f,k``). The force's part has no such term: its spring's end moves with the
    flange's turn too, ``ω_EE × R δ``, and the two cancel. ``true`` (T, N, 6) the true
    wrenches, ``ee_twists`` (T, N, 6) ``J_k q̇_k``, ``relative`` (T, N, 6) the handles'
    twists less the end-effector's."""
    stiffness = np.array([g.compliance.torsional_stiffness for g in setup.scene.grasps])
    damping = np.array([g.compliance.torsional_damping for g in setup.scene.grasps])
    spin = relative[..., 3:]
    spring = true[..., 3:] - damping[None, :, None] * spin  # M_s,k = k_r θ_k
    angle = np.linalg.norm(spring, axis=-1) / stiffness[None, :]
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    factor = np.where(
        small, 1.0 / 12.0, 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe))
    )
    turn = np.cross(ee_twists[..., 3:], spring) - 0.5 * np.cross(spring, spin)
    turn += (factor / stiffness[None, :])[..., None] * np.cross(spring, np.cross(spring, spin))
    return np.einsum("tki,tki->t", ef[..., 3:] / stiffness[None, :, None], turn)


def weld_work(
    ef: FloatArray,
    relative: FloatArray,
    handles: FloatArray,
    ee_twists: FloatArray,
    levers: FloatArray,
) -> FloatArray:
    """The grasps' give [W] of each row: a wrist's spring and damper act between the
    flange and the gripper, whose twist is the object's at the grasp only to within the
    grasp's own compliance (a weld is a soft constraint, its time constant twice the
    physics step; a friction grasp's pads). The deflection rate is the gripper's twist
    less the flange's (``relative``, the plant's δ̇_k), where the kinetic cross terms of
    the bound take the object's twist at the grasp (``handles``) less the flange's
    (``ee_twists`` ``J_k q̇_k`` at the end-effector's origin, moved to the grasp point by
    ``levers``, the grasp point less that origin (T, N, 3)), so V̇ holds
    ``Σ_k e_f,kᵀ (δ̇_k − (ẏ_k − ẋ_flange,k))`` more: the spring's error on the grasp's give
    rate."""
    flange = at_grasps(ee_twists, levers)
    give = relative - (handles - flange)
    return np.einsum("tki,tki->t", ef, give)
