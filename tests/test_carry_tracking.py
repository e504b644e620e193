"""Tracking in motion: the carry controller's feed-forward, blends and damping, the plant's
privileged grasp wrenches, and the tracking figures of a whole carry.

References are independent: the laws of eqs 3 and 4 written out from the arm model's own
terms (Pinocchio), the task-space model from Pinocchio's mass matrix and inverse dynamics,
the wrist sensors and MuJoCo's weld rows for the plant's truth, and the star basis of
:mod:`tandem.load.grasp` for the internal wrench.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem._native import AVAILABLE
from tandem._so3 import rotation_exp, rotation_log
from tandem.control.carry import CarryController, feedforward
from tandem.load.grasp import grasp_matrix, internal_basis
from tandem.scenario.read import read_scenario, read_scenario_file
from tandem.sim.mujoco.loop import CarryLog, internal_part, run_loop
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.setup import build_setup
from tandem.sim.mujoco.tracking import TrackingTolerances, carry_tracking

ROOT = Path(__file__).resolve().parents[1]


def _setup(name: str) -> object:
    text, folder = read_scenario_file(ROOT / "scenarios" / f"{name}.toml")
    return build_setup(read_scenario(text, source=folder))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def beam() -> object:
    return _setup("beam_carry")


@pytest.fixture(scope="module")
def asymmetric() -> object:
    return _setup("asymmetric_carry")


def _controller(setup: object, **changes: object) -> CarryController:
    gains = dataclasses.replace(setup.gains, **changes)  # type: ignore[attr-defined]
    arms = setup.scene.arms  # type: ignore[attr-defined]
    starts = [a.ee_pose(q) for a, q in zip(arms, setup.start_q, strict=True)]  # type: ignore[attr-defined]
    controller = CarryController(arms, setup.plan, gains, starts)  # type: ignore[attr-defined]
    controller._closed = True
    return controller


def _state(setup: object, rng: np.random.Generator) -> tuple[list, list]:
    grasp_q = setup.grasp_q  # type: ignore[attr-defined]
    states = [(q + 0.05 * rng.normal(size=q.size), 0.3 * rng.normal(size=q.size)) for q in grasp_q]
    return states, [5.0 * rng.normal(size=6) for _ in grasp_q]


def _eqs_3_and_4(controller: CarryController, t: float, states: list, command: object) -> list:
    """The torques of eqs 3 and 4 written out from Pinocchio's terms and the command's
    own split, F_k read from the sensors."""
    gains, plan = controller.gains, controller.plan
    desired, wrenches = command.desired_wrenches, command.wrenches  # type: ignore[attr-defined]
    kp = np.r_[np.full(3, gains.kp), np.full(3, gains.kp_rot)]
    kv = np.r_[np.full(3, gains.kv), np.full(3, gains.kv_rot)]
    position, velocity, _ = plan.path.at(t)
    start = plan.object_start[:3, :3]
    torques = []
    for k, (arm, (q, qd)) in enumerate(zip(controller.arms, states, strict=True)):
        jacobian = arm.jacobian(q)  # type: ignore[attr-defined]
        gravity = arm.gravity(q)  # type: ignore[attr-defined]
        if k == 0:  # eq 3 on the grasp target less the sensor's deflection under F_d,1
            pose = arm.ee_pose(q)  # type: ignore[attr-defined]
            target_p = position + start @ plan.grasp_offsets[0] - desired[0, :3] / gains.stiffness
            target_r = rotation_exp(-desired[0, 3:] / gains.torsional_stiffness) @ (
                start @ plan.grasp_rotations[0]
            )
            error = np.r_[target_p - pose[:3, 3], rotation_log(target_r @ pose[:3, :3].T)]
            twist = jacobian @ qd - np.r_[velocity, 0.0, 0.0, 0.0]
            force = kp * error - kv * twist - desired[0]
        else:  # eq 4
            force = gains.kf * (wrenches[k] - desired[k]) - desired[k]
        torques.append(jacobian.T @ force + gravity)
    return torques


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_without_the_tracking_terms_the_laws_are_eqs_3_and_4(
    beam: object, seed: int, kernels: bool
) -> None:
    """feedforward=False: no blend, no feed-forward, no damping: F_d is the split of eq 31
    and the torques are eqs 3 and 4, on both the NumPy path and the fused C step."""
    rng = np.random.default_rng(seed)
    controller = _controller(beam, feedforward=False)
    controller.use_kernels = kernels and AVAILABLE
    controller.assume_load(2.0, np.array([0.3, 0.0, 0.0]) + 0.01 * rng.normal(size=3))
    plan = controller.plan
    for t in (plan.carry_time, plan.carry_time + 0.7 + 3.0 * rng.random()):
        states, readings = _state(beam, rng)
        command = controller.step(t, states, readings)
        assert controller._blend is None
        assert np.array_equal(command.held, command.desired_wrenches)
        expected = _eqs_3_and_4(controller, t, states, command)
        for tau, ref in zip(command.torques, expected, strict=True):
            assert tau == pytest.approx(ref, rel=1e-7, abs=1e-7)
        # the split of eq 31 at θ*: F_d,1 + F_d,2 moved to the COM is F̂_o
        moved = command.desired_wrenches.copy()
        offsets = command.offsets
        for k in range(2):
            moved[k, 3:] += np.cross(offsets[k], moved[k, :3])
        assert moved.sum(axis=0) == pytest.approx(command.load_wrench, abs=1e-9)


def test_the_feedforward_is_the_task_space_model(beam: object) -> None:
    """τ_ff = Jᵀ Λ (a − J̇ q̇ + J D⁻¹ d q̇) + C q̇: with it (and nothing else) the arm's
    end-effector accelerates at a, from Pinocchio's D, inverse dynamics and J̇; the
    joint damping is made up for in the task space only."""
    rng = np.random.default_rng(3)
    arm = beam.scene.arms[0]  # type: ignore[attr-defined]
    for _ in range(5):
        q, qd = arm.random_configuration(rng), rng.normal(size=arm.nv)
        a = rng.normal(size=6)
        damping = np.array(arm.damping, dtype=float)
        jdot_qd = arm._motion_terms(q, qd)[2] @ qd  # Pinocchio's J̇ (LOCAL_WORLD_ALIGNED)
        tau = feedforward(arm.control_terms(q, qd), a, damping, qd, jdot_qd)
        mass, jacobian = arm.mass_matrix(q), arm.jacobian(q)
        coriolis = arm.inverse_dynamics(q, qd, np.zeros(arm.nv)) - arm.gravity(q)
        qdd = np.linalg.solve(mass, tau - coriolis - damping * qd)
        assert jacobian @ qdd + jdot_qd == pytest.approx(a, rel=1e-4, abs=1e-4)  # λ² aside
        lam = np.linalg.inv(jacobian @ np.linalg.solve(mass, jacobian.T))
        inverse_qd = np.linalg.solve(mass, damping * qd)
        expected = jacobian.T @ lam @ (a - jdot_qd + jacobian @ inverse_qd) + coriolis
        assert tau == pytest.approx(expected, rel=1e-4, abs=1e-6)  # λ² aside


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 3.0))
def test_the_fused_step_equals_the_numpy_path_during_the_blends(
    asymmetric: object, seed: int, later: float
) -> None:
    """The blends (F_d and the leader's pose), the feed-forward and the followers' damping
    in the C step, held to the NumPy path at the blend's start and later in it."""
    rng = np.random.default_rng(seed)
    fast, slow = _controller(asymmetric), _controller(asymmetric)
    slow.use_kernels = False
    com = 0.02 * rng.normal(size=3)
    for controller in (fast, slow):
        controller.assume_load(5.0, com)
    t0 = fast.plan.carry_time
    for t in (t0, t0 + later):
        states, readings = _state(asymmetric, rng)
        a, b = fast.step(t, states, readings), slow.step(t, states, readings)
        assert a.desired_wrenches == pytest.approx(b.desired_wrenches, rel=1e-10, abs=1e-10)
        assert a.held == pytest.approx(b.held, rel=1e-10, abs=1e-10)
        for name in ("lyapunov", "position_error", "force_error", "energy"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-12)
        for x, y in zip(a.torques, b.torques, strict=True):
            assert x == pytest.approx(y, rel=1e-9, abs=1e-8)
    assert fast._blend is not None and slow._blend is not None
    assert fast._blend[4] == pytest.approx(slow._blend[4], abs=1e-12)


def test_the_blend_starts_from_what_the_arms_held(beam: object) -> None:
    """At the carry's first step the arms are asked to hold what the sensors read, while
    F_d is eq 31's split; the held wrenches reach the split after T, changing at most at
    the blend rates."""
    rng = np.random.default_rng(5)
    controller = _controller(beam)
    controller.use_kernels = False
    controller.assume_load(2.0, np.array([0.3, 0.0, 0.0]))
    t0 = controller.plan.carry_time
    states, readings = _state(beam, rng)
    first = controller.step(t0, states, readings)
    assert first.held == pytest.approx(first.wrenches, abs=1e-9)
    assert not np.allclose(first.desired_wrenches, first.wrenches, atol=1e-3)
    start, duration, delta, _, _ = controller._blend  # type: ignore[misc]
    peak = 1.875 * np.linalg.norm(delta[:, 3:], axis=1).max() / duration
    assert peak <= controller.gains.blend_moment_rate * (1.0 + 1e-9)
    assert controller._blend_offset(start + duration) == pytest.approx(np.zeros((2, 6)))


def test_internal_part_is_the_null_space_of_w() -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(4, 3, 3))
    wrenches = rng.normal(size=(4, 3, 6))
    internal = internal_part(wrenches, points)
    for row in range(4):
        offsets = points[row] - points[row].mean(axis=0)
        w = grasp_matrix(offsets)
        assert w @ internal[row].reshape(-1) == pytest.approx(np.zeros(6), abs=1e-12)
        star = internal_basis(points[row] - points[row, 0]) @ rng.normal(size=12)
        again = internal_part(star.reshape(1, 3, 6), points[row : row + 1])
        assert again.reshape(-1) == pytest.approx(star, abs=1e-12)  # null(W) is kept
    # the projection does not depend on where the points are measured from
    moved = internal_part(wrenches, points + np.array([1.0, -2.0, 0.5]))
    assert moved == pytest.approx(internal, abs=1e-12)


