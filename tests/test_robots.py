"""tandem.robots: eq 1 and eq 2 against finite differences, identities and MuJoCo."""

from __future__ import annotations

import pickle
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import (
    InputError,
    ModelError,
    ModelNotFoundError,
    NonFiniteError,
    ShapeError,
    UnknownFrameError,
)
from tandem.robots import ArmModel, from_urdf, load, opspace
from tandem.robots.mjcf import EE_SITE, mujoco_model

NAMES = ("panda", "ur5", "planar2")
ARMS = {name: load(name) for name in NAMES}
PROPS = settings(max_examples=25, deadline=None)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    quat = rng.standard_normal(4)
    quat /= np.linalg.norm(quat)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    return rot.reshape(3, 3)


def _random_base(rng: np.random.Generator) -> np.ndarray:
    base = np.eye(4)
    base[:3, :3] = _rotation(rng)
    base[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    return base


def _state(arm: ArmModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return arm.random_configuration(rng), rng.uniform(-2.0, 2.0, arm.nv)


arm_and_seed = st.tuples(st.sampled_from(NAMES), st.integers(0, 2**31 - 1))


@PROPS
@given(arm_and_seed)
def test_mass_matrix_is_symmetric_positive_definite(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    mass = arm.dynamics(q, qd).mass
    np.testing.assert_allclose(mass, mass.T, atol=1e-12)
    assert np.linalg.eigvalsh(mass).min() > 0.0


@PROPS
@given(arm_and_seed)
def test_ddot_minus_2c_is_skew_symmetric(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    h = 1e-6
    mass_dot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
    skew = mass_dot - 2.0 * arm.dynamics(q, qd).coriolis
    scale = 1.0 + np.abs(mass_dot).max()
    np.testing.assert_allclose(skew + skew.T, 0.0, atol=1e-6 * scale)


def _rotation_log(rot: np.ndarray) -> np.ndarray:
    return np.array(pin.log3(rot))


@PROPS
@given(arm_and_seed)
def test_jacobian_matches_finite_differences_of_the_pose(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, _ = _state(arm, case[1])
    jac = arm.dynamics(q, np.zeros(arm.nv)).jacobian
    h = 1e-6
    numeric = np.zeros((6, arm.nv))
    for i in range(arm.nv):
        dq = np.zeros(arm.nv)
        dq[i] = h
        plus, minus = arm.ee_pose(q + dq), arm.ee_pose(q - dq)
        numeric[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        numeric[3:, i] = _rotation_log(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)
    np.testing.assert_allclose(jac, numeric, atol=1e-7)


@PROPS
@given(arm_and_seed)
def test_jacobian_dot_qd_matches_finite_differences(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    h = 1e-6
    numeric = (arm.jacobian(q + h * qd) - arm.jacobian(q - h * qd)) @ qd / (2 * h)
    np.testing.assert_allclose(arm.dynamics(q, qd).jacobian_dot_qd, numeric, atol=1e-6)


@PROPS
@given(arm_and_seed)
def test_gravity_is_the_gradient_of_the_potential_energy(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, _ = _state(arm, case[1])
    h = 1e-6
    grad = np.array(
        [
            (arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(arm.nv)
        ]
    )
    np.testing.assert_allclose(arm.dynamics(q, np.zeros(arm.nv)).gravity, grad, atol=1e-6)


@PROPS
@given(arm_and_seed)
def test_bias_is_coriolis_times_velocity_plus_gravity(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    dyn = arm.dynamics(q, qd)
    np.testing.assert_allclose(dyn.bias, dyn.coriolis @ qd + dyn.gravity, atol=1e-10)
    np.testing.assert_allclose(dyn.bias, arm.inverse_dynamics(q, qd, np.zeros(arm.nv)), atol=1e-9)
    np.testing.assert_allclose(2 * arm.kinetic_energy(q, qd), qd @ dyn.mass @ qd, rtol=1e-10)


@PROPS
@given(arm_and_seed)
def test_forward_dynamics_inverts_inverse_dynamics_with_an_ee_wrench(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    rng = np.random.default_rng(case[1] + 1)
    tau, wrench = rng.standard_normal(arm.nv), rng.standard_normal(6) * 5
    qdd = arm.forward_dynamics(q, qd, tau, ee_wrench=wrench)
    # eq 1: D q̈ + C q̇ + G = τ + Jᵀ F, F being the wrench on the end-effector.
    expected = tau + arm.jacobian(q).T @ wrench
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), expected, atol=1e-8)


def test_an_upward_push_on_the_hand_lifts_a_planar_arm() -> None:
    """The wrench convention: F is what the environment does to the end-effector."""
    arm = ARMS["planar2"]
    q = np.array([0.0, 0.0])
    tau = arm.gravity(q)  # hold still
    qdd = arm.forward_dynamics(q, np.zeros(2), tau, ee_wrench=[0, 0, 10.0, 0, 0, 0])
    ee_acc = arm.jacobian(q) @ qdd
    assert ee_acc[2] > 0.0


def test_planar2_matches_the_textbook_formulas() -> None:
    arm = ARMS["planar2"]
    l1 = l2 = 0.5
    m1 = m2 = 1.0
    r = 0.02
    inertia = m1 * l1**2 / 12 + m1 * r**2 / 4
    lc = 0.25
    rng = np.random.default_rng(7)
    for _ in range(10):
        q1, q2 = rng.uniform(-np.pi, np.pi, 2)
        pose = arm.ee_pose([q1, q2])
        np.testing.assert_allclose(
            pose[[0, 2], 3],
            [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l1 * np.sin(q1) + l2 * np.sin(q1 + q2)],
            atol=1e-12,
        )
        d11 = m1 * lc**2 + m2 * (l1**2 + lc**2 + 2 * l1 * lc * np.cos(q2)) + 2 * inertia
        d12 = m2 * (lc**2 + l1 * lc * np.cos(q2)) + inertia
        d22 = m2 * lc**2 + inertia
        np.testing.assert_allclose(arm.mass_matrix([q1, q2]), [[d11, d12], [d12, d22]], atol=1e-12)
        g = 9.81
        g1 = (m1 * lc + m2 * l1) * g * np.cos(q1) + m2 * lc * g * np.cos(q1 + q2)
        g2 = m2 * lc * g * np.cos(q1 + q2)
        np.testing.assert_allclose(arm.gravity([q1, q2]), [g1, g2], atol=1e-12)


# --- eq 2 ---------------------------------------------------------------------------


@PROPS
@given(arm_and_seed)
def test_opspace_identities(case: tuple[str, int]) -> None:
    arm = ARMS[case[0]]
    q, qd = _state(arm, case[1])
    ops = arm.opspace(q, qd)
    dyn = arm.dynamics(q, qd)
    rows = list(arm.task_rows)
    jac = dyn.jacobian[rows]
    sv = np.linalg.svd(jac, compute_uv=False)
    assert ops.sigma_min == pytest.approx(sv.min(), rel=1e-8, abs=1e-12)
    assert np.isfinite(ops.mass).all() and np.isfinite(ops.coriolis).all()
    if ops.singular:
        return
    lam_inv = jac @ np.linalg.solve(dyn.mass, jac.T)
    # an exact inverse is exact to rounding times the conditioning of J D⁻¹ Jᵀ
    tol = max(1e-9, 1e-14 * np.linalg.cond(lam_inv))
    np.testing.assert_allclose(ops.mass @ lam_inv, np.eye(len(rows)), atol=tol)
    np.testing.assert_allclose(jac @ ops.jacobian_inverse, np.eye(len(rows)), atol=tol)
    # N J̄ has the units and size of J̄ (large near a singularity): its zero is relative to it
    jbar_scale = max(1.0, float(np.abs(ops.jacobian_inverse).max()))
    np.testing.assert_allclose(ops.nullspace @ ops.jacobian_inverse, 0.0, atol=tol * jbar_scale)
    np.testing.assert_allclose(ops.nullspace @ ops.nullspace, ops.nullspace, atol=tol)
    scale = 1.0 + np.abs(ops.gravity).max()
    np.testing.assert_allclose(ops.gravity, ops.jacobian_inverse.T @ dyn.gravity, atol=tol * scale)


@PROPS
@given(st.sampled_from(("ur5", "planar2")), st.integers(0, 2**31 - 1))
def test_eq2_for_a_square_jacobian(name: str, seed: int) -> None:
    arm = ARMS[name]
    q, qd = _state(arm, seed)
    ops = arm.opspace(q, qd)
    if ops.singular:
        return
    if np.linalg.cond(arm.jacobian(q)[list(arm.task_rows)]) > 1e4:
        return  # too close to a singularity for the explicit J⁻¹ of eq 2 to be a reference
    dyn = arm.dynamics(q, qd)
    jac = dyn.jacobian[list(arm.task_rows)]
    jinv = np.linalg.inv(jac)
    h = 1e-6
    jdot = (arm.jacobian(q + h * qd) - arm.jacobian(q - h * qd))[list(arm.task_rows)] / (2 * h)
    mass_x = jinv.T @ dyn.mass @ jinv  # eq 2: D(x) = J⁻ᵀ D J⁻¹
    coriolis_x = jinv.T @ (dyn.coriolis - dyn.mass @ jinv @ jdot) @ jinv  # H(x, ẋ)
    scale = np.abs(mass_x).max()
    np.testing.assert_allclose(ops.mass, mass_x, atol=1e-7 * scale)
    np.testing.assert_allclose(ops.coriolis, coriolis_x, atol=1e-4 * (1 + np.abs(coriolis_x).max()))
    np.testing.assert_allclose(ops.gravity, jinv.T @ dyn.gravity, atol=1e-7 * scale * 10)
    xd = jac @ qd
    np.testing.assert_allclose(ops.coriolis_force, ops.coriolis @ xd, atol=1e-6 * (1 + scale))


def test_opspace_near_a_singularity_is_damped_and_finite() -> None:
    arm = ARMS["planar2"]
    for q2 in (0.0, 1e-9, 1e-7):  # the stretched-out arm is singular
        ops = arm.opspace([0.3, q2], [0.1, 0.2])
        assert ops.singular
        assert ops.sigma_min < 1e-6
        for field in (ops.mass, ops.coriolis, ops.jacobian_inverse, ops.nullspace):
            assert np.isfinite(field).all()
    ur5 = ARMS["ur5"]
    ops = ur5.opspace(np.zeros(6), np.zeros(6))  # the UR5's zero pose is singular
    assert ops.singular and np.isfinite(ops.mass).all()


def test_opspace_damping_grows_as_the_singularity_nears() -> None:
    arm = ARMS["planar2"]
    steps = (1e-3, 3e-5, 2e-5, 1e-5, 1e-6, 0.0)
    damping = [arm.opspace([0.3, q2], [0.0, 0.0]).damping for q2 in steps]
    assert damping == sorted(damping) and damping[0] == 0.0 and damping[-1] > 0.0
    assert len(set(damping)) > 3  # it grows smoothly, not in one step


def test_opspace_is_exact_eq2_on_random_states_of_every_robot() -> None:
    rng = np.random.default_rng(2024)
    for arm in ARMS.values():
        rows = list(arm.task_rows)
        for _ in range(300):
            q, qd = arm.random_configuration(rng), rng.uniform(-1, 1, arm.nv)
            ops = arm.opspace(q, qd)
            jac = arm.jacobian(q)[rows]
            lam_inv = jac @ np.linalg.solve(arm.mass_matrix(q), jac.T)
            if np.linalg.cond(lam_inv) > 1e10:  # too close to a singularity to invert exactly
                continue
            assert not ops.singular
            np.testing.assert_allclose(ops.mass @ lam_inv, np.eye(len(rows)), atol=1e-5)


def test_a_task_row_the_arm_cannot_move_is_damped_not_infinite() -> None:
    ops = ARMS["planar2"].opspace([0.3, 0.4], [0.0, 0.0], rows=(5,))  # rotation about z
    assert ops.singular and ops.sigma_min == 0.0
    assert np.isfinite(ops.mass).all() and ops.mass[0, 0] > 0.0


# --- MuJoCo cross-check ---------------------------------------------------------------


@settings(max_examples=10, deadline=None)
@given(arm_and_seed)
def test_mujoco_agrees_on_mass_bias_and_jacobian(case: tuple[str, int]) -> None:
    rng = np.random.default_rng(case[1])
    arm = load(case[0], base=_random_base(rng))
    for _ in range(3):
        q, qd = arm.random_configuration(rng), rng.uniform(-2, 2, arm.nv)
        _agrees_with_mujoco(arm, q, qd, atol=1e-8)


@settings(max_examples=10, deadline=None)
@given(arm_and_seed)
def test_mujoco_agrees_with_armature_and_damping(case: tuple[str, int]) -> None:
    """D includes the armature in both engines; MuJoCo's damped q̈ is ABA at τ − d q̇."""
    rng = np.random.default_rng(case[1])
    nv = ARMS[case[0]].nv
    armature, damping = rng.uniform(0.0, 0.5, nv), rng.uniform(0.0, 3.0, nv)
    arm = load(case[0], base=_random_base(rng), armature=armature, damping=damping)
    np.testing.assert_array_equal(arm.armature, armature)
    np.testing.assert_array_equal(arm.damping, damping)
    for _ in range(3):
        q, qd = arm.random_configuration(rng), rng.uniform(-2, 2, arm.nv)
        _agrees_with_mujoco(arm, q, qd, atol=1e-8, tau=rng.uniform(-5, 5, arm.nv))


def _agrees_with_mujoco(
    arm: ArmModel, q: np.ndarray, qd: np.ndarray, atol: float, tau: np.ndarray | None = None
) -> None:
    """MuJoCo, loading the same URDF, agrees on D, C q̇ + G, J and the pose, and its q̈
    under the torque ``tau`` (None: 0) and the joint damping is ABA's at τ − d q̇."""
    tau = np.zeros(arm.nv) if tau is None else tau
    model = mujoco_model(arm, geometry=False)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, qd
    data.qfrc_applied[:] = tau
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    site = model.site(EE_SITE).id
    mujoco.mj_jacSite(model, data, jacp, jacr, site)
    dyn = arm.dynamics(q, qd)
    np.testing.assert_allclose(mass, dyn.mass, atol=atol)
    np.testing.assert_allclose(data.qfrc_bias, dyn.bias, atol=atol)
    np.testing.assert_allclose(np.vstack([jacp, jacr]), dyn.jacobian, atol=atol)
    np.testing.assert_allclose(data.site_xpos[site], dyn.ee_pose[:3, 3], atol=1e-10)
    qdd = arm.forward_dynamics(q, qd, tau - arm.damping * qd)
    # D (q̈_mujoco − q̈) is the torque mismatch, which is what both engines round
    torque_scale = 1.0 + np.abs(tau).max()
    np.testing.assert_allclose(dyn.mass @ (data.qacc - qdd), 0.0, atol=atol * torque_scale)


@PROPS
@given(arm_and_seed)
def test_armature_is_on_the_diagonal_of_every_dynamics_term(case: tuple[str, int]) -> None:
    bare = ARMS[case[0]]
    rng = np.random.default_rng(case[1])
    armature = rng.uniform(0.0, 0.5, bare.nv)
    arm = load(case[0], armature=armature)
    q, qd = _state(arm, case[1])
    qdd = rng.standard_normal(arm.nv)
    dyn, dyn0 = arm.dynamics(q, qd), bare.dynamics(q, qd)
    np.testing.assert_allclose(dyn.mass, dyn0.mass + np.diag(armature), atol=1e-12)
    np.testing.assert_allclose(arm.mass_matrix(q), dyn.mass, atol=1e-12)
    np.testing.assert_allclose(dyn.bias, dyn0.bias, atol=1e-12)  # a constant D term: no C
    tau = arm.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(tau, bare.inverse_dynamics(q, qd, qdd) + armature * qdd, atol=1e-9)
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, atol=1e-8)
    np.testing.assert_allclose(2 * arm.kinetic_energy(q, qd), qd @ dyn.mass @ qd, rtol=1e-10)
    jac = dyn.jacobian[list(arm.task_rows)]
    ops = arm.opspace(q, qd)
    if not ops.singular:
        lam_inv = jac @ np.linalg.solve(dyn.mass, jac.T)
        tol = max(1e-9, 1e-14 * np.linalg.cond(lam_inv))
        np.testing.assert_allclose(ops.mass @ lam_inv, np.eye(len(jac)), atol=tol)


def test_joint_parameters_default_to_zero_armature_and_the_urdf_damping() -> None:
    for arm in ARMS.values():
        np.testing.assert_array_equal(arm.armature, np.zeros(arm.nv))
    np.testing.assert_array_equal(ARMS["panda"].damping, np.full(7, 0.003))  # its URDF's
    np.testing.assert_array_equal(ARMS["ur5"].damping, np.zeros(6))
    arm = load("planar2", armature=0.1, damping=2.0)  # a scalar is every joint's
    np.testing.assert_array_equal(arm.armature, [0.1, 0.1])
    np.testing.assert_array_equal(arm.damping, [2.0, 2.0])
    assert load("panda", damping=0.0).damping.tolist() == [0.0] * 7
    assert not arm.armature.flags.writeable and not arm.damping.flags.writeable


def test_damping_is_not_in_the_controllers_dynamics_terms() -> None:
    arm, bare = load("panda", damping=5.0), ARMS["panda"]
    q, qd = _state(arm, 3)
    for field, reference in zip(arm.dynamics(q, qd), bare.dynamics(q, qd), strict=True):
        np.testing.assert_array_equal(field, reference)
    np.testing.assert_array_equal(arm.forward_dynamics(q, qd, qd), bare.forward_dynamics(q, qd, qd))


def test_models_with_armature_and_damping_pickle() -> None:
    arm = load("ur5", armature=np.linspace(0.1, 0.6, 6), damping=np.arange(6.0))
    copy = pickle.loads(pickle.dumps(arm))
    np.testing.assert_array_equal(copy.armature, arm.armature)
    np.testing.assert_array_equal(copy.damping, arm.damping)
    q, qd = _state(arm, 0)
    np.testing.assert_array_equal(copy.dynamics(q, qd).mass, arm.dynamics(q, qd).mass)


def test_mujoco_model_with_collision_geometry_compiles() -> None:
    for name in NAMES:
        assert mujoco_model(ARMS[name]).nv == ARMS[name].nv


# --- the models themselves ------------------------------------------------------------


def test_named_robots_have_the_documented_shape() -> None:
    panda, ur5, planar = ARMS["panda"], ARMS["ur5"], ARMS["planar2"]
    assert (panda.nq, panda.nv, panda.ee_frame) == (7, 7, "panda_hand")
    assert "panda_finger_joint1" not in panda.joint_names
    assert panda.effort_limit.tolist() == [87, 87, 87, 87, 12, 12, 12]
    assert (ur5.nq, ur5.nv) == (6, 6)
    assert (planar.nq, planar.nv) == (2, 2)
    for arm in (panda, ur5, planar):
        assert arm.urdf_path is not None and arm.urdf_path.is_file()
        assert len(arm.joint_names) == arm.nv
        assert (arm.lower < arm.upper).all() and (arm.velocity_limit > 0).all()


def test_base_pose_moves_the_end_effector_rigidly() -> None:
    rng = np.random.default_rng(3)
    base = _random_base(rng)
    for name in NAMES:
        moved = load(name, base=base)
        q = ARMS[name].random_configuration(rng)
        np.testing.assert_allclose(moved.ee_pose(q), base @ ARMS[name].ee_pose(q), atol=1e-12)


def test_from_urdf_with_a_locked_joint_value() -> None:
    path = ARMS["panda"].urdf_path
    arm = from_urdf(
        path,
        "panda_leftfinger",
        locked_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
    )
    full = pin.buildModelFromUrdf(str(path))
    data = full.createData()
    q = ARMS["panda"].random_configuration(np.random.default_rng(0))
    pin.framesForwardKinematics(full, data, np.concatenate([q, [0.02, 0.02]]))
    expected = data.oMf[full.getFrameId("panda_leftfinger")].homogeneous
    np.testing.assert_allclose(arm.ee_pose(q), expected, atol=1e-12)


def test_models_pickle() -> None:
    arm = pickle.loads(pickle.dumps(ARMS["panda"]))
    q, qd = _state(arm, 0)
    np.testing.assert_array_equal(arm.dynamics(q, qd).mass, ARMS["panda"].dynamics(q, qd).mass)


def test_inverse_kinematics_reaches_a_reachable_point() -> None:
    arm = ARMS["panda"]
    q_true = arm.random_configuration(np.random.default_rng(5))
    target = arm.ee_pose(q_true)[:3, 3]
    q = arm.inverse_kinematics(target, q0=q_true + 0.1)
    np.testing.assert_allclose(arm.ee_pose(q)[:3, 3], target, atol=1e-8)


def test_inverse_kinematics_out_of_reach_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="out of reach"):
        ARMS["planar2"].inverse_kinematics([5.0, 0.0, 0.0])


# --- bad inputs, one test each ---------------------------------------------------------


def test_unknown_robot_name_lists_the_robots() -> None:
    with pytest.raises(ModelNotFoundError, match=r"panda.*planar2.*ur5"):
        load("kuka")


def test_missing_urdf_file() -> None:
    with pytest.raises(ModelNotFoundError, match="no URDF file"):
        from_urdf("/nonexistent/robot.urdf", "ee")


def test_unknown_ee_frame_lists_the_frames() -> None:
    with pytest.raises(UnknownFrameError, match="panda_hand"):
        from_urdf(ARMS["panda"].urdf_path, "gripper_tip")


def test_unknown_locked_joint_lists_the_joints() -> None:
    with pytest.raises(UnknownFrameError, match="panda_joint1"):
        from_urdf(ARMS["panda"].urdf_path, "panda_hand", locked_joints=("elbow",))


def test_base_that_is_not_a_rigid_transform() -> None:
    with pytest.raises(ShapeError, match="rotation"):
        load("panda", base=np.diag([2.0, 1.0, 1.0, 1.0]))


def test_base_with_the_wrong_shape() -> None:
    with pytest.raises(ShapeError, match="base"):
        load("panda", base=np.eye(3))


def test_malformed_urdf(tmp_path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    with pytest.raises(ModelError, match="not valid XML"):
        from_urdf(bad, "a")


def test_negative_armature() -> None:
    with pytest.raises(InputError, match=r"armature .*≥ 0.*joint 1"):
        load("planar2", armature=[0.1, -0.1])


def test_nan_armature() -> None:
    with pytest.raises(NonFiniteError, match="armature"):
        load("planar2", armature=np.nan)


def test_armature_with_the_wrong_length() -> None:
    with pytest.raises(ShapeError, match=r"armature .*\(7,\)"):
        load("panda", armature=[0.1, 0.1])


def test_negative_damping() -> None:
    with pytest.raises(InputError, match=r"damping .*≥ 0"):
        load("planar2", damping=-1.0)


def test_infinite_damping() -> None:
    with pytest.raises(NonFiniteError, match="damping"):
        from_urdf(ARMS["planar2"].urdf_path, "ee", damping=[np.inf, 0.0])


def test_damping_with_the_wrong_length() -> None:
    with pytest.raises(ShapeError, match=r"damping .*\(2,\)"):
        load("planar2", damping=np.zeros((2, 2)))


def test_armature_that_is_not_numeric() -> None:
    with pytest.raises(ShapeError, match="armature"):
        load("planar2", armature="heavy")


def test_q_with_the_wrong_shape() -> None:
    with pytest.raises(ShapeError, match=r"q .*\(7,\)"):
        ARMS["panda"].dynamics(np.zeros(6), np.zeros(7))


def test_qd_with_the_wrong_shape() -> None:
    with pytest.raises(ShapeError, match="qd"):
        ARMS["panda"].dynamics(np.zeros(7), np.zeros(9))


def test_nan_in_q() -> None:
    q = np.zeros(7)
    q[3] = np.nan
    with pytest.raises(NonFiniteError, match="q"):
        ARMS["panda"].dynamics(q, np.zeros(7))


def test_inf_in_qd() -> None:
    qd = np.zeros(7)
    qd[0] = np.inf
    with pytest.raises(NonFiniteError, match="qd"):
        ARMS["panda"].opspace(np.zeros(7), qd)


@PROPS
@given(
    st.sampled_from(NAMES),
    st.integers(0, 2**31 - 1),
    st.sampled_from(("q", "qd")),
    st.sampled_from((np.nan, np.inf, -np.inf)),
    st.booleans(),
)
def test_any_non_finite_state_entry_is_named(
    name: str, seed: int, which: str, bad: float, zeros: bool
) -> None:
    """The fast state check (sums of the entries) misses no NaN or ±inf, nor inf − inf."""
    arm = ARMS[name]
    q, qd = _state(arm, seed)
    if zeros:
        q, qd = np.zeros(arm.nq), np.zeros(arm.nv)
    rng = np.random.default_rng(seed)
    target = q if which == "q" else qd
    i = rng.integers(arm.nv)
    target[i] = bad
    target[(i + 1) % arm.nv] = -bad  # inf − inf is NaN in the sum
    with pytest.raises(NonFiniteError, match=rf"^{which} "):
        arm.dynamics(q, qd)


def test_a_huge_but_finite_state_passes_the_full_check() -> None:
    q = np.array([1e308, 1e308])  # the fast sum overflows: the full check runs and accepts it
    assert np.isfinite(ARMS["planar2"].dynamics(q, np.zeros(2)).mass).all()


def test_q_as_a_list_and_int_dtype_is_accepted() -> None:
    dyn = ARMS["planar2"].dynamics([0, 1], [0, 0])
    assert dyn.mass.shape == (2, 2)


def test_q_that_is_not_numeric() -> None:
    with pytest.raises(ShapeError, match="numbers"):
        ARMS["planar2"].dynamics(["a", "b"], [0, 0])


def test_nan_torque_in_forward_dynamics() -> None:
    with pytest.raises(NonFiniteError, match="tau"):
        ARMS["planar2"].forward_dynamics([0, 0], [0, 0], [np.nan, 0])


def test_ee_wrench_with_the_wrong_shape() -> None:
    with pytest.raises(ShapeError, match="ee_wrench"):
        ARMS["planar2"].forward_dynamics([0, 0], [0, 0], [0, 0], ee_wrench=[1.0, 2.0, 3.0])


def test_qdd_with_the_wrong_shape() -> None:
    with pytest.raises(ShapeError, match="qdd"):
        ARMS["planar2"].inverse_dynamics([0, 0], [0, 0], [0, 0, 0])


def test_bad_task_rows() -> None:
    with pytest.raises(InputError, match="task_rows"):
        from_urdf(ARMS["panda"].urdf_path, "panda_hand", task_rows=(0, 7))


def test_opspace_rows_out_of_range() -> None:
    with pytest.raises(InputError, match="rows"):
        ARMS["panda"].opspace(np.zeros(7), np.zeros(7), rows=(0, 6))


def test_opspace_rows_that_are_not_whole_numbers() -> None:
    with pytest.raises(InputError, match="rows must be whole numbers"):
        ARMS["panda"].opspace(np.zeros(7), np.zeros(7), rows=(0.7, 1.2))  # type: ignore[arg-type]


def test_task_rows_that_are_not_whole_numbers() -> None:
    with pytest.raises(InputError, match="task_rows must be whole numbers"):
        from_urdf(ARMS["panda"].urdf_path, "panda_hand", task_rows=(0.5, 1, 2))  # type: ignore[arg-type]


def test_whole_float_rows_are_rows() -> None:
    q, qd = _state(ARMS["panda"], 2)
    np.testing.assert_array_equal(
        ARMS["panda"].opspace(q, qd, rows=(0.0, 1.0)).mass,  # type: ignore[arg-type]
        ARMS["panda"].opspace(q, qd, rows=(0, 1)).mass,
    )


def test_an_infinite_ik_tolerance_is_refused() -> None:
    with pytest.raises(InputError, match="tolerance"):
        ARMS["planar2"].inverse_kinematics([5.0, 0.0, 0.0], tolerance=np.inf)


def test_a_loose_ik_tolerance_is_refused() -> None:
    with pytest.raises(InputError, match=r"tolerance must be in \(0, 0.001\]"):
        ARMS["panda"].inverse_kinematics([0.3, 0.0, 0.5], tolerance=0.5)


def test_a_zero_ik_tolerance_is_refused() -> None:
    with pytest.raises(InputError, match="tolerance"):
        ARMS["panda"].inverse_kinematics([0.3, 0.0, 0.5], tolerance=0.0)


def test_a_nan_ik_tolerance_is_refused() -> None:
    with pytest.raises(NonFiniteError, match="tolerance"):
        ARMS["panda"].inverse_kinematics([0.3, 0.0, 0.5], tolerance=np.nan)


def test_bad_ik_iteration_counts_are_refused() -> None:
    for bad in (0, -3, 2.5, 10**9):
        with pytest.raises(InputError, match="max_iterations"):
            ARMS["panda"].inverse_kinematics([0.3, 0.0, 0.5], max_iterations=bad)  # type: ignore[arg-type]


def test_bad_singular_thresholds_are_refused() -> None:
    arm = ARMS["planar2"]
    for bad in (1.0, -1e-3, 2.0):
        with pytest.raises(InputError, match="singular_threshold"):
            arm.opspace([0.3, 0.4], [0.0, 0.0], singular_threshold=bad)
    with pytest.raises(NonFiniteError, match="singular_threshold"):
        arm.opspace([0.3, 0.4], [0.0, 0.0], singular_threshold=np.nan)


def test_bad_max_damping_is_refused() -> None:
    with pytest.raises(InputError, match="max_damping"):
        ARMS["planar2"].opspace([0.3, 0.4], [0.0, 0.0], max_damping=-1.0)


def test_the_opspace_function_is_the_method() -> None:
    arm = ARMS["ur5"]
    q, qd = _state(arm, 4)
    a = opspace(arm, q, qd, rows=(0, 1, 2), singular_threshold=1e-3, max_damping=1e-5)
    b = arm.opspace(q, qd, rows=(0, 1, 2), singular_threshold=1e-3, max_damping=1e-5)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_opspace_on_a_subset_of_rows() -> None:
    arm = ARMS["panda"]
    q, qd = _state(arm, 11)
    ops = arm.opspace(q, qd, rows=(0, 1, 2))
    jac = arm.jacobian(q)[:3]
    lam_inv = jac @ np.linalg.solve(arm.mass_matrix(q), jac.T)
    np.testing.assert_allclose(ops.mass @ lam_inv, np.eye(3), atol=1e-8)


def test_huge_but_finite_joint_values_are_accepted() -> None:
    dyn = ARMS["planar2"].dynamics(np.array([1e200, -1e200]), np.zeros(2))
    assert np.isfinite(dyn.mass).all()


# --- URDFs of other shapes ---------------------------------------------------------------

_LINK = (
    "<link name='{name}'><inertial><mass value='{mass}'/><origin xyz='0.25 0 0'/>"
    "<inertia ixx='0.001' iyy='0.02' izz='0.02' ixy='0' ixz='0' iyz='0'/></inertial></link>"
)


def _urdf(tmp_path, joints: list[tuple[str, str, str]], mass: float = 1.0, extra: str = "") -> str:
    """A chain base → l0 → l1 …, one joint (name, type, axis) per link."""
    parts = ["<robot name='chain'><link name='base'/>"]
    parent = "base"
    for k, (name, kind, axis) in enumerate(joints):
        limit = (
            "" if kind == "continuous" else "<limit lower='-2' upper='2' effort='9' velocity='3'/>"
        )
        parts.append(
            f"<joint name='{name}' type='{kind}'><parent link='{parent}'/><child link='l{k}'/>"
            f"<origin xyz='{0.5 if k else 0} 0 0'/><axis xyz='{axis}'/>{limit}</joint>"
        )
        parts.append(_LINK.format(name=f"l{k}", mass=mass))
        parent = f"l{k}"
    parts.append(extra + "</robot>")
    path = tmp_path / "chain.urdf"
    path.write_text("".join(parts))
    return str(path)


def _random_state_agrees_with_mujoco(arm: ArmModel, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    q, qd = rng.uniform(-1.5, 1.5, arm.nq), rng.uniform(-1, 1, arm.nv)
    _agrees_with_mujoco(arm, q, qd, atol=1e-10)


def test_a_one_joint_arm_has_a_6_by_1_jacobian(tmp_path) -> None:
    arm = from_urdf(_urdf(tmp_path, [("j0", "revolute", "0 1 0")]), "l0")
    dyn = arm.dynamics([0.3], [0.5])
    assert dyn.jacobian.shape == (6, 1) and dyn.jacobian_dot_qd.shape == (6,)
    assert arm.jacobian([0.3]).shape == (6, 1)
    ops = arm.opspace([0.3], [0.5], rows=(0,))
    assert ops.mass.shape == (1, 1) and np.isfinite(ops.mass).all()
    assert arm.forward_dynamics([0.3], [0.5], [0.0], ee_wrench=np.ones(6)).shape == (1,)
    _random_state_agrees_with_mujoco(arm)


def test_continuous_and_prismatic_joints_use_plain_coordinates(tmp_path) -> None:
    joints = [
        ("j0", "continuous", "0 0 1"),
        ("j1", "prismatic", "1 0 0"),
        ("j2", "revolute", "0 1 0"),
    ]
    arm = from_urdf(_urdf(tmp_path, joints), "l2")
    assert (arm.nq, arm.nv) == (3, 3)
    assert arm.lower[0] == -np.inf and arm.upper[0] == np.inf
    assert arm.effort_limit[0] == np.inf and arm.effort_limit[1] == 9.0
    assert np.isfinite(arm.random_configuration(np.random.default_rng(0))).all()
    _random_state_agrees_with_mujoco(arm)


def test_a_model_with_no_moving_joint_is_refused(tmp_path) -> None:
    path = _urdf(tmp_path, [("j0", "fixed", "0 0 1")])
    with pytest.raises(ModelError, match="no moving joint"):
        from_urdf(path, "l0")
    with pytest.raises(ModelError, match="no moving joint"):
        from_urdf(ARMS["planar2"].urdf_path, "ee", locked_joints=("joint1", "joint2"))


def test_a_negative_mass_is_refused(tmp_path) -> None:
    with pytest.raises(ModelError, match="mass"):
        from_urdf(_urdf(tmp_path, [("j0", "revolute", "0 1 0")], mass=-1.0), "l0")


def test_a_zero_joint_axis_is_refused(tmp_path) -> None:
    with pytest.raises(ModelError, match="axis"):
        from_urdf(_urdf(tmp_path, [("j0", "revolute", "0 0 0")]), "l0")


def test_a_nan_in_the_urdf_is_refused(tmp_path) -> None:
    path = tmp_path / "nan.urdf"
    path.write_text(
        Path(_urdf(tmp_path, [("j0", "revolute", "0 1 0")]))
        .read_text()
        .replace("xyz='0.25 0 0'", "xyz='nan 0 0'")
    )
    with pytest.raises(ModelError):
        from_urdf(path, "l0")


def test_a_robot_name_that_is_not_a_string() -> None:
    with pytest.raises(ModelNotFoundError, match="panda"):
        load(["panda"])  # type: ignore[arg-type]


def test_a_urdf_path_that_is_not_a_path() -> None:
    with pytest.raises(ModelNotFoundError, match="path"):
        from_urdf(None, "ee")  # type: ignore[arg-type]


def test_an_ee_frame_that_is_not_a_string() -> None:
    with pytest.raises(UnknownFrameError, match="panda_hand"):
        from_urdf(ARMS["panda"].urdf_path, None)  # type: ignore[arg-type]


def test_an_ee_frame_fixed_to_the_world_gets_a_world_site(tmp_path) -> None:
    arm = from_urdf(_urdf(tmp_path, [("j0", "revolute", "0 1 0")]), "base")
    model = mujoco_model(arm, geometry=False)
    assert model.site(EE_SITE).bodyid[0] == 0


def test_a_missing_collision_mesh_is_named(tmp_path) -> None:
    mesh = (
        "<link name='extra'><collision><geometry><mesh filename='nowhere.stl'/></geometry>"
        "</collision></link><joint name='fx' type='fixed'><parent link='l0'/>"
        "<child link='extra'/></joint>"
    )
    arm = from_urdf(_urdf(tmp_path, [("j0", "revolute", "0 1 0")], extra=mesh), "l0")
    with pytest.raises(ModelNotFoundError, match=r"nowhere\.stl"):
        mujoco_model(arm)
    assert mujoco_model(arm, geometry=False).nv == 1


def test_finite_inputs_that_overflow_are_an_input_error() -> None:
    arm, q = ARMS["panda"], ARMS["panda"].neutral()
    with pytest.raises(InputError, match="overflow"):
        arm.dynamics(q, np.full(7, 1e155))
    with pytest.raises(InputError, match="overflow"):
        arm.opspace(q, np.full(7, 1e155))
    with pytest.raises(InputError, match="overflow"):
        arm.forward_dynamics(q, np.zeros(7), np.full(7, 1e308))


def test_the_opspace_algebra_does_not_import_the_model() -> None:
    import ast

    import tandem.robots.model as model_module

    source = Path(model_module.__file__).with_name("opspace.py").read_text()
    imported = {
        node.module
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.ImportFrom) and node.module
    }
    assert not {name for name in imported if name.startswith("tandem.robots")}
