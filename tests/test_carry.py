"""The carry controller's pieces: min-jerk paths, rotations, the pair split, the kernels.

References are independent: finite differences for the path's derivatives, Rodrigues'
inverse for the rotation log, tandem.load.split for the pair split, and the NumPy path
of the controller for its C kernels.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem._native import AVAILABLE
from tandem._so3 import cross3
from tandem.control.path import (
    MinJerkPath,
    min_jerk,
    rotation_exp,
    rotation_log,
    waypoints_from,
)
from tandem.control.wrist import sensor_wrench
from tandem.errors import InputError
from tandem.load import split
from tandem.load.pair import pair_basis, split_pair

finite = st.floats(-10.0, 10.0, allow_nan=False)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)
vec6 = st.lists(finite, min_size=6, max_size=6).map(np.array)


@given(st.floats(0.01, 0.99))
def test_min_jerk_derivatives_match_finite_differences(tau: float) -> None:
    h = 1e-6
    s, ds, dds = min_jerk(tau)
    assert ds == pytest.approx((min_jerk(tau + h)[0] - min_jerk(tau - h)[0]) / (2 * h), abs=1e-6)
    assert dds == pytest.approx((min_jerk(tau + h)[1] - min_jerk(tau - h)[1]) / (2 * h), abs=1e-5)
    assert 0.0 <= s <= 1.0


def test_min_jerk_path_starts_and_ends_at_rest() -> None:
    path = MinJerkPath.through(waypoints_from([0, 0, 0], [[0, 0, 0.2], [0, 0.3, 0.2]]), [2, 4], 1.0)
    for t in (0.0, 1.0, 3.0, 7.0, 9.0):
        _, v, a = path.at(t)
        assert np.allclose(v, 0.0, atol=1e-12) and np.allclose(a, 0.0, atol=1e-12)
    assert path.at(3.0)[0] == pytest.approx([0, 0, 0.2])
    assert path.at(100.0)[0] == pytest.approx([0, 0.3, 0.2])
    assert path.end_time == pytest.approx(7.0)


@pytest.mark.parametrize(
    ("points", "durations"),
    [([[0, 0, 0], [1, 0, 0]], [0.0]), ([[0, 0, 0], [1, 0, 0]], [1.0, 2.0]), ([[0, 0]], [])],
)
def test_bad_paths_are_refused(points: list, durations: list) -> None:
    with pytest.raises(InputError):
        MinJerkPath.through(points, durations)


unit3 = vec3.filter(lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: v / np.linalg.norm(v))


@given(unit3, st.floats(1e-6, np.pi - 1e-3))
def test_rotation_log_inverts_exp(axis: np.ndarray, angle: float) -> None:
    vector = angle * axis
    assert rotation_log(rotation_exp(vector)) == pytest.approx(vector, abs=1e-9)


@given(vec3, vec3)
def test_cross3_is_the_cross_product(a: np.ndarray, b: np.ndarray) -> None:
    assert cross3(a, b) == pytest.approx(np.cross(a, b), abs=1e-12)


@given(vec6, st.floats(-1.0, 2.0), vec6, vec3, vec3)
def test_split_pair_is_eq_31_with_eq_29(
    load: np.ndarray, theta: float, internal: np.ndarray, r1: np.ndarray, r2: np.ndarray
) -> None:
    offsets = np.stack((r1, r2))
    assert split_pair(load, theta, internal, offsets) == pytest.approx(
        split(load, theta, internal, offsets), abs=1e-9
    )
    moved, _ = pair_basis(load, internal, offsets)
    assert moved[:, :3] == pytest.approx(np.stack((load[:3], load[:3])))


def test_sensor_wrench_is_minus_the_rotated_reading() -> None:
    rotation = rotation_exp(np.array([0.3, -0.2, 0.5]))
    reading = np.arange(6.0)
    wrench = sensor_wrench(reading, rotation)
    assert wrench[:3] == pytest.approx(-rotation @ reading[:3])
    assert wrench[3:] == pytest.approx(-rotation @ reading[3:])


def _build(name: str) -> object:
    """The setup of the scenario ``scenarios/<name>.toml`` (the controller's factory)."""
    from tandem.sim import load_scenario
    from tandem.sim.mujoco.setup import build_setup

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    return build_setup(load_scenario(root / "scenarios" / f"{name}.toml"))


def _assert_same_command(fast: object, slow: object, arms: int) -> None:
    """Two carry commands agree: scalars, wrenches and every arm's torques."""
    for name in ("theta", "energy", "energy_even", "lyapunov", "position_error", "force_error"):
        assert getattr(fast, name) == pytest.approx(getattr(slow, name), rel=1e-10, abs=1e-12)
    for name in ("desired_wrenches", "load_wrench", "wrenches", "offsets", "shares"):
        assert getattr(fast, name) == pytest.approx(getattr(slow, name), rel=1e-10, abs=1e-10)
    for k in range(arms):
        assert fast.torques[k] == pytest.approx(slow.torques[k], rel=1e-10, abs=1e-9)  # type: ignore[attr-defined]


def _fast_and_slow(setup: object, mass: float, com: np.ndarray) -> list:
    """Two controllers of a setup past the identification with the load (m̂, ĉ): the
    first on the C kernels, the second on the NumPy path."""
    controllers = [setup.controller(), setup.controller()]  # type: ignore[attr-defined]
    for controller in controllers:
        controller.assume_load(mass, com)
        controller._closed = True
    controllers[1].use_kernels = False
    return controllers


def _near(grasp_q: list, rng: np.random.Generator) -> tuple[list, list]:
    """Joint states near the grasp configurations, and random wrist readings."""
    states = [(q + 0.05 * rng.normal(size=q.size), 0.3 * rng.normal(size=q.size)) for q in grasp_q]
    return states, [5.0 * rng.normal(size=6) for _ in grasp_q]


@pytest.fixture(scope="module")
def setup() -> object:
    return _build("beam_carry")


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_carry_kernels_equal_the_numpy_path(setup: object, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mass = 0.5 + 3.0 * rng.random()
    com = np.array([0.3, 0.0, 0.0]) + 0.02 * rng.normal(size=3)
    controllers = _fast_and_slow(setup, mass, com)
    grasp_q = setup.grasp_q  # type: ignore[attr-defined]
    states, readings = _near(grasp_q, rng)
    t = 3.0 + 6.0 * rng.random()
    fast, slow = (c.step(t, states, readings) for c in controllers)
    _assert_same_command(fast, slow, 2)
    assert fast.energy <= fast.energy_even * (1.0 + 1e-12)  # θ* minimises eq 36


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 2.99))
def test_positioning_kernel_equals_the_numpy_path(setup: object, seed: int, t: float) -> None:
    """Before the carry (approach, identification hold) both arms run the positioning PD."""
    rng = np.random.default_rng(seed)
    controllers = [setup.controller(), setup.controller()]  # type: ignore[attr-defined]
    controllers[1].use_kernels = False
    grasp_q = setup.grasp_q  # type: ignore[attr-defined]
    states = [(grasp_q[k] + 0.1 * rng.normal(size=7), 0.5 * rng.normal(size=7)) for k in range(2)]
    readings = [5.0 * rng.normal(size=6) for _ in range(2)]
    fast, slow = (c.step(t, states, readings) for c in controllers)
    assert fast.phase == slow.phase != "carry"
    for k in range(2):
        assert fast.torques[k] == pytest.approx(slow.torques[k], rel=1e-10, abs=1e-9)
    assert fast.position_error == pytest.approx(slow.position_error, rel=1e-10, abs=1e-13)
    assert fast.energy == pytest.approx(slow.energy, rel=1e-10)
    assert fast.wrenches == pytest.approx(slow.wrenches, rel=1e-10, abs=1e-10)
    assert fast.close_grasp == slow.close_grasp


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_identification_reads_the_same_through_the_kernels(setup: object, seed: int) -> None:
    """The readings summed at the leader's grasp, and its grasp pose, that identify_load
    gets during the hold: the same from the kernels as from the NumPy path."""
    rng = np.random.default_rng(seed)
    controllers = [setup.controller(), setup.controller()]  # type: ignore[attr-defined]
    controllers[1].use_kernels = False
    plan = controllers[0].plan
    grasp_q = setup.grasp_q  # type: ignore[attr-defined]
    start = plan.close_time + 0.5 * plan.identify_time
    for t in np.linspace(start, plan.carry_time, 6, endpoint=False):
        states, readings = _near(grasp_q, rng)
        for controller in controllers:
            controller.step(float(t), states, readings)
    fast, slow = (c._id for c in controllers)
    assert len(fast.readings) == len(slow.readings) == 6
    for a, b in zip(fast.readings + fast.poses, slow.readings + slow.poses, strict=True):
        assert a == pytest.approx(b, rel=1e-10, abs=1e-10)