@pytest.fixture(scope="module")
def short_run(beam: object) -> tuple[object, object]:
    """The beam carry up to 0.4 s into the carry, with the plant kept."""
    s = beam.scenario  # type: ignore[attr-defined]
    plant = Plant(beam.scene)  # type: ignore[attr-defined]
    log = run_loop(
        plant, beam.controller(), duration=beam.plan.carry_time + 0.4,  # type: ignore[attr-defined]
        control_dt=s.control_dt, substeps=beam.substeps, weight_scale=s.object.mass * 9.81,  # type: ignore[attr-defined]
    )  # fmt: skip
    return log, plant


def test_the_true_grasp_wrench_is_the_next_wrist_reading(short_run: tuple) -> None:
    """The plant's truth during period k, from the welds, is what the wrist sensors read
    at step k + 1 (MuJoCo's sensors belong to the step's start): the sensor's one physics
    step of latency, and the truth's sign and frame convention, checked in one go."""
    log, _ = short_run
    for k in range(2):
        true, read = log.true_grasp_wrench[k], log.wrench[k]
        closed = log.grasp_closed[:-1] > 0.5
        assert np.abs(true[:-1][closed] - read[1:][closed]).max() < 2e-2 * max(
            1.0, float(np.abs(read).max()) * 1e-2
        )
        # the gripper's own weight: the weld carries less than the sensor by m_h g
        hold = closed & (log.t[:-1] > 2.6) & (log.t[:-1] < 3.0)
        gap = (true[:-1] - log.true_weld_wrench[k][:-1])[hold, 2]
        assert gap == pytest.approx(-0.1 * 9.81, abs=1e-3)


