"""Friction grasps: the pads' contact wrench, slip, the constrained split's margins, the
replay of scene.xml, and the [grasp] keys' refusals."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tandem.control.carry_split import CarrySplit, PinchGrasps, friction_margins
from tandem.errors import ScenarioError
from tandem.load import solve_distribution
from tandem.scenario.read import read_scenario
from tandem.sim.mujoco.pads import (
    PAD_MASS,
    PAD_RAW_WIDTH,
    SlipMeter,
    add_pads,
    contact_wrench,
    pad_truth,
    pad_wrenches,
    set_contact_options,
)
from tandem.sim.mujoco.parts import HANDLE_MASS, Compliance, Grasp, ObjectBody, Pads
from tandem.sim.mujoco.run import run_carry_setup
from tandem.sim.mujoco.setup import build_setup

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = (ROOT / "scenarios" / "friction_beam_carry.toml").read_text()
SHORT = {  # the shipped cell, with its phases shortened
    "duration = 12.0": "duration = 1.6",
    "video = true": "video = false",
    "durations = [2.0, 4.0]": "durations = [0.4, 0.4]",
    "approach_time = 1.5": "approach_time = 0.2\napproach_height = 0.02",
    "close_time = 2.0": "close_time = 0.3",
    "identify_time = 1.0": "identify_time = 0.3",
}


def _text(distribution: str = "constrained", **more: str) -> str:
    text = SHIPPED
    for old, new in {**SHORT, **more}.items():
        assert old in text, old
        text = text.replace(old, new)
    return text.replace('distribution = "constrained"', f'distribution = "{distribution}"')


def _setup(text: str) -> Any:
    return build_setup(read_scenario(text, source=ROOT / "scenarios"))


@pytest.fixture(scope="module")
def constrained_run() -> Any:
    return run_carry_setup(_setup(_text("constrained")))


# --- the plant -----------------------------------------------------------------------


def _efc_wrench(model: Any, data: Any, pads: tuple[int, int], obj: int, point: Any) -> Any:
    """The object's wrench on a gripper from MuJoCo's constraint rows: ``J_efcᵀ efc_force``
    over the rows of the pads' contacts, read on the object's free joint, moved to
    ``point`` and negated."""
    rows = np.zeros(data.nefc)
    for i in range(data.ncon):
        contact = data.contact[i]
        if obj in contact.geom and (contact.geom[0] in pads or contact.geom[1] in pads):
            count = contact.dim if model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC else (
                2 * (contact.dim - 1)
            )  # fmt: skip
            at = contact.efc_address
            rows[at : at + max(count, 1)] = data.efc_force[at : at + max(count, 1)]
    generalized = np.zeros(model.nv)
    mujoco.mj_mulJacTVec(model, data, generalized, rows)
    body = model.geom_bodyid[obj]
    dof = model.jnt_dofadr[model.body_jntadr[body]]
    force = generalized[dof : dof + 3]
    torque = data.xmat[body].reshape(3, 3) @ generalized[dof + 3 : dof + 6]
    return -np.r_[force, torque + np.cross(data.xpos[body] - point, force)]


def test_the_pads_contact_wrench_matches_the_constraint_forces(constrained_run: Any) -> None:
    """``mj_contactForce`` summed over a gripper's pads is ``J_efcᵀ efc_force`` over their
    contact rows, and the run's ``true_contact`` and ``true_normal`` columns (from the
    pads' ``cfrc_ext``) are that sum and its pads' parts against their closing axes,
    replayed state by state."""
    setup = constrained_run.setup
    scene = setup.scene
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    columns = constrained_run.columns
    substeps = setup.substeps
    tau = np.column_stack([columns[f"tau{a}_{i}"] for a in (1, 2) for i in range(7)])
    grip = np.column_stack([columns["grip1"], columns["grip2"]])
    actuators = np.concatenate(scene.actuator_arm)
    checked = 0
    scratch = np.zeros(6)
    for row in range(len(columns["t"]) - 1):
        data.ctrl[actuators] = tau[row]
        data.ctrl[list(scene.grip_actuator)] = grip[row]
        data.eq_active[scene.fixture_eq] = 0 if columns["grasp_closed"][row] else 1
        mujoco.mj_step(model, data, nstep=substeps)
        if row % 97 or data.ncon == 0:
            continue
        for k, pads in enumerate(scene.pad_geoms):
            point = data.xpos[scene.handle_body[k]]
            wrench, normal = contact_wrench(model, data, pads, scene.object_geom, point, scratch)
            expected = _efc_wrench(model, data, pads, scene.object_geom, point)
            assert np.allclose(wrench, expected, atol=1e-6 * (1 + np.abs(expected).max()))
            assert normal > 0.0
            # the logged column (the pads' cfrc_ext) is mj_contactForce's sum, and the
            # logged normal force each pad's contact force against its closing axis
            logged = np.array([columns[f"true_contact{k + 1}_{j}"][row] for j in range(6)])
            assert np.allclose(logged, wrench, rtol=0, atol=1e-9 * (1 + np.abs(wrench).max()))
            against = 0.0
            for j, side in enumerate((1.0, -1.0)):
                alone = (pads[j], pads[j])  # pad j's contacts only
                force = contact_wrench(model, data, alone, scene.object_geom, point, scratch)[0]
                closing = data.xmat[scene.pad_bodies[k][j]].reshape(3, 3)[:, 1] * -side
                against -= float(force[:3] @ closing)
            assert columns[f"true_normal{k + 1}"][row] == pytest.approx(against, rel=1e-9)
            assert against == pytest.approx(normal, rel=1e-3)  # the contact frames' normal
            checked += 1
    assert checked >= 10


def test_the_true_grasp_wrench_is_the_next_wrist_reading_pads_included(
    constrained_run: Any,
) -> None:
    """As with welds, a friction grasp's truth during period k is what the wrist sensor
    reads at step k + 1: what the gripper, its pads included, exerts on the flange. The
    pads' contacts alone (``true_contact``) carry less by the gripper's own weight, the
    handle's and both pads', which the held wrench and the identified load include."""
    log, columns = constrained_run.log, constrained_run.columns
    closed = log.grasp_closed[:-1] > 0.5
    still = (log.t > 0.45) & (log.t < 0.6)  # identifying the load: the arms at rest
    gripper = HANDLE_MASS + 2.0 * PAD_MASS
    for k in range(2):
        true, read = log.true_grasp_wrench[k], log.wrench[k]
        assert np.abs(true[:-1][closed] - read[1:][closed]).max() < 2e-2
        contact = np.column_stack([columns[f"true_contact{k + 1}_{j}"] for j in range(6)])
        gap = (true - contact)[still].mean(axis=0)
        assert gap[2] == pytest.approx(-gripper * 9.81, abs=1e-2)
        assert np.abs(gap[[0, 1, 3, 4, 5]]).max() < 1e-2
        assert np.abs(log.true_weld_wrench[k]).max() == 0.0  # no weld


def test_the_shipped_constrained_run_passes_its_verdict() -> None:
    """The shipped cell (its 12 s) under the constrained split: every figure of the
    verdict within its tolerance, the carry's tracking in motion included, and no slip
    beyond a millimetre."""
    text = SHIPPED.replace("video = true", "video = false")
    run = run_carry_setup(_setup(text))
    assert run.summary["failures"] == []
    assert run.summary["passed"] and run.summary["tracking_passed"]
    assert run.summary["friction"]["max_slip"] < 1e-3


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), start=st.integers(1, 6))
def test_pad_truth_sums_the_pads_and_starts_the_slip_where_both_touch(
    seed: int, start: int
) -> None:
    """pad_truth on drawn rows: the contact wrench is both pads' cfrc_ext, its torque moved
    from the centre to the grasp point; no slip before the first closed row where a force
    acts on both pads (a row not reached, NaN, does not count), and slip there is 0."""
    rng = np.random.default_rng(seed)
    steps, count = 8, 2
    raw = rng.normal(size=(steps, count, PAD_RAW_WIDTH))
    for block in (18, 27, 39):  # rotations: the pads' and the object's frames
        for t in range(steps):
            for k in range(count):
                q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
                raw[t, k, block : block + 9] = q.reshape(-1)
    raw[:, 1, 36:48] = raw[:, 0, 36:48]  # one object
    raw[:start, :, 0:6] = 0.0  # pad0 untouched before `start`
    raw[start - 1, :, :] = np.nan if start > 1 else raw[start - 1, :, :]
    points, centres = rng.normal(size=(steps, count, 3)), rng.normal(size=(steps, count, 3))
    closed = np.ones(steps)
    corners = rng.normal(size=(count, 2, 4, 3))
    out = pad_truth(raw, points, centres, closed, corners)
    force = raw[..., 3:6] + raw[..., 9:12]
    torque = raw[..., 0:3] + raw[..., 6:9] + np.cross(centres - points, force)
    good = np.isfinite(raw).all(axis=(1, 2))
    assert np.allclose(out[good][..., :3], force[good]) and np.allclose(
        out[good][..., 3:6], torque[good]
    )
    assert (out[:start, :, 6][good[:start]] == 0.0).all()  # not both pads touching yet
    assert (out[start, :, 6] == 0.0).all()  # the reference row itself
    assert (out[start + 1 :, :, 6] > 0.0).all()  # the drawn poses move the corners


def _bar_scene(mu: float, grip: float, mass: float) -> tuple[Any, Any, Any]:
    """A fixed gripper holding a free box by its pads (the scene's own pads), gravity
    along the faces."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_body(name="arm0/tandem_handle", pos=[0, 0, 1], mass=0.1, inertia=[1e-3] * 3)
    body = ObjectBody(
        "box",
        np.array([0.3, 0.05, 0.05]),
        mass,
        np.ones(3) * 0.01,
        np.array([0, 0, 1.0]),
        np.eye(3),
    )
    obj = spec.worldbody.add_body(name="object", pos=[0, 0, 1])
    obj.add_freejoint(name="object")
    geom = obj.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.15, 0.025, 0.025])
    geom.mass = mass
    geom.contype = geom.conaffinity = 0
    grasp = Grasp(np.zeros(3), np.eye(3), Compliance(1e3, 10, 1, 0.1), Pads(mu, grip))
    add_pads(spec, 0, grasp, body, 0.002)
    set_contact_options(spec, "elliptic")
    model = spec.compile()
    return model, mujoco.MjData(model), grasp