@pytest.fixture(scope="module")
def plate() -> object:
    return _build("three_arm_plate")


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_team_kernels_equal_the_numpy_path(plate: object, seed: int) -> None:
    """Three arms: the N-arm kernels (shares, laws, V) against the NumPy path."""
    rng = np.random.default_rng(seed)
    mass, com = 0.5 + 4.0 * rng.random(), 0.02 * rng.normal(size=3)
    controllers = _fast_and_slow(plate, mass, com)
    grasp_q = plate.grasp_q  # type: ignore[attr-defined]
    states, readings = _near(grasp_q, rng)
    t = 3.0 + 5.0 * rng.random()
    fast, slow = (c.step(t, states, readings) for c in controllers)
    _assert_same_command(fast, slow, 3)


@pytest.fixture(scope="module")
def asymmetric() -> object:
    return _build("asymmetric_carry")


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_fused_step_of_a_panda_and_a_ur5_equals_the_numpy_path(
    asymmetric: object, seed: int
) -> None:
    """Arms of 7 and 6 joints, the internal wrench, and times past the path's end."""
    rng = np.random.default_rng(seed)
    mass = 0.5 + 3.0 * rng.random()
    com = 0.02 * rng.normal(size=3)
    controllers = _fast_and_slow(asymmetric, mass, com)
    grasp_q = asymmetric.grasp_q  # type: ignore[attr-defined]
    states, readings = _near(grasp_q, rng)
    plan = controllers[0].plan
    t = plan.carry_time + (plan.path.end_time - plan.carry_time + 2.0) * rng.random()
    fast, slow = (c.step(t, states, readings) for c in controllers)
    _assert_same_command(fast, slow, 2)


@pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")
def test_the_fused_step_is_what_the_carry_phase_runs(setup: object) -> None:
    controller = setup.controller()  # type: ignore[attr-defined]
    assert controller._fused is not None
    controller.assume_load(2.0, np.array([0.3, 0.0, 0.0]))
    grasp_q = setup.grasp_q  # type: ignore[attr-defined]
    states = [(q, np.zeros(q.size)) for q in grasp_q]
    command = controller.step(controller.plan.carry_time + 1.0, states, [np.zeros(6)] * 2)
    first = command.torques[0].copy()
    controller.step(controller.plan.carry_time + 2.0, states, [np.ones(6)] * 2)
    assert np.array_equal(command.torques[0], first)  # a command is not overwritten later
