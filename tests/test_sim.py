"""The paper engine against an independent integration of eqs 7–8, V of eq 14, the
joint-space arms against the point model, and the loop options."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tandem.control import Follower, Leader, Sensor, Team
from tandem.errors import GainError, InputError, ModelError
from tandem.robots import load
from tandem.sim import (
    ConstantMass,
    Disturbance,
    OperationalMass,
    PointArm,
    VaryingMass,
    sample_times,
    simulate,
)
from tandem.sim.common.joint import JointArm, facing_base
from tandem.sim.common.point import christoffel_coriolis

PROPS = settings(max_examples=12, deadline=None)


def test_public_api_is_pinned() -> None:
    import tandem.sim as sim

    assert sorted(sim.__all__) == sorted(
        [
            "Body", "ConstantMass", "Disturbance", "JointArm", "OperationalMass", "PointArm",
            "Recorder", "Solver", "TaskMass", "Trajectory", "VaryingMass", "facing_base",
            "ENGINES", "Engine", "build", "engine_for", "load_scenario", "parse_scenario",
            "run_scenario", "run_setup", "sample_times", "simulate", "trajectory_columns",
        ]
    )  # fmt: skip
    for name in sim.__all__:
        assert getattr(sim, name) is not None


# --- an independent reference: eqs 7 and 8 as printed, integrated on their own -----------


def reference_eqs_7_8(
    d1: np.ndarray,
    d2: np.ndarray,
    kp: np.ndarray,
    kv: np.ndarray,
    kf: np.ndarray,
    ks: np.ndarray,
    length: np.ndarray,
    fd: np.ndarray,
    x1d: np.ndarray,
    x1_0: np.ndarray,
    x2_0: np.ndarray,
    times: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x1, v1, x2, v2 at ``times`` from

    D1 ẍ1 + kv ẋ1 + kp (x1 − x1d) = −(F_d − F_c)         (eq 7, H1 = 0)
    D2 ẍ2 − kf (F_d − F_c) = F_d − F_c                    (eq 8, H2 = 0)
    """
    m = x1d.shape[0]

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        x1, v1, x2, v2 = y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]
        fc = ks @ (x2 - x1 - length)
        a1 = np.linalg.solve(d1, -(fd - fc) - kv @ v1 - kp @ (x1 - x1d))
        a2 = np.linalg.solve(d2, (fd - fc) + kf @ (fd - fc))
        return np.concatenate([v1, a1, v2, a2])

    y0 = np.concatenate([x1_0, np.zeros(m), x2_0, np.zeros(m)])
    sol = solve_ivp(
        rhs, (times[0], times[-1]), y0, t_eval=times, rtol=1e-11, atol=1e-13, method="LSODA"
    )
    y = sol.y.T
    return y[:, :m], y[:, m : 2 * m], y[:, 2 * m : 3 * m], y[:, 3 * m :]