def _slip_after(mu: float, grip: float, mass: float, seconds: float) -> float:
    model, data, grasp = _bar_scene(mu, grip, mass)
    data.ctrl[model.actuator("arm0/tandem_grip").id] = grip
    pads = (model.body("arm0/tandem_pad0").id, model.body("arm0/tandem_pad1").id)
    meter = SlipMeter((grasp,), (pads,))
    obj = model.body("object").id
    slip = 0.0
    for step in range(round(seconds / 0.001)):
        mujoco.mj_step(model, data)
        slip = meter.slip(data, 0, obj, touching=step >= 50)  # the pads closed by then
    return slip


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mu=st.floats(0.3, 1.0),
    grip=st.floats(10.0, 40.0),
    mass=st.floats(0.2, 1.0),
)
def test_slip_is_nil_well_inside_the_cone_and_grows_past_it(
    mu: float, grip: float, mass: float
) -> None:
    capacity = 2.0 * mu * grip  # [N] the pads' friction budget against the weight
    weight = mass * 9.81
    inside = _slip_after(mu, grip, min(mass, 0.5 * capacity / 9.81), 0.6)
    assert inside < 1e-4
    outside = _slip_after(mu, grip, max(weight, 1.5 * capacity) / 9.81, 0.4)
    assert outside > 5e-3  # the bar slides out under its weight