def test_the_true_weld_force_is_the_weld_rows_constraint_force(short_run: tuple) -> None:
    """The weld wrench's force is MuJoCo's efc_force of the weld's three translational
    rows (the force on the first body, the gripper, world frame)."""
    _, plant = short_run
    model, data = plant.model, plant.data
    out = np.empty((2, 15))
    plant.true_grasps(out)
    for k, eq in enumerate(plant.scene.grasp_eq):
        rows = [
            i for i in range(data.nefc)
            if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and data.efc_id[i] == eq
        ]  # fmt: skip
        assert len(rows) == 6
        assert out[k, 6:9] == pytest.approx(data.efc_force[rows[:3]], rel=1e-9, abs=1e-9)
    del model


def test_the_beam_carry_meets_the_tracking_goals(beam: object) -> None:
    """The whole beam carry: every tracking figure within the goals after the settling
    windows, the F_d jumps within theirs at every step."""
    s = beam.scenario  # type: ignore[attr-defined]
    log = run_loop(
        Plant(beam.scene), beam.controller(), duration=s.duration, control_dt=s.control_dt,  # type: ignore[attr-defined]
        substeps=beam.substeps, weight_scale=s.object.mass * 9.81,  # type: ignore[attr-defined]
    )  # fmt: skip
    summary, failures = carry_tracking(log, beam.plan)  # type: ignore[attr-defined]
    assert failures == [], failures
    assert summary["tracking_passed"] is True
    assert summary["max_path_error"] <= 2e-3
    assert summary["max_held_moment_jump"] <= TrackingTolerances().jump_moment