def eq_14(
    d1: np.ndarray, d2: np.ndarray, kp: np.ndarray, kf: np.ndarray, ks: np.ndarray,
    x1: np.ndarray, v1: np.ndarray, v2: np.ndarray, fc: np.ndarray, x1d: np.ndarray,
    fd: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """V of eq 14 for constant masses, written out."""
    e1, ef = x1 - x1d, fc - fd
    weight = np.linalg.solve(np.eye(len(x1d)) + kf, d2)
    return 0.5 * (
        np.einsum("ti,ij,tj->t", v1, d1, v1)
        + np.einsum("ti,ij,tj->t", e1, kp, e1)
        + np.einsum("ti,ij,tj->t", v2, weight, v2)
        + np.einsum("ti,ij,tj->t", ef, np.linalg.inv(ks), ef)
    )


def _spd(rng: np.random.Generator, m: int, low: float, high: float) -> np.ndarray:
    basis, _ = np.linalg.qr(rng.standard_normal((m, m)))
    return basis @ np.diag(rng.uniform(low, high, m)) @ basis.T


def _point_run(
    d1: np.ndarray,
    d2: np.ndarray,
    team: Team,
    x1_0: np.ndarray,
    x2_0: np.ndarray,
    **options: object,
):  # type: ignore[no-untyped-def]
    m = team.dof
    leader, follower = PointArm(ConstantMass(d1, m)), PointArm(ConstantMass(d2, m))
    return simulate(
        team, leader, follower, leader.initial_state(x1_0), follower.initial_state(x2_0),
        **options,  # type: ignore[arg-type]
    )  # fmt: skip


ISSUE_TEAM = Team(Leader(100.0, 20.0, [0.2]), Follower(0.5, [10.0]), Sensor(1000.0, 0.5))


def _issue_run(  # type: ignore[no-untyped-def]
    team: Team = ISSUE_TEAM, follower_start: float = 0.5, **options: object
):
    """The issue's 1-D example (D1 = 2 kg, D2 = 3 kg, x1(0) = 0) with other options."""
    return _point_run(np.eye(1) * 2.0, np.eye(1) * 3.0, team, [0.0], [follower_start], **options)


# --- the point model is eqs 7–8 ----------------------------------------------------------


def test_issue_example_matches_eqs_7_8_and_converges() -> None:
    d1, d2 = np.array([[2.0]]), np.array([[3.0]])
    kp, kv, kf, ks = np.eye(1) * 100.0, np.eye(1) * 20.0, np.eye(1) * 0.5, np.eye(1) * 1000.0
    length, fd, x1d = np.array([0.5]), np.array([10.0]), np.array([0.2])
    team = Team(Leader(100.0, 20.0, x1d), Follower(0.5, fd), Sensor(1000.0, 0.5))
    run = _point_run(d1, d2, team, np.array([0.0]), np.array([0.5]), duration=10.0, control_dt=1e-3)
    x1, _, x2, _ = reference_eqs_7_8(d1, d2, kp, kv, kf, ks, length, fd, x1d, [0.0], [0.5], run.t)
    assert np.abs(run.x1 - x1).max() < 1e-7
    assert np.abs(run.x2 - x2).max() < 1e-7
    assert np.abs(run.fc - (x2 - x1 - length) * 1000.0).max() < 1e-4
    # converges: x1 → x1d and F_c → F_d (and x2 → x1d + L + F_d/ks)
    assert run.x1[-1] == pytest.approx(x1d, abs=1e-8)
    assert run.fc[-1] == pytest.approx(fd, abs=1e-6)
    assert run.x2[-1] == pytest.approx([0.71], abs=1e-8)
    # V is eq 14 and never rises
    expected = eq_14(d1, d2, kp, kf, ks, run.x1, run.v1, run.v2, run.fc, x1d, fd)
    assert np.abs(run.lyapunov - expected).max() < 1e-9 * expected[0]
    assert np.diff(run.lyapunov).max() <= 1e-9 * run.lyapunov[0]


@pytest.mark.parametrize("m", [2, 3])
def test_matrix_masses_and_gains_match_eqs_7_8(m: int) -> None:
    rng = np.random.default_rng(m)
    d1, d2 = _spd(rng, m, 1.0, 4.0), _spd(rng, m, 1.0, 4.0)
    kp, kv, ks = _spd(rng, m, 50.0, 200.0), _spd(rng, m, 10.0, 30.0), _spd(rng, m, 500.0, 2000.0)
    kf = 0.8 * np.eye(m)
    length, fd = rng.uniform(0.2, 0.5, m), rng.uniform(-5.0, 5.0, m)
    x1d, x1_0 = rng.uniform(-0.2, 0.2, m), rng.uniform(-0.2, 0.2, m)
    x2_0 = x1_0 + length + rng.uniform(-0.02, 0.02, m)
    team = Team(Leader(kp, kv, x1d), Follower(kf, fd), Sensor(ks, length))
    run = _point_run(d1, d2, team, x1_0, x2_0, duration=3.0, control_dt=1e-2)
    x1, _, x2, _ = reference_eqs_7_8(d1, d2, kp, kv, kf, ks, length, fd, x1d, x1_0, x2_0, run.t)
    assert np.abs(run.x1 - x1).max() < 1e-7
    assert np.abs(run.x2 - x2).max() < 1e-7
    expected = eq_14(d1, d2, kp, kf, ks, run.x1, run.v1, run.v2, run.fc, x1d, fd)
    assert np.abs(run.lyapunov - expected).max() < 1e-9 * max(1.0, expected[0])


def test_matrix_kf_with_constant_mass_matches_eqs_7_8() -> None:
    d1, d2 = np.diag([2.0, 1.5]), np.diag([3.0, 2.0])
    kp, kv, ks = np.eye(2) * 100.0, np.eye(2) * 20.0, np.eye(2) * 1000.0
    kf = np.diag([0.5, 2.0])
    length, fd, x1d = np.array([0.5, 0.0]), np.array([10.0, -3.0]), np.array([0.2, 0.1])
    team = Team(Leader(kp, kv, x1d), Follower(kf, fd), Sensor(ks, length))
    team.follower.check_mass(d2)
    run = _point_run(d1, d2, team, np.zeros(2), np.array([0.5, 0.0]), duration=4.0, control_dt=1e-2)
    x1, _, x2, _ = reference_eqs_7_8(
        d1, d2, kp, kv, kf, ks, length, fd, x1d, np.zeros(2), [0.5, 0.0], run.t
    )
    assert np.abs(run.x1 - x1).max() < 1e-7
    assert np.abs(run.x2 - x2).max() < 1e-7
    expected = eq_14(d1, d2, kp, kf, ks, run.x1, run.v1, run.v2, run.fc, x1d, fd)
    assert np.abs(run.lyapunov - expected).max() < 1e-9 * expected[0]
    assert np.diff(run.lyapunov).max() <= 1e-9 * run.lyapunov[0]


@st.composite
def _random_loop(draw: st.DrawFn) -> dict[str, np.ndarray]:
    m = draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    length = rng.uniform(0.1, 0.5, m)
    x1_0 = rng.uniform(-0.3, 0.3, m)
    return {
        "d1": _spd(rng, m, 0.5, 5.0),
        "d2": _spd(rng, m, 0.5, 5.0),
        "kp": _spd(rng, m, 10.0, 300.0),
        "kv": _spd(rng, m, 1.0, 40.0),
        "ks": _spd(rng, m, 100.0, 3000.0),
        "kf": np.array(draw(st.floats(-0.9, 5.0))),
        "length": length,
        "fd": rng.uniform(-10.0, 10.0, m),
        "x1d": rng.uniform(-0.3, 0.3, m),
        "x1_0": x1_0,
        "x2_0": x1_0 + length + rng.uniform(-0.05, 0.05, m),
    }


@PROPS
@given(_random_loop())
def test_v_never_rises_for_random_spd_masses_and_gains(case: dict[str, np.ndarray]) -> None:
    team = Team(
        Leader(case["kp"], case["kv"], case["x1d"]),
        Follower(float(case["kf"]), case["fd"]),
        Sensor(case["ks"], case["length"]),
    )
    run = _point_run(
        case["d1"], case["d2"], team, case["x1_0"], case["x2_0"], duration=2.0, control_dt=5e-3
    )
    rise = run.lyapunov - np.minimum.accumulate(run.lyapunov)
    assert rise.max() <= 1e-8 * run.lyapunov[0] + 1e-12
    assert run.vdot_predicted.max() <= 0.0
    kf = float(case["kf"]) * np.eye(team.dof)
    expected = eq_14(
        case["d1"], case["d2"], case["kp"], kf, case["ks"], run.x1, run.v1, run.v2, run.fc,
        case["x1d"], case["fd"],
    )  # fmt: skip
    assert np.abs(run.lyapunov - expected).max() <= 1e-9 * expected[0] + 1e-12


# --- the optional follower damping ------------------------------------------------------------


def test_follower_damping_keeps_vdot_nonpositive_and_its_term_is_predicted() -> None:
    """With k_d the follower's V̇ gains −ė2ᵀ(1 + k_f)⁻¹ k_d ė2: the numeric dV/dt follows
    the prediction, V never rises, and the run converges faster than without it."""
    x1d, fd = np.array([0.2]), np.array([10.0])

    def run_with(damping: float | None):  # type: ignore[no-untyped-def]
        team = Team(Leader(100.0, 5.0, x1d), Follower(0.5, fd, damping), Sensor(1000.0, 0.5))
        return _issue_run(team, duration=6.0, control_dt=1e-3)

    plain, damped = run_with(None), run_with(30.0)
    for run in (plain, damped):
        assert np.diff(run.lyapunov).max() <= 1e-9 * run.lyapunov[0]
        assert run.vdot_predicted.max() <= 0.0
    numeric = np.gradient(damped.lyapunov, damped.t)
    assert (
        np.abs(numeric - damped.vdot_predicted)[1:-1].max()
        < 1e-3 * np.abs(damped.vdot_predicted).max()
    )
    extra = damped.vdot_predicted - (-5.0 * damped.v1[:, 0] ** 2)
    assert extra == pytest.approx(-30.0 / 1.5 * damped.v2[:, 0] ** 2, abs=1e-12)
    assert damped.lyapunov[-1] < plain.lyapunov[-1]


def test_undamped_follower_still_converges_lasalle() -> None:
    """No follower damping: V̇ = −ė1ᵀ k_v ė1 only, yet the errors converge (the follower
    moves the damped leader through the sensor)."""
    team = Team(
        Leader(100.0, 20.0, [0.2, 0.0]), Follower(2.0, [5.0, 1.0]), Sensor(800.0, [0.4, 0.0])
    )
    run = _point_run(
        np.eye(2) * 2.0,
        np.eye(2) * 3.0,
        team,
        np.zeros(2),
        np.array([0.4, 0.05]),
        duration=20.0,
        control_dt=1e-2,
    )
    e1, e2, ef = team.errors(run.x1[-1], run.x2[-1])
    assert np.abs(e1).max() < 1e-6
    assert np.abs(e2).max() < 1e-6
    assert np.abs(ef).max() < 1e-4


# --- configuration-dependent mass -------------------------------------------------------------


def test_christoffel_coriolis_makes_ddot_minus_2h_skew() -> None:
    rng = np.random.default_rng(0)
    gradient = rng.standard_normal((3, 3, 3))
    gradient = gradient + gradient.transpose(1, 0, 2)  # ∂D/∂x_k is symmetric in (i, j)
    velocity = rng.standard_normal(3)
    h = christoffel_coriolis(gradient, velocity)
    d_dot = np.einsum("ijk,k->ij", gradient, velocity)
    skew = d_dot - 2.0 * h
    assert np.abs(skew + skew.T).max() < 1e-12


def test_varying_mass_keeps_v_nonincreasing() -> None:
    def mass(x: np.ndarray) -> np.ndarray:
        return np.array([[2.0 + np.sin(3.0 * x[0]), 0.3 * x[1]], [0.3 * x[1], 1.5 + x[0] ** 2]])

    team = Team(
        Leader(150.0, 15.0, [0.3, 0.1]), Follower(0.5, [5.0, 0.0]), Sensor(1000.0, [0.4, 0.0])
    )
    leader, follower = PointArm(VaryingMass(mass, 2)), PointArm(VaryingMass(mass, 2))
    start1, start2 = leader.initial_state([0.0, 0.0]), follower.initial_state([0.4, 0.0])
    run = simulate(team, leader, follower, start1, start2, duration=6.0, control_dt=1e-2)
    assert np.diff(run.lyapunov).max() <= 1e-8 * run.lyapunov[0]
    assert run.x1[-1] == pytest.approx([0.3, 0.1], abs=1e-3)


# --- joint-space arms ----------------------------------------------------------------------


def _planar_pair() -> tuple[JointArm, JointArm]:
    arm1 = load("planar2")
    arm2 = load("planar2", base=facing_base([1.2, 0.0, 0.0], facing=True))
    return JointArm(arm1), JointArm(arm2)


PLANAR_TEAM = Team(
    Leader(200.0, 40.0, [0.5, 0.35]), Follower(1.0, [5.0, 0.0]), Sensor(2000.0, [0.3, 0.0])
)


def test_planar2_joint_space_reproduces_the_point_model_with_its_operational_mass() -> None:
    """Eq 2: the joint-space arms are the point model with D(x) = J⁻ᵀ D(q) J⁻¹ and H from
    its Christoffel symbols (gravity compensated exactly)."""
    body1, body2 = _planar_pair()
    s1 = body1.initial_state(position=[0.4, 0.3])
    s2 = body2.initial_state(position=[0.7, 0.3], seeds=[s1[:2]])
    joint = simulate(PLANAR_TEAM, body1, body2, s1, s2, duration=0.4, control_dt=1e-2)
    point1 = PointArm(OperationalMass(body1.arm, body1.rows, s1[:2]))
    point2 = PointArm(OperationalMass(body2.arm, body2.rows, s2[:2]))
    point = simulate(
        PLANAR_TEAM, point1, point2, point1.initial_state([0.4, 0.3]),
        point2.initial_state([0.7, 0.3]), duration=0.4, control_dt=1e-2,
    )  # fmt: skip
    assert np.abs(joint.x1 - joint.x1[0]).max() > 0.05  # it really moved
    assert np.abs(joint.x1 - point.x1).max() < 1e-8
    assert np.abs(joint.x2 - point.x2).max() < 1e-8
    assert np.abs(joint.lyapunov - point.lyapunov).max() < 1e-7 * joint.lyapunov[0]


def test_planar2_converges_and_v_never_rises() -> None:
    body1, body2 = _planar_pair()
    s1 = body1.initial_state(position=[0.4, 0.3])
    s2 = body2.initial_state(position=[0.7, 0.3], seeds=[s1[:2]])
    assert body1.ee_position(s1[:2]) == pytest.approx([0.4, 0.3], abs=1e-9)
    assert body2.ee_position(s2[:2]) == pytest.approx([0.7, 0.3], abs=1e-9)
    run = simulate(PLANAR_TEAM, body1, body2, s1, s2, duration=3.0, control_dt=1e-2)
    assert np.diff(run.lyapunov).max() <= 1e-9 * run.lyapunov[0]
    assert run.x1[-1] == pytest.approx([0.5, 0.35], abs=1e-6)
    assert run.fc[-1] == pytest.approx([5.0, 0.0], abs=1e-4)


def test_small_motion_matches_the_constant_mass_point_model() -> None:
    """For small motions around q0 the arm behaves like the point model with the constant
    operational mass Λ(q0) of eq 2."""
    body1, body2 = _planar_pair()
    s1 = body1.initial_state(position=[0.5, 0.35])
    s2 = body2.initial_state(position=[0.805, 0.35], seeds=[s1[:2]])
    team = Team(
        Leader(200.0, 40.0, [0.501, 0.351]), Follower(1.0, [5.0, 0.0]), Sensor(2000.0, [0.3, 0.0])
    )
    joint = simulate(team, body1, body2, s1, s2, duration=0.5, control_dt=1e-2)
    masses = []
    for body, state in ((body1, s1), (body2, s2)):
        dyn = body.arm.dynamics(state[:2], np.zeros(2))
        jinv = np.linalg.inv(dyn.jacobian[[0, 2]])
        masses.append(jinv.T @ dyn.mass @ jinv)
    point = _point_run(
        masses[0],
        masses[1],
        team,
        np.array([0.5, 0.35]),
        np.array([0.805, 0.35]),
        duration=0.5,
        control_dt=1e-2,
    )
    scale = 1e-3  # the size of the motion [m]
    assert np.abs(joint.x1 - point.x1).max() < 0.02 * scale
    assert np.abs(joint.x2 - point.x2).max() < 0.02 * scale


@pytest.mark.slow
def test_redundant_panda_settles_with_null_space_damping() -> None:
    arm1 = load("panda")
    arm2 = load("panda", base=facing_base([1.2, 0.0, 0.0], facing=True))
    body1, body2 = JointArm(arm1), JointArm(arm2)
    s1 = body1.initial_state(position=[0.45, 0.0, 0.4])
    s2 = body2.initial_state(position=[0.75, 0.0, 0.4], seeds=[s1[:7]])
    team = Team(
        Leader(200.0, 40.0, [0.5, 0.05, 0.45], null_damping=2.0),
        Follower(0.5, [5.0, 0.0, 0.0], null_damping=2.0),
        Sensor(1000.0, 0.3),
    )
    run = simulate(team, body1, body2, s1, s2, duration=1.0, control_dt=1e-2)
    assert np.diff(run.lyapunov).max() <= 1e-8 * run.lyapunov[0]
    # the prediction includes the null-space dissipation: it matches the numeric V̇
    numeric = np.gradient(run.lyapunov, run.t)
    assert (
        np.abs(numeric - run.vdot_predicted)[2:-2].max() < 0.05 * np.abs(run.vdot_predicted).max()
    )
    assert run.lyapunov[-1] < 0.1 * run.lyapunov[0]


def test_matrix_kf_is_refused_with_a_varying_follower_mass() -> None:
    team = Team(
        Leader(100.0, 20.0, [0.0, 0.0]), Follower(np.diag([0.5, 2.0]), [1.0, 0.0]), Sensor(1e3, 0.3)
    )
    leader = PointArm(ConstantMass(2.0, 2))
    follower = PointArm(VaryingMass(lambda x: np.eye(2) * (2.0 + x[0] ** 2), 2))
    with pytest.raises(GainError):
        simulate(
            team,
            leader,
            follower,
            np.zeros(4),
            np.array([0.3, 0, 0, 0]),
            duration=0.1,
            control_dt=0.01,
        )


def test_joint_arm_needs_nq_equal_nv() -> None:
    class Continuous:
        nq, nv = 4, 3

    with pytest.raises(ModelError):
        JointArm(Continuous())


# --- loop options ----------------------------------------------------------------------------


def test_sample_times_include_the_end() -> None:
    assert sample_times(1.0, 0.25) == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])
    assert sample_times(1.0, 0.3)[-1] == pytest.approx(1.0)
    with pytest.raises(InputError):
        sample_times(1.0, 2.0)