# --- the controller ----------------------------------------------------------------------


def test_the_constrained_split_keeps_every_planned_margin(constrained_run: Any) -> None:
    columns = constrained_run.columns
    carrying = np.array(constrained_run.log.phase) == "carry"
    assert carrying.sum() > 500
    margin = constrained_run.setup.scenario.load.friction_margin
    for a in (1, 2):
        planned = columns[f"friction_margin{a}"][carrying]
        assert np.isfinite(planned).all()
        assert planned.min() >= margin - 1e-7
    assert constrained_run.summary["friction"]["fallback_steps"] == 0


def _rebuilt_margins(columns: dict[str, Any], mu: float, pad: float, a: int) -> Any:
    """The margin of the module docstring of carry_split, written out here: closing axis
    n = world y (the object is world-aligned), tangents t1 = n × e_x / |n × e_x| = −z,
    t2 = n × t1 = −x."""
    f = np.column_stack([columns[f"Fd{a}_{j}"] for j in range(3)])
    m = np.column_stack([columns[f"Fd{a}_{j}"] for j in range(3, 6)])
    grip = columns[f"grip{a}"]
    normal = np.abs(f[:, 1]) / (2 * grip)
    friction = (np.hypot(f[:, 0], f[:, 2]) + np.abs(m[:, 1]) / (pad / 2)) / (2 * mu * grip)
    tip = np.maximum(np.abs(m[:, 0]), np.abs(m[:, 2])) / (grip * pad)
    return 1 - np.maximum(np.maximum(normal, friction), tip)