def _synthetic_log(steps: int, dt: float, carry_from: int) -> CarryLog:
    """A two-arm CarryLog at rest on its path: every figure zero until a test moves one."""
    t = dt * np.arange(steps)
    zeros6 = [np.zeros((steps, 6)) for _ in range(2)]
    fields: dict[str, object] = {f.name: None for f in dataclasses.fields(CarryLog)}
    fields.update(
        t=t, q=[np.zeros((steps, 7))] * 2, phase=["identify"] * carry_from
        + ["carry"] * (steps - carry_from), wrench=[z.copy() for z in zeros6],
        held=[z.copy() for z in zeros6], true_grasp_wrench=[z.copy() for z in zeros6],
        true_internal_wrench=[z.copy() for z in zeros6],
        true_internal_held=[z.copy() for z in zeros6],
        true_object_position=np.zeros((steps, 3)),
    )  # fmt: skip
    return CarryLog(**fields)  # type: ignore[arg-type]


def test_carry_tracking_reports_the_worst_after_the_settling_windows() -> None:
    from tandem.control.carry_plan import CarryPlan
    from tandem.control.path import MinJerkPath

    dt, carry_from = 1e-3, 1000
    path = MinJerkPath.through([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [1.0], start_time=1.0)
    plan = CarryPlan(
        (np.zeros(3), np.zeros(3)), (np.eye(3), np.eye(3)), np.eye(4), path, 0.5, 0.5, 0.5,
        np.zeros(6),
    )  # fmt: skip
    log = _synthetic_log(3000, dt, carry_from)
    log.true_grasp_wrench[1][1200, 2] = 50.0  # inside the carry start's window: not counted
    log.true_grasp_wrench[1][1700, 4] = 0.3  # counted: a follower moment error
    log.true_grasp_wrench[1][2100, 0] = 9.0  # inside the final hold's window (t = 2.0 s)
    log.true_object_position[2600] = (0.0, 0.003, 0.0)  # a 3 mm path error
    log.true_grasp_wrench[0][carry_from - 1, 3] = 0.02  # what the leader held before the switch
    summary, failures = carry_tracking(log, plan)
    assert summary["max_follower_force_error"] == pytest.approx(0.0)
    assert summary["max_follower_moment_error"] == pytest.approx(0.3)
    assert summary["max_follower_moment_error_t"] == pytest.approx(1.7)
    assert summary["max_follower_moment_error_arm"] == 1
    assert summary["max_path_error"] == pytest.approx(3e-3)
    assert summary["max_path_error_t"] == pytest.approx(2.6)
    assert summary["max_held_moment_jump"] == pytest.approx(0.02)  # the switch's own jump
    assert summary["max_held_moment_jump_t"] == pytest.approx(1.0)
    assert summary["tracking_passed"] is False
    assert len(failures) == 3  # the follower moment, the path, the held moment's jump
    assert any("path error" in f and "t = 2.6 s" in f for f in failures)


def test_a_carry_inside_its_settling_window_is_not_tracked_and_says_so() -> None:
    """A run that ends 0.2 s into its carry (the settling window is 0.5 s) has no step to
    track: its figures are null and its verdict says why, never an exception."""
    import tomllib

    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim import run_scenario

    data = tomllib.loads((ROOT / "scenarios" / "beam_carry.toml").read_text())
    scenario = read_scenario(toml_text(apply_overrides(data, ["video=false", "duration=3.2"])))
    summary = run_scenario(scenario).summary
    assert summary["max_follower_force_error"] is None and summary["tracking_passed"] is None
    assert any("settling window" in failure for failure in summary["failures"])
    assert summary["passed"] is False


def test_the_scenarios_tables_reach_the_controller_and_the_verdict() -> None:
    """``[feedforward]`` and ``[follower]`` damping reach CarryGains (a key left out is the
    controller's default), ``[tracking]`` the verdict's tolerances."""
    import dataclasses
    import tomllib

    from tandem.control.carry_plan import CarryGains
    from tandem.scenario.overrides import apply_overrides, toml_text
    from tandem.scenario.read import read_scenario
    from tandem.sim import build
    from tandem.sim.mujoco.verdict import tolerances

    data = tomllib.loads((ROOT / "scenarios" / "beam_carry.toml").read_text())
    sets = ["feedforward.enabled=false", "follower.damping=12.5", "tracking.path=0.01"]
    scenario = read_scenario(toml_text(apply_overrides(data, ["video=false", *sets])))
    gains = build(scenario).gains
    defaults = {f.name: f.default for f in dataclasses.fields(CarryGains)}
    assert gains.feedforward is False and gains.follower_damping == 12.5
    assert gains.follower_damping_rot == defaults["follower_damping_rot"]
    assert gains.blend_force_rate == defaults["blend_force_rate"]
    assert tolerances(scenario).path == 0.01 and tolerances(scenario).settle == 0.5


@given(
    control_dt=st.sampled_from([0.001, 0.0015, 0.002]),
    mass=st.floats(0.5, 5.0),
    seconds=st.floats(0.8, 4.0),
)
@settings(max_examples=40, deadline=None)
def test_the_blend_leaves_the_path_its_share_of_each_steps_jump(
    control_dt: float, mass: float, seconds: float
) -> None:
    """blend_rates: one control step of the blend at its peak plus the path's own
    inertial change, m j Δt of force and ℓ m j Δt of moment at the farthest grasp (0.3 m),
    stays within [tracking]'s jumps (the blend keeping at least half of each); and neither
    rate exceeds the scenario's."""
    from tandem.sim.mujoco.tracking import blend_rates

    text = (ROOT / "scenarios" / "beam_carry.toml").read_text()
    text = text.replace("control_dt = 0.001", f"control_dt = {control_dt}")
    text = text.replace("mass = 2.0  ", f"mass = {mass}  ").replace(
        "durations = [2.0, 4.0]", f"durations = [{seconds}, {2.0 * seconds}]"
    )
    s = read_scenario(text)
    force, moment = blend_rates(s)
    jerk = 60.0 * 0.2 / seconds**3  # the lift's, the larger of the two segments'
    own = mass * jerk * control_dt
    share = max(0.5, 1.0 - own / s.tracking.jump_force)
    turn = max(0.5, 1.0 - 0.3 * own / s.tracking.jump_moment)
    assert force <= 30.0 and moment <= 4.0
    assert force * control_dt <= share * s.tracking.jump_force + 1e-12
    assert moment * control_dt <= turn * s.tracking.jump_moment + 1e-12
    assert force == pytest.approx(min(30.0, share * s.tracking.jump_force / control_dt))
    assert moment == pytest.approx(min(4.0, turn * s.tracking.jump_moment / control_dt))