def test_discrete_loop_at_1khz_is_close_to_continuous() -> None:
    cont = _issue_run(duration=1.0, control_dt=1e-3)
    zoh = _issue_run(duration=1.0, control_dt=1e-3, discrete=True)
    assert np.abs(zoh.x1 - cont.x1).max() < 2e-3 * 0.2
    assert np.abs(zoh.fc - cont.fc).max() < 0.01 * 10.0


def test_sensor_delay_needs_the_discrete_loop_and_shows_in_the_reading() -> None:
    with pytest.raises(InputError):
        _issue_run(duration=0.1, control_dt=1e-3, sensor_delay=2e-3)
    with pytest.raises(InputError):
        _issue_run(duration=0.1, control_dt=1e-3, discrete=True, sensor_delay=1.5e-3)
    run = _issue_run(duration=0.1, control_dt=1e-3, discrete=True, sensor_delay=3e-3)
    assert run.fc_measured[10:] == pytest.approx(run.fc[7:-3])


def test_unproven_gain_diverges_and_has_no_v() -> None:
    follower = Follower(-3.0, [10.0], unproven=True)
    team = Team(ISSUE_TEAM.leader, follower, ISSUE_TEAM.sensor)
    run = _issue_run(team, 0.51, duration=20.0, control_dt=1e-2)
    assert run.diverged
    assert run.t[-1] < 20.0
    assert np.isnan(run.lyapunov).all()


def test_disturbance_shifts_the_equilibrium() -> None:
    """An unmodelled constant force d on the leader (e.g. a payload the gravity
    compensation leaves out) moves its rest point by kp⁻¹ d."""
    disturbance = Disturbance(leader=np.array([-4.0]))
    run = _issue_run(duration=15.0, control_dt=1e-2, disturbance=disturbance)
    assert run.x1[-1] == pytest.approx([0.2 - 0.04], abs=1e-6)
    assert run.fc[-1] == pytest.approx([10.0], abs=1e-4)