def test_the_logged_margins_are_rebuilt_from_the_logged_wrenches(constrained_run: Any) -> None:
    columns = constrained_run.columns
    g = constrained_run.setup.scenario.grasp
    carrying = np.isfinite(columns["friction_margin1"])
    for a in (1, 2):
        rebuilt = _rebuilt_margins(columns, g.friction, g.pad_size, a)
        assert np.allclose(rebuilt[carrying], columns[f"friction_margin{a}"][carrying], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-30, 30), min_size=12, max_size=12),
    st.floats(0.1, 2.0),
    st.floats(1.0, 80.0),
)
def test_friction_margins_are_one_minus_the_worst_usage(
    values: list[float], mu: float, grip: float
) -> None:
    wrenches = np.array(values).reshape(1, 2, 6)
    normals = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    got = friction_margins(wrenches, normals, mu, grip, 0.02)[0]
    columns = {f"Fd{a}_{j}": wrenches[:, a - 1, j] for a in (1, 2) for j in range(6)}
    columns |= {"grip1": np.array([grip]), "grip2": np.array([grip])}
    for a in (1, 2):
        assert math.isclose(got[a - 1], _rebuilt_margins(columns, mu, 0.02, a)[0], abs_tol=1e-12)


def test_the_fast_qp_is_the_librarys(constrained_run: Any) -> None:
    rng = np.random.default_rng(3)
    grasps = PinchGrasps(0.5, 30.0, 0.02, np.tile([0.0, 1.0, 0.0], (2, 1)))
    split = CarrySplit(grasps, "constrained", [np.full(7, 87.0)] * 2)
    for _ in range(10):
        biases = [rng.normal(size=7) * 3 for _ in range(2)]
        jacobians = [rng.normal(size=(6, 7)) for _ in range(2)]
        load = np.r_[rng.normal(size=2), 19.6, np.zeros(3)]
        offsets = np.array([[-0.27, 0, 0], [0.27, 0, 0]]) + rng.normal(size=(2, 3)) * 0.01
        found = split.distribute(biases, jacobians, load, offsets)
        assert found is not None
        reference = solve_distribution(split.problem(biases, jacobians, load, offsets))
        assert np.allclose(found[0], reference.wrenches, atol=1e-6)
        torque_energy = sum(float(tau @ tau) for tau in reference.torques)  # Σ|τ|², w |y|² apart
        assert math.isclose(found[1], torque_energy, rel_tol=1e-6)
        margins = friction_margins(found[0], grasps.normals, 0.5, 30.0, 0.02)
        assert margins.min() >= grasps.margin - 1e-7


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.2, 1.0), st.floats(5.0, 60.0))
def test_the_c_split_and_its_warm_start_are_the_numpy_split(
    seed: int, mu: float, grip: float
) -> None:
    """Along a drifting sequence of problems (the warm start reuses the last active set),
    the C build is the NumPy build solved by DAQP."""
    rng = np.random.default_rng(seed)
    grasps = PinchGrasps(mu, grip, 0.02, np.tile([0.0, 1.0, 0.0], (2, 1)), margin=0.2)
    fast = CarrySplit(grasps, "constrained", [np.full(7, 87.0)] * 2)
    plain = CarrySplit(grasps, "constrained", [np.full(7, 87.0)] * 2)
    plain._kernel = None  # the NumPy build, DAQP every step
    biases = [rng.normal(size=7) * 3 for _ in range(2)]
    jacobians = [rng.normal(size=(6, 7)) for _ in range(2)]
    load = np.r_[rng.normal(size=2), 19.6, np.zeros(3)]
    offsets = np.array([[-0.27, 0, 0], [0.27, 0, 0]])
    for _ in range(30):
        for b, j in zip(biases, jacobians, strict=True):
            b += rng.normal(size=7) * 0.05
            j += rng.normal(size=(6, 7)) * 0.005
        got, expected = (
            s.distribute(biases, jacobians, load, offsets) for s in (fast, plain)
        )  # fmt: skip
        assert (got is None) == (expected is None)
        if got is not None and expected is not None:
            assert np.allclose(got[0], expected[0], atol=1e-6 * (1 + np.abs(expected[0]).max()))
            assert math.isclose(got[1], expected[1], rel_tol=1e-6, abs_tol=1e-9)
            assert np.allclose(
                fast.internal, plain.internal, atol=1e-6 * (1 + np.abs(got[0]).max())
            )


