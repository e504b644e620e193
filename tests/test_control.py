"""tandem.control: the laws of eqs 3 and 4, the sensor, gain rules, torques."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tandem.control as control
from tandem.control import ArmFeedback, Follower, Leader, Sensor, Team, task_torque
from tandem.errors import GainError, InputError, ShapeError
from tandem.robots import load


def test_public_api_is_pinned() -> None:
    assert sorted(control.__all__) == sorted(
        [
            "FOLLOWER_GAIN_RULE",
            "ArmFeedback",
            "Controller",
            "Follower",
            "Leader",
            "ObjectTeam",
            "Sensor",
            "Team",
            "null_damping_torque",
            "nullspace_projector",
            "self_motion",
            "task_torque",
        ]
    )
    for name in control.__all__:
        assert getattr(control, name) is not None


# --- the laws ---------------------------------------------------------------------------


def test_leader_law_is_eq3_with_feedforward() -> None:
    """T1 = J1ᵀ[kp(x1d − x1) − kv ẋ1 − F_d] + G1, here with J = I and G = 0."""
    leader = Leader(100.0, 20.0, [0.2])
    force = leader.force([0.05], [0.3], [10.0])
    assert force == pytest.approx([100.0 * 0.15 - 20.0 * 0.3 - 10.0])
    assert leader.feedforward(np.array([10.0])) == pytest.approx([-10.0])


def test_follower_law_is_eq4_with_feedforward() -> None:
    """T2 = J2ᵀ[kf(F_d − F_c) + F_d] + G2."""
    follower = Follower(0.5, [10.0])
    assert follower.force([4.0], [123.0]) == pytest.approx([0.5 * 6.0 + 10.0])
    assert follower.feedforward() == pytest.approx([10.0])
    assert follower.damping is None  # off by default: it is not in the paper


def test_follower_damping_is_optional_and_opposes_velocity() -> None:
    follower = Follower(0.5, [10.0], damping=3.0)
    assert follower.force([10.0], [2.0]) == pytest.approx([10.0 - 6.0])


def test_matrix_gains_act_as_matrices() -> None:
    kp = np.array([[100.0, 10.0], [10.0, 50.0]])
    leader = Leader(kp, 5.0, [0.0, 0.0])
    force = leader.force([-0.1, 0.2], [0.0, 0.0], [0.0, 0.0])
    assert force == pytest.approx(kp @ [0.1, -0.2])


def test_sensor_is_tension_positive() -> None:
    sensor = Sensor(1000.0, 0.5)
    assert sensor.measure([0.0], [0.51]) == pytest.approx([10.0])  # stretched
    assert sensor.measure([0.0], [0.49]) == pytest.approx([-10.0])  # compressed


def test_scalar_length_is_the_same_in_every_dimension() -> None:
    # F_c = k_s (x2 − x1 − L) with a scalar L, read as NumPy reads it
    sensor = Sensor(1000.0, 0.3)
    assert sensor.length_vector(3) == pytest.approx([0.3, 0.3, 0.3])
    assert sensor.measure([0.0, 0.0, 0.0], [0.3, 0.3, 0.31]) == pytest.approx([0.0, 0.0, 10.0])


def test_follower_gain_matrices_that_no_mass_can_make_valid_are_refused() -> None:
    for bad in (np.diag([-3.0, 1.0]), [[0.0, -2.0], [2.0, 0.0]], [[1.0, 5.0], [0.0, 1.0]]):
        with pytest.raises(GainError, match="eigenvalues"):
            Follower(bad, [1.0, 0.0])
    Follower(np.diag([0.5, 2.0]), [1.0, 0.0])  # diagonalisable, positive: may be valid


def test_vector_length_and_matrix_stiffness() -> None:
    stiffness = np.array([[1000.0, 100.0], [100.0, 500.0]])
    sensor = Sensor(stiffness, [0.3, 0.1])
    x1, x2 = np.array([0.1, 0.2]), np.array([0.45, 0.25])
    assert sensor.measure(x1, x2) == pytest.approx(stiffness @ (x2 - x1 - [0.3, 0.1]))
    with pytest.raises(ShapeError):
        sensor.measure([0.0], [0.0])


def test_rest_offset_is_eq16_with_length() -> None:
    sensor = Sensor(1000.0, 0.5)
    assert sensor.rest_offset([10.0]) == pytest.approx([0.51])


def test_team_follower_target_and_errors() -> None:
    team = Team(Leader(100.0, 20.0, [0.2]), Follower(0.5, [10.0]), Sensor(1000.0, 0.5))
    assert team.follower_target == pytest.approx([0.71])
    e1, e2, ef = team.errors([0.25], [0.7])
    assert e1 == pytest.approx([0.05])
    assert e2 == pytest.approx([-0.01])
    assert ef == pytest.approx([1000.0 * (0.7 - 0.25 - 0.5) - 10.0])
    assert ef == pytest.approx(-1000.0 * (e1 - e2))  # eq 18


def test_team_point_forces_give_eqs_7_8() -> None:
    """With the sensor force +F_c on the leader and −F_c on the follower, the forces of
    the two laws add up to the right-hand sides of eqs 7 and 8."""
    kp, kv, kf, ks, length, fd, x1d = 100.0, 20.0, 0.5, 1000.0, 0.5, 10.0, 0.2
    team = Team(Leader(kp, kv, [x1d]), Follower(kf, [fd]), Sensor(ks, length))
    x1, v1, x2, v2 = 0.05, 0.3, 0.6, -0.2
    f1, f2 = team.forces([x1], [v1], [x2], [v2])
    fc = ks * (x2 - x1 - length)
    # eq 7: D1 ẍ1 + kv ẋ1 + kp (x1 − x1d) = −(F_d − F_c)
    assert (f1 + fc)[0] == pytest.approx(-kv * v1 - kp * (x1 - x1d) - (fd - fc))
    # eq 8: D2 ẍ2 − kf (F_d − F_c) = F_d − F_c
    assert (f2 - fc)[0] == pytest.approx(kf * (fd - fc) + (fd - fc))


def test_team_rejects_mismatched_dimensions() -> None:
    with pytest.raises(ShapeError):
        Team(Leader(1.0, 1.0, [0.0, 0.0]), Follower(0.5, [1.0]), Sensor(10.0, 0.1))
    with pytest.raises(ShapeError):
        Team(Leader(1.0, 1.0, [0.0]), Follower(0.5, [1.0]), Sensor(10.0, [0.1, 0.0]))


# --- gain rules -------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.0, -1.0, [[1.0, 2.0], [2.0, 1.0]], [[1.0, 0.5], [0.0, 1.0]]])
def test_leader_gains_must_be_spd(bad: object) -> None:
    with pytest.raises(GainError):
        Leader(bad, 1.0, [0.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(GainError):
        Leader(1.0, bad, [0.0, 0.0])  # type: ignore[arg-type]


def test_sensor_stiffness_must_be_spd() -> None:
    with pytest.raises(GainError):
        Sensor(-5.0, 0.1)


@pytest.mark.parametrize("kf", [-1.0, -1.5, -10.0])
def test_kf_at_or_below_minus_one_is_rejected(kf: float) -> None:
    with pytest.raises(GainError, match="> -1"):
        Follower(kf, [1.0])


def test_kf_below_minus_one_needs_the_opt_in() -> None:
    follower = Follower(-1.5, [1.0], unproven=True)
    assert follower.kf_scalar == pytest.approx(-1.5)


def test_multiple_of_identity_counts_as_scalar() -> None:
    follower = Follower(0.7 * np.eye(3), [1.0, 0.0, 0.0])
    assert follower.kf_scalar == pytest.approx(0.7)
    follower.check_mass(None)  # fine for a configuration-dependent D2
    with pytest.raises(GainError):
        Follower(-2.0 * np.eye(2), [1.0, 0.0])


def test_matrix_kf_needs_a_constant_mass() -> None:
    follower = Follower(np.diag([0.5, 2.0]), [1.0, 0.0])
    assert follower.kf_scalar is None
    with pytest.raises(GainError, match="configuration"):
        follower.check_mass(None)


def test_matrix_kf_with_constant_mass_keeps_the_weight_spd() -> None:
    follower = Follower(np.diag([0.5, 2.0]), [1.0, 0.0])
    follower.check_mass(np.diag([2.0, 3.0]))  # (I + kf)⁻¹ D2 diagonal and positive
    with pytest.raises(GainError, match="symmetric"):
        follower.check_mass(np.array([[2.0, 1.0], [1.0, 2.0]]))  # (I + kf)⁻¹ D2 not symmetric


def test_matrix_kf_with_negative_eigenvalue_below_minus_one_is_rejected() -> None:
    with pytest.raises(GainError):
        Follower(np.diag([0.5, -1.5]), [1.0, 0.0])
    follower = Follower(np.diag([0.5, -1.5]), [1.0, 0.0], unproven=True)  # the limits study
    follower.check_mass(np.eye(2))  # unproven: not checked


def test_follower_damping_must_be_psd() -> None:
    with pytest.raises(GainError):
        Follower(0.5, [1.0], damping=-1.0)
    with pytest.raises(GainError):
        Follower(0.5, [1.0, 0.0], damping=[[1.0, 0.0], [0.0, -1.0]])
    Follower(0.5, [1.0, 0.0], damping=[[1.0, 0.0], [0.0, 0.0]])


def test_null_damping_must_be_nonnegative() -> None:
    with pytest.raises(InputError):
        Leader(1.0, 1.0, [0.0], null_damping=-1.0)


# --- torques ------------------------------------------------------------------------------


def _feedback(arm_name: str, seed: int) -> tuple[object, ArmFeedback]:
    arm = load(arm_name)
    rng = np.random.default_rng(seed)
    q = arm.random_configuration(rng)
    qd = rng.standard_normal(arm.nv)
    rows = [0, 2] if arm_name == "planar2" else [0, 1, 2]
    fb = ArmFeedback.from_dynamics(arm.dynamics(q, qd), qd, rows)
    assert fb.position == pytest.approx(arm.ee_pose(q)[:3, 3][rows])
    assert fb.velocity == pytest.approx(arm.ee_twist(q, qd)[rows])
    return arm, fb


def test_point_feedback_maps_force_to_itself() -> None:
    fb = ArmFeedback.point([0.1, 0.2], [0.0, 1.0], np.eye(2) * 2.0)
    leader = Leader(10.0, 1.0, [0.0, 0.0])
    assert leader.torque(fb, [0.0, 0.0]) == pytest.approx(
        leader.force([0.1, 0.2], [0.0, 1.0], [0.0, 0.0])
    )


def test_torque_is_jacobian_transpose_plus_gravity() -> None:
    _, fb = _feedback("planar2", 1)
    force = np.array([3.0, -2.0])
    assert task_torque(fb, force, 5.0) == pytest.approx(fb.jacobian.T @ force + fb.gravity)


@pytest.mark.parametrize("arm_name", ["panda", "ur5"])
def test_null_space_damping_neither_moves_the_task_nor_adds_energy(arm_name: str) -> None:
    for seed in range(5):
        _, fb = _feedback(arm_name, seed)
        assert fb.redundancy > 0
        tau_null = control.null_damping_torque(fb, 2.0)
        # dynamically consistent: no task acceleration, J D⁻¹ τ_null = 0
        task_accel = fb.jacobian @ np.linalg.solve(fb.mass, tau_null)
        assert np.abs(task_accel).max() < 1e-8 * max(1.0, np.abs(tau_null).max())
        # it removes power k |N q̇|² ≥ 0
        power = float(fb.joint_velocity @ tau_null)
        motion = control.self_motion(fb)
        assert power == pytest.approx(-2.0 * float(motion @ motion), rel=1e-8, abs=1e-12)
        assert power <= 1e-12


def test_square_arm_has_no_null_space() -> None:
    _, fb = _feedback("planar2", 3)
    assert control.nullspace_projector(fb) is None
    assert control.null_damping_torque(fb, 1.0) == pytest.approx([0.0, 0.0])


def test_one_dimensional_targets_and_forces_may_be_scalars() -> None:
    leader, follower = Leader(100.0, 20.0, 0.2), Follower(0.5, 10.0)
    assert leader.target.shape == (1,) and follower.desired_force.shape == (1,)
    assert Sensor(1000.0, 0.5).measure(0.0, 0.6) == pytest.approx([100.0])


# --- one controller interface (tandem.control.Controller) --------------------------------


def test_leader_and_follower_are_controllers_called_through_the_protocol() -> None:
    leader, follower = Leader(100.0, 20.0, [0.2, 0.0]), Follower(0.5, [10.0, 1.0])
    team = Team(leader, follower, Sensor(1000.0, [0.5, 0.0]))
    assert team.controllers == (leader, follower)
    fb1 = ArmFeedback.point([0.1, 0.0], [0.3, -0.1], np.eye(2))
    fb2 = ArmFeedback.point([0.6, 0.01], [0.0, 0.2], np.eye(2))
    fc = team.sensor.read(fb1, fb2)
    assert fc == pytest.approx(team.sensor.measure(fb1.position, fb2.position))
    fd = team.desired_force
    by_protocol = []
    for controller, fb in zip(team.controllers, (fb1, fb2), strict=True):
        assert isinstance(controller, control.Controller)
        assert controller.dof == 2
        force = controller.task_force(fb, sensor_force=fc, desired_force=fd)
        assert controller.torque(fb, sensor_force=fc, desired_force=fd) == pytest.approx(force)
        by_protocol.append(force)
    assert leader.feedforward(fd) == pytest.approx(-fd)  # eq 5: −F_d
    assert follower.feedforward(fd) == pytest.approx(fd)  # eq 6: +F_d
    torques = team.torques(fb1, fb2)
    for got, want in zip(torques, by_protocol, strict=True):
        assert got == pytest.approx(want)


def test_a_step_may_give_the_follower_another_desired_force() -> None:
    """N-arm teams recompute F_d,k at each step from the load distribution."""
    follower = Follower(0.5, [10.0])
    fb = ArmFeedback.point([0.0], [0.0], np.eye(1))
    fc, fd = np.array([4.0]), np.array([6.0])
    step = follower.task_force(fb, sensor_force=fc, desired_force=fd)
    assert step == pytest.approx(0.5 * (6.0 - 4.0) + 6.0)
    assert follower.task_force(fb, fc) == pytest.approx(follower.force([4.0], [0.0]))


def test_any_class_with_the_four_members_is_a_controller() -> None:
    class Hold:
        dof = 1

        def feedforward(self, desired_force: np.ndarray) -> np.ndarray:
            return np.zeros(1)

        def task_force(self, feedback: ArmFeedback, *, sensor_force, desired_force):  # type: ignore[no-untyped-def]
            return -feedback.velocity

        def torque(self, feedback: ArmFeedback, *, sensor_force, desired_force):  # type: ignore[no-untyped-def]
            return task_torque(feedback, -feedback.velocity, 0.0)

    assert isinstance(Hold(), control.Controller)
    assert not isinstance(Sensor(1.0, 0.0), control.Controller)


def test_controllers_are_immutable_and_keep_no_reference_to_the_inputs() -> None:
    import dataclasses

    kp = np.diag([100.0, 50.0])
    leader = Leader(kp, 20.0, [0.2, 0.0])
    kp[0, 0] = -1.0  # the caller's array stays the caller's
    assert leader.kp[0, 0] == pytest.approx(100.0)
    assert kp.flags.writeable
    with pytest.raises(ValueError):
        leader.kp[0, 0] = 1.0  # read-only
    for value, field in ((leader, "kv"), (Follower(0.5, [1.0]), "kf"), (Sensor(1.0, 0.1), "dof")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(value, field, 3)
    team = Team(Leader(1.0, 1.0, [0.0]), Follower(0.5, [1.0]), Sensor(10.0, 0.1))
    with pytest.raises(dataclasses.FrozenInstanceError):
        team.follower_target = np.zeros(1)  # type: ignore[misc]
    assert not team.follower_target.flags.writeable


def test_an_unsized_sensor_adapts_and_a_sized_one_refuses_other_dimensions() -> None:
    sensor = Sensor(1000.0, 0.3)
    assert sensor.dof is None
    assert sensor.stiffness_matrix(2) == pytest.approx(1000.0 * np.eye(2))
    sized = Sensor(1000.0, [0.3, 0.0])
    assert sized.dof == 2
    with pytest.raises(ShapeError, match="2 task dimensions"):
        sized.stiffness_matrix(3)


# --- the gain rules have one home (tandem.control.gains) -----------------------------------


@settings(max_examples=60, deadline=None)
@given(
    c=st.floats(-0.99, 50.0),
    n=st.integers(1, 4),
    bump=st.floats(1e-6, 1.0),
)
def test_c_times_identity_is_a_scalar_everywhere(c: float, n: int, bump: float) -> None:
    from tandem.control import gains
    from tandem.stability import follower_metric

    kf = c * np.eye(n)
    assert gains.scalar_multiple(kf) == pytest.approx(c)
    follower = Follower(kf, np.ones(n))
    assert follower.kf_scalar == pytest.approx(c)
    masses = np.array([np.eye(n), 2.0 * np.eye(n)])  # a varying D2 is fine for c·I
    assert follower_metric(kf, masses) == pytest.approx(masses / (1.0 + c))
    follower.check_mass(None)
    if n > 1:
        off = kf.copy()
        off[0, -1] = bump * max(1.0, abs(c))
        assert gains.scalar_multiple(off) is None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_controller_and_stability_agree_on_matrix_kf(seed: int) -> None:
    """Follower.check_mass and stability.follower_metric are one rule."""
    from tandem.stability import follower_metric

    rng = np.random.default_rng(seed)
    kf = np.diag(rng.uniform(-0.9, 3.0, 2)) + rng.uniform(-0.5, 0.5, (2, 2))
    mass = np.diag(rng.uniform(0.5, 3.0, 2))
    try:
        follower = Follower(kf, [1.0, 0.0])
    except GainError:
        return  # no mass can make this kf valid (the construction rule)
    try:
        follower.check_mass(mass)
        controller_ok = True
    except GainError:
        controller_ok = False
    try:
        follower_metric(kf, mass)
        stability_ok = True
    except GainError:
        stability_ok = False
    assert controller_ok == stability_ok


@pytest.mark.parametrize("value", [[], np.zeros((0,)), np.zeros(7)])
def test_a_task_needs_one_to_six_dimensions(value: object) -> None:
    from tandem.control import Follower, Leader
    from tandem.errors import ShapeError

    with pytest.raises(ShapeError, match="task dimensions"):
        Leader(100.0, 20.0, value)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="task dimensions"):
        Follower(0.5, value)  # type: ignore[arg-type]