def test_the_fused_constrained_step_is_the_numpy_one() -> None:
    """The controller's fused C step with the constrained split and its NumPy path give the
    same commands on the same readings (the plant driven by the fused one)."""
    from tandem.sim.mujoco.plant import Plant

    setup = _setup(_text("constrained"))
    plant = Plant(setup.scene)
    fused, numpy_path = setup.controller(), setup.controller()
    numpy_path.use_kernels = False
    assert type(fused._fused).__name__ == "ConstrainedStep"
    compared = 0
    for step in range(round(1.2 / 0.001)):
        t = step * 0.001
        states = [plant.joint_state(k) for k in range(2)]
        readings = [plant.sensor_reading(k) for k in range(2)]
        command, reference = fused.step(t, states, readings), numpy_path.step(t, states, readings)
        if command.phase == "carry":
            for a, b in zip(command.torques, reference.torques, strict=True):
                assert np.allclose(a, b, atol=1e-8)
            assert np.allclose(command.desired_wrenches, reference.desired_wrenches, atol=1e-9)
            assert command.theta == reference.theta == 0.5
            assert math.isclose(command.energy, reference.energy, rel_tol=1e-9)
            assert math.isclose(command.energy_even, reference.energy_even, rel_tol=1e-9)
            compared += 1
        if command.close_grasp:
            plant.close_grasp()
        plant.set_grip(command.grip)
        plant.step(plant.applied(command.torques), setup.substeps)
    assert compared > 400
    assert all(fused.split.solved[-compared:])


# --- the replay ----------------------------------------------------------------------


def test_scene_xml_and_the_logged_commands_replay_the_run(constrained_run: Any) -> None:
    """Replayed in plain MuJoCo, the logged commands give the logged states, and the
    logged slip (computed from the run's rows at the end) is the slip a meter measures
    live on the replay, step by step."""
    model = mujoco.MjModel.from_xml_string(constrained_run.scene_xml)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    columns = constrained_run.columns
    arms = [
        f"arm{k}/{j}" for k in range(2) for j in constrained_run.setup.scene.arms[k].joint_names
    ]
    motors = [model.actuator(name).id for name in arms]
    grips = [model.actuator(f"arm{k}/tandem_grip").id for k in range(2)]
    qpos = [model.joint(name).qposadr[0] for name in arms]
    fixture = model.equality("fixture").id
    tau = np.column_stack([columns[f"tau{a}_{i}"] for a in (1, 2) for i in range(7)])
    q = np.column_stack([columns[f"q{a}_{i}"] for a in (1, 2) for i in range(7)])
    rows = len(columns["t"])
    scene = constrained_run.setup.scene
    meter = SlipMeter(scene.grasps, scene.pad_bodies)  # slip measured live, step by step
    logged = np.column_stack([columns["true_slip1"], columns["true_slip2"]])
    for row in range(rows - 1):
        data.ctrl[motors] = tau[row]
        data.ctrl[grips] = [columns["grip1"][row], columns["grip2"][row]]
        data.eq_active[fixture] = 0 if columns["grasp_closed"][row] else 1
        mujoco.mj_step(model, data, nstep=constrained_run.setup.substeps)
        assert np.allclose(data.qpos[qpos], q[row + 1], atol=1e-9), row
        points = data.xpos[list(scene.handle_body)]
        touching = pad_wrenches(model, data, scene.pad_geoms, scene.object_geom, points,
                                np.zeros(6))[2] & bool(columns["grasp_closed"][row])  # fmt: skip
        live = meter.slips(data, scene.object_body, touching)
        assert np.allclose(logged[row], live, rtol=0, atol=1e-9), row
    obj = np.array([columns["obj_x"][-1], columns["obj_y"][-1], columns["obj_z"][-1]])
    start = model.joint("object").qposadr[0]  # the centre at the state reached
    assert np.allclose(data.qpos[start : start + 3], obj, atol=1e-9)


# --- the keys ------------------------------------------------------------------------


def _refused(text: str, key: str) -> str:
    with pytest.raises(ScenarioError) as info:
        _setup(text)
    message = str(info.value)
    assert "\n" not in message and key in message, message
    return message


def _grasp(line: str, value: str) -> str:
    return re.sub(rf"^{line} = .*$", f"{line} = {value}", _text(), count=1, flags=re.M)


def test_an_unknown_grasp_kind_is_refused() -> None:
    _refused(_grasp("kind", '"suction"'), "grasp.kind")


def test_a_friction_coefficient_of_zero_is_refused() -> None:
    _refused(_grasp("friction", "0.0"), "grasp.friction")


def test_a_friction_coefficient_above_ten_is_refused() -> None:
    _refused(_grasp("friction", "11.0"), "grasp.friction")


def test_a_grip_of_zero_is_refused() -> None:
    _refused(_grasp("grip", "0.0"), "grasp.grip")


def test_a_pad_larger_than_the_range_is_refused() -> None:
    _refused(_grasp("pad_size", "0.5"), "grasp.pad_size")


def test_a_pad_that_does_not_fit_on_the_face_is_refused() -> None:
    _refused(_grasp("pad_size", "0.08"), "grasp.pad_size")


def test_a_grip_above_the_range_is_refused() -> None:
    _refused(_grasp("grip", "2e4"), "grasp.grip")


def test_a_torsional_friction_above_the_range_is_refused() -> None:
    text = _text().replace("pad_size = 0.02", "pad_size = 0.02\ntorsional_friction = 0.5")
    _refused(text, "grasp.torsional_friction")


def test_a_negative_friction_margin_is_refused() -> None:
    text = _text().replace("friction_margin = 0.2", "friction_margin = -0.1")
    _refused(text, "load.friction_margin")


def test_a_constrained_split_of_three_arms_is_refused() -> None:
    third = (
        '[[arms]]\nmodel = "panda"\nbase = [0.6, 0.8, 0.0]\nyaw = -1.5707963\n'
        "grasp = [0.0, 0.0, 0.0]\n\n"
    )
    text = _text().replace("[sensor]", third + "[sensor]", 1)
    assert "two arms, got 3" in _refused(text, "load.distribution")


def test_a_condim_of_five_is_refused() -> None:
    _refused(_text().replace("pad_size = 0.02", "pad_size = 0.02\ncondim = 5"), "grasp.condim")


def test_an_unknown_cone_is_refused() -> None:
    _refused(_text().replace("pad_size = 0.02", 'pad_size = 0.02\ncone = "square"'), "grasp.cone")


def test_an_unknown_distribution_is_refused() -> None:
    _refused(_text("both"), "load.distribution")


def test_a_friction_margin_of_one_is_refused() -> None:
    _refused(
        _text().replace("friction_margin = 0.2", "friction_margin = 1.0"), "load.friction_margin"
    )


def test_a_constrained_split_without_friction_grasps_is_refused() -> None:
    message = _refused(_grasp("kind", '"weld"'), "load.distribution")
    assert "friction" in message


def test_a_friction_grasp_of_a_cylinder_is_refused() -> None:
    text = (
        _text()
        .replace('shape = "box"', 'shape = "cylinder"')
        .replace("size = [0.6, 0.05, 0.05]", "size = [0.03, 0.6]")
    )
    _refused(text, "grasp.kind")


def test_the_weld_default_builds_no_pads() -> None:
    text = _text("paper").replace('kind = "friction"', "")  # the default kind: weld
    setup = _setup(text)
    assert not setup.scene.friction and setup.pinch is None
    assert "tandem_pad" not in setup.scene.xml and "noslip" not in setup.scene.xml
