"""The constrained distribution: closed form where nothing binds, cvxpy where limits bind."""

from __future__ import annotations

import math
from types import SimpleNamespace

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import (
    InfeasibleDistribution,
    InputError,
    NonFiniteError,
    NotPositiveDefiniteError,
    ShapeError,
    SingularityError,
)
from tandem.load import (
    DistributionProblem,
    FrictionCone,
    distribute,
    optimal_split,
    optimal_theta,
)
from test_load_reference import energy_ref, grasp, random_arms, random_spd, random_wrench

SEEDS = st.integers(0, 2**32 - 1)


def _kkt(bs, js, f_o, offsets=None, weights=None):
    """The unconstrained optimum over all 6N components, from its KKT system."""
    arms = len(bs)
    w = grasp(offsets, arms)
    qs = weights or [np.eye(len(b)) for b in bs]
    h = np.zeros((6 * arms, 6 * arms))
    g = np.zeros(6 * arms)
    for k in range(arms):
        h[6 * k : 6 * k + 6, 6 * k : 6 * k + 6] = js[k] @ qs[k] @ js[k].T
        g[6 * k : 6 * k + 6] = js[k] @ qs[k] @ bs[k]
    kkt = np.block([[h, w.T], [w, np.zeros((6, 6))]])
    sol = np.linalg.solve(kkt, np.concatenate([g, f_o]))
    return sol[: 6 * arms].reshape(arms, 6)


def _cvxpy(bs, js, f_o, *, limits=None, bounds=None, offsets=None, weights=None, cones=None):
    """The same QP written directly over the wrenches (cvxpy + clarabel, reference only)."""
    arms = len(bs)
    w = grasp(offsets, arms)
    proj = np.eye(6 * arms) - np.linalg.pinv(w) @ w
    f = cp.Variable(6 * arms)
    taus = [bs[k] - js[k].T @ f[6 * k : 6 * k + 6] for k in range(arms)]
    qs = weights or [np.eye(len(b)) for b in bs]
    cons = [w @ f == f_o]
    if limits is not None:
        cons += [cp.abs(t) <= lim for t, lim in zip(taus, limits, strict=True)]
    if bounds is not None:
        low, high = (np.broadcast_to(b, (arms, 6)).reshape(-1) for b in bounds)
        internal = proj @ f
        fin_l, fin_h = np.isfinite(low), np.isfinite(high)
        if fin_l.any():
            cons.append(internal[fin_l] >= low[fin_l])
        if fin_h.any():
            cons.append(internal[fin_h] <= high[fin_h])
    for k, (normal, mu) in (cones or {}).items():
        n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        force = f[6 * k : 6 * k + 3]
        fn = n @ force
        cons.append(cp.norm(force - fn * n) <= mu * fn)
    obj = sum(cp.quad_form(t, q) for t, q in zip(taus, qs, strict=True))
    problem = cp.Problem(cp.Minimize(obj), cons)
    problem.solve(solver=cp.CLARABEL)
    if f.value is None:
        return None, float(problem.value)  # inf: infeasible
    return np.asarray(f.value).reshape(arms, 6), float(problem.value)


def _instance(rng, sizes, *, bias_scale=10.0):
    bs, js = random_arms(rng, sizes, bias_scale=bias_scale)
    return bs, js, random_wrench(rng)


def _drawn(seed, arms, offsets, weights):
    """A random N-arm instance with 6–7 joints per arm, and optional offsets and weights."""
    rng = np.random.default_rng(seed)
    sizes = rng.integers(6, 8, arms)
    bs, js, f_o = _instance(rng, sizes)
    off = rng.normal(0.0, 0.4, (arms, 3)) if offsets else None
    ws = [random_spd(rng, n) for n in sizes] if weights else None
    return sizes, bs, js, f_o, off, ws


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS, arms=st.integers(2, 4), offsets=st.booleans(), weights=st.booleans())
def test_equals_the_closed_form_where_no_constraint_is_active(seed, arms, offsets, weights):
    sizes, bs, js, f_o, off, ws = _drawn(seed, arms, offsets, weights)
    want = _kkt(bs, js, f_o, off, ws)
    free = distribute(bs, js, f_o, torque_limits=None, offsets=off, weights=ws)
    assert free.solver == "closed form" and free.found
    np.testing.assert_allclose(free.wrenches, want, rtol=1e-8, atol=1e-8)
    roomy = distribute(
        bs, js, f_o, torque_limits=[np.full(n, 1e6) for n in sizes], offsets=off, weights=ws
    )
    assert roomy.solver == "daqp" and roomy.active == ()
    np.testing.assert_allclose(roomy.wrenches, want, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(grasp(off, arms) @ roomy.wrenches.reshape(-1), f_o, atol=1e-9)
    assert roomy.energy == pytest.approx(energy_ref(bs, js, want, ws), rel=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS, arms=st.integers(2, 3), offsets=st.booleans(), weights=st.booleans())
def test_matches_cvxpy_where_torque_limits_bind(seed, arms, offsets, weights):
    sizes, bs, js, f_o, off, ws = _drawn(seed, arms, offsets, weights)
    free = distribute(bs, js, f_o, torque_limits=None, offsets=off, weights=ws)
    # limits at 85 % of the unconstrained peak torque of each arm: some must bind
    limits = [np.full(n, 0.85 * np.abs(t).max()) for n, t in zip(sizes, free.torques, strict=True)]
    try:
        got = distribute(bs, js, f_o, torque_limits=limits, offsets=off, weights=ws)
    except InfeasibleDistribution:
        _, value = _cvxpy(bs, js, f_o, limits=limits, offsets=off, weights=ws)
        assert not math.isfinite(value)  # cvxpy agrees: infeasible
        return
    want, value = _cvxpy(bs, js, f_o, limits=limits, offsets=off, weights=ws)
    assert want is not None, "cvxpy finds the problem infeasible, tandem does not"
    assert got.active, "the limits were meant to bind"
    assert got.energy == pytest.approx(value, rel=1e-5)
    np.testing.assert_allclose(got.wrenches, want, atol=1e-3 * (1 + np.abs(want).max()))
    for t, lim in zip(got.torques, limits, strict=True):
        assert np.all(np.abs(t) <= lim + 1e-6)
    assert got.energy >= free.energy - 1e-9


def test_internal_bounds_match_cvxpy():
    rng = np.random.default_rng(5)
    bs, js, f_o = _instance(rng, [7, 7])
    free = distribute(bs, js, f_o, torque_limits=None)
    squeeze = free.internal[0, 0]
    # a minimum grip along x beyond the free optimum, and a ceiling on arm 2's torque z
    low = np.full((2, 6), -np.inf)
    high = np.full((2, 6), np.inf)
    low[0, 0] = squeeze + 5.0
    high[1, 5] = free.internal[1, 5] - 1.0
    got = distribute(bs, js, f_o, torque_limits=None, internal_bounds=(low, high))
    want, value = _cvxpy(bs, js, f_o, bounds=(low, high))
    assert got.energy == pytest.approx(value, rel=1e-6)
    np.testing.assert_allclose(got.wrenches, want, atol=1e-4)
    assert got.internal[0, 0] == pytest.approx(squeeze + 5.0, abs=1e-6)
    assert set(got.active) == {"internal_bounds[0][0]", "internal_bounds[1][5]"}
    # the internal wrench is the projection onto null(W): (F_1 − F_2)/2 for eq 28
    np.testing.assert_allclose(got.internal[0], (got.wrenches[0] - got.wrenches[1]) / 2, atol=1e-12)


def test_internal_bounds_with_offsets_and_three_arms_match_cvxpy():
    rng = np.random.default_rng(6)
    bs, js, f_o = _instance(rng, [7, 6, 7])
    off = rng.normal(0.0, 0.4, (3, 3))
    bounds = (-2.0, 2.0)  # every internal component within ±2
    got = distribute(bs, js, f_o, torque_limits=None, internal_bounds=bounds, offsets=off)
    want, value = _cvxpy(bs, js, f_o, bounds=bounds, offsets=off)
    assert got.energy == pytest.approx(value, rel=1e-6)
    np.testing.assert_allclose(got.wrenches, want, atol=1e-4)
    assert np.all(np.abs(got.internal) <= 2.0 + 1e-6)


def test_friction_cone_is_between_the_true_cones():
    rng = np.random.default_rng(7)
    bs, js, f_o = _instance(rng, [7, 7])
    normals = {0: (1.0, 0.0, 0.2), 1: (-1.0, 0.1, 0.0)}
    mu, facets = 0.5, 6
    cones = [FrictionCone(normals[0], mu, facets), FrictionCone(normals[1], mu, facets)]
    got = distribute(bs, js, f_o, torque_limits=None, friction=cones)
    _, outer = _cvxpy(bs, js, f_o, cones={k: (n, mu) for k, n in normals.items()})
    _, inner = _cvxpy(
        bs, js, f_o, cones={k: (n, mu * math.cos(math.pi / facets)) for k, n in normals.items()}
    )
    assert outer * (1 - 1e-6) <= got.energy <= inner * (1 + 1e-6)
    for k, n in normals.items():
        n = np.asarray(n) / np.linalg.norm(n)
        force = got.wrenches[k, :3]
        fn = force @ n
        assert fn >= -1e-9 and np.linalg.norm(force - fn * n) <= mu * fn + 1e-6


def test_minimum_grip_is_respected():
    rng = np.random.default_rng(8)
    bs, js, f_o = _instance(rng, [7, 7])
    cones = [FrictionCone((1.0, 0.0, 0.0), 0.8, 4, min_normal=40.0), None]
    got = distribute(bs, js, f_o, torque_limits=None, friction=cones)
    assert got.wrenches[0, 0] >= 40.0 - 1e-6
    assert "friction[0].min_normal" in got.active


def test_saves_energy_over_the_theta_only_split():
    rng = np.random.default_rng(9)
    for _ in range(20):
        bs, js, f_o = _instance(rng, [7, 7])
        full = distribute(bs, js, f_o, torque_limits=None)
        theta_only = optimal_split(bs, js, f_o)
        assert full.energy <= theta_only.energy + 1e-9


def test_torque_limits_from_arm_models():
    rng = np.random.default_rng(10)
    bs, js, f_o = _instance(rng, [7, 7])
    arm = SimpleNamespace(effort_limit=np.array([87.0, 87, 87, 87, 12, 12, 12]))
    by_model = distribute(bs, js, f_o, torque_limits=(arm, arm))
    by_array = distribute(bs, js, f_o, torque_limits=(arm.effort_limit, arm.effort_limit))
    np.testing.assert_array_equal(by_model.wrenches, by_array.wrenches)
    scalar = distribute(bs, js, f_o, torque_limits=(12.0, None))
    assert np.all(np.abs(scalar.torques[0]) <= 12.0 + 1e-6)
    assert all(label.startswith("torque_limits[0]") for label in scalar.problem.labels)


def test_panda_effort_limits():
    robots = pytest.importorskip("tandem.robots")
    try:
        arm = robots.load("panda")
    except Exception as exc:  # pragma: no cover (robot data not installed)
        pytest.skip(f"no panda model: {exc}")
    rng = np.random.default_rng(11)
    dyn = [arm.dynamics(arm.random_configuration(rng), np.zeros(arm.nv)) for _ in range(2)]
    bs = [d.bias for d in dyn]
    js = [d.jacobian for d in dyn]
    f_o = np.array([0.0, 0.0, -9.81 * 8.0, 0.0, 0.0, 0.0])
    got = distribute(bs, js, f_o, torque_limits=(arm, arm))
    for t in got.torques:
        assert np.all(np.abs(t) <= arm.effort_limit + 1e-6)
    np.testing.assert_allclose(got.wrenches.sum(axis=0), f_o, atol=1e-9)


def test_qpsolvers_backend_agrees_with_daqp():
    rng = np.random.default_rng(12)
    bs, js, f_o = _instance(rng, [7, 7])
    free = distribute(bs, js, f_o, torque_limits=None)
    limits = [np.full(7, 0.8 * np.abs(t).max()) for t in free.torques]
    fast = distribute(bs, js, f_o, torque_limits=limits)
    other = distribute(bs, js, f_o, torque_limits=limits, solver="quadprog")
    assert other.solver == "quadprog" and other.found
    np.testing.assert_allclose(other.wrenches, fast.wrenches, atol=1e-6)
    with pytest.raises(InputError, match="available"):
        distribute(bs, js, f_o, torque_limits=limits, solver="nope")


def test_problem_is_inspectable():
    rng = np.random.default_rng(13)
    bs, js, f_o = _instance(rng, [7, 7])
    got = distribute(bs, js, f_o, torque_limits=(30.0, 30.0))
    p = got.problem
    assert isinstance(p, DistributionProblem)
    assert len(p.labels) == p.constraints.shape[0] == 14
    y = np.linalg.lstsq(p.basis, (got.wrenches - p.particular).reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(p.wrenches(y), got.wrenches, atol=1e-10)
    assert p.energy(y) == pytest.approx(got.energy, rel=1e-9)
    qp = p.to_qpsolvers()
    assert qp.G.shape[0] == 28


# --- failures -----------------------------------------------------------------------


def test_infeasible_torque_limits_name_the_joint():
    rng = np.random.default_rng(14)
    bs, js, f_o = _instance(rng, [7, 7])
    bs[0][4] = 50.0  # a bias torque on arm 0's joint 4 that no wrench can cancel ...
    js[0][:, 4] = 0.0  # ... because the joint does not feel the end-effector wrench
    with pytest.raises(InfeasibleDistribution) as info:
        distribute(bs, js, f_o, torque_limits=(np.full(7, 30.0), np.full(7, 30.0)))
    assert info.value.violated == "torque_limits[0][4]"
    assert isinstance(info.value.problem, DistributionProblem)
    assert "torque_limits[0][4] by 20" in str(info.value)


def test_infeasible_with_a_qpsolvers_backend_too():
    rng = np.random.default_rng(15)
    bs, js, f_o = _instance(rng, [7, 7])
    with pytest.raises(InfeasibleDistribution) as info:
        distribute(bs, js, 100 * f_o, torque_limits=(1.0, 1.0), solver="quadprog")
    assert info.value.violated.startswith("torque_limits[")


def test_grip_against_a_squeeze_ceiling_is_infeasible():
    rng = np.random.default_rng(16)
    bs, js, f_o = _instance(rng, [7, 7])
    f_o = np.zeros(6)
    cones = [FrictionCone((1.0, 0.0, 0.0), 0.5, min_normal=30.0), None]
    high = np.full((2, 6), np.inf)
    high[0, 0] = 10.0  # arm 0's internal force along x at most 10 N, but the grip needs 30
    with pytest.raises(InfeasibleDistribution) as info:
        distribute(bs, js, f_o, torque_limits=None, friction=cones, internal_bounds=(None, high))
    assert info.value.violated in {"friction[0].min_normal", "internal_bounds[0][0]"}
    assert "friction[0].min_normal" in str(info.value) or "internal_bounds[0][0]" in str(info.value)


@pytest.mark.parametrize("with_limits", [True, False])
def test_singular_jacobians_are_refused(with_limits):
    rng = np.random.default_rng(17)
    bs, js, f_o = _instance(rng, [7, 7])
    for j in js:
        j[2] = 0.0  # no arm feels a z force: the z internal force is free, the optimum not unique
    with pytest.raises(SingularityError, match="not unique"):
        distribute(bs, js, f_o, torque_limits=(1e3, 1e3) if with_limits else None)


def test_one_singular_arm_is_fine():
    rng = np.random.default_rng(18)
    bs, js, f_o = _instance(rng, [7, 7])
    js[0][2] = 0.0
    got = distribute(bs, js, f_o, torque_limits=None)
    np.testing.assert_allclose(got.wrenches, _kkt(bs, js, f_o), atol=1e-8)


def test_bad_limits():
    rng = np.random.default_rng(19)
    bs, js, f_o = _instance(rng, [7, 7])
    with pytest.raises(InputError, match="≥ 0"):
        distribute(bs, js, f_o, torque_limits=(np.full(7, -1.0), np.full(7, 10.0)))
    with pytest.raises(InputError, match="joint 3"):
        distribute(
            bs, js, f_o, torque_limits=(np.full(7, 10.0), np.array([1.0, 1, 1, -1, 1, 1, 1]))
        )
    with pytest.raises(NonFiniteError, match="torque_limits\\[1\\]"):
        distribute(bs, js, f_o, torque_limits=(np.full(7, 10.0), np.full(7, np.nan)))
    with pytest.raises(ShapeError, match="torque_limits\\[0\\]"):
        distribute(bs, js, f_o, torque_limits=(np.full(6, 10.0), np.full(7, 10.0)))
    with pytest.raises(ShapeError, match="2 entries"):
        distribute(bs, js, f_o, torque_limits=(10.0,))
    with pytest.raises(InputError, match="lower > upper"):
        distribute(bs, js, f_o, torque_limits=None, internal_bounds=(1.0, -1.0))
    with pytest.raises(ShapeError, match="pair"):
        distribute(bs, js, f_o, torque_limits=None, internal_bounds=np.ones(6))
    with pytest.raises(InputError, match="facets"):
        distribute(
            bs, js, f_o, torque_limits=None, friction=[FrictionCone((1, 0, 0), 0.5, 2), None]
        )
    with pytest.raises(InputError, match="coefficient"):
        distribute(bs, js, f_o, torque_limits=None, friction=[FrictionCone((1, 0, 0), 0.0), None])
    with pytest.raises(InputError, match="non-zero"):
        distribute(bs, js, f_o, torque_limits=None, friction=[FrictionCone((0, 0, 0), 0.5), None])
    with pytest.raises(InputError, match="FrictionCone"):
        distribute(bs, js, f_o, torque_limits=None, friction=[(1, 0, 0), None])


@pytest.mark.parametrize("where", ["b1", "j0", "wrench"])
def test_non_finite_inputs_are_named(where):
    rng = np.random.default_rng(20)
    bs, js, f_o = _instance(rng, [7, 7])
    names = {"b1": "biases\\[1\\]", "j0": "jacobians\\[0\\]", "wrench": "wrench"}
    target = {"b1": bs[1], "j0": js[0], "wrench": f_o}[where]
    target.flat[2] = np.nan
    with pytest.raises(NonFiniteError, match=names[where]):
        distribute(bs, js, f_o, torque_limits=(30.0, 30.0))


def test_bad_shapes():
    rng = np.random.default_rng(21)
    bs, js, f_o = _instance(rng, [7, 7])
    with pytest.raises(ShapeError, match="jacobians\\[1\\]"):
        distribute(bs, [js[0], js[1].T], f_o, torque_limits=None)
    with pytest.raises(ShapeError, match="wrench"):
        distribute(bs, js, np.ones(3), torque_limits=None)
    with pytest.raises(InputError, match="offsets"):
        distribute(bs, js, f_o, torque_limits=None, offsets=np.zeros((3, 3)))
    with pytest.raises(NotPositiveDefiniteError):
        distribute(bs, js, f_o, torque_limits=None, weights=(np.eye(7), -np.eye(7)))


def test_consistent_with_optimal_theta_when_the_split_is_forced():
    # with the internal wrench pinned to zero the QP can only choose how much of F_o each
    # arm carries along the eq 28 split direction... which is not a constraint distribute
    # has; but with symmetric arms both optima are the even split.
    rng = np.random.default_rng(22)
    bs, js, f_o = _instance(rng, [7, 7])
    got = distribute([bs[0], bs[0]], [js[0], js[0]], f_o, torque_limits=None)
    np.testing.assert_allclose(got.wrenches[0], got.wrenches[1], atol=1e-9)
    assert optimal_theta([bs[0], bs[0]], [js[0], js[0]], f_o) == pytest.approx(0.5)


def test_one_limit_shared_by_every_arm():
    rng = np.random.default_rng(23)
    bs, js, f_o = _instance(rng, [7, 7])
    arm = SimpleNamespace(effort_limit=np.full(7, 30.0))
    per_arm = distribute(bs, js, f_o, torque_limits=(np.full(7, 30.0), np.full(7, 30.0)))
    for shared in (np.full(7, 30.0), [30.0] * 7, 30.0, arm):
        got = distribute(bs, js, f_o, torque_limits=shared)
        # the per-arm call may run in the C kernel and the shared one in NumPy: equal to
        # rounding
        np.testing.assert_allclose(got.wrenches, per_arm.wrenches, rtol=1e-12, atol=1e-12)
    with pytest.raises(ShapeError, match="2 entries"):
        distribute(bs, js, f_o, torque_limits=[30.0, 30.0, 30.0])


def test_closed_form_problem_has_no_rows():
    rng = np.random.default_rng(24)
    bs, js, f_o = _instance(rng, [7, 7])
    got = distribute(bs, js, f_o, torque_limits=None)
    assert got.problem.constraints.shape == (0, 6) and got.problem.labels == ()
    assert got.active == () and got.multipliers is None
    qp = got.problem.to_qpsolvers()
    assert qp.G is None


def test_zero_torque_limits_are_infeasible_not_nan():
    # DAQP gives up on equal bounds (an over-determined active set); the verdict must
    # still be a clear InfeasibleDistribution, never found=False with NaN wrenches.
    rng = np.random.default_rng(77)
    bs, js, f_o = _instance(rng, [7, 7])
    for limit in (0.0, 1e-12):
        with pytest.raises(InfeasibleDistribution) as info:
            distribute(bs, js, f_o, torque_limits=(np.full(7, limit), np.full(7, limit)))
        assert info.value.violated is not None and info.value.problem is not None


def test_equal_internal_bounds_pin_the_internal_wrench():
    rng = np.random.default_rng(78)
    bs, js, f_o = _instance(rng, [7, 7])
    pinned = np.array([[0.5] * 6, [-0.5] * 6])
    got = distribute(bs, js, f_o, torque_limits=None, internal_bounds=(pinned, pinned))
    assert got.found
    np.testing.assert_allclose(got.internal, pinned, atol=1e-9)


def test_the_problem_keeps_its_own_copy_of_the_wrench():
    rng = np.random.default_rng(79)
    bs, js, f_o = _instance(rng, [7, 7])
    got = distribute(bs, js, f_o, torque_limits=(np.full(7, 50.0), np.full(7, 50.0)))
    before = got.internal.copy()
    f_o[:] = 0.0
    np.testing.assert_array_equal(got.internal, before)


# --- build, then solve ------------------------------------------------------------------


@pytest.mark.parametrize("case", ["kernel", "offsets", "weights", "closed", "quadprog"])
def test_build_then_solve_equals_distribute(case):
    from tandem.load import build_distribution, solve_distribution

    rng = np.random.default_rng(90)
    bs, js, f_o = _instance(rng, [7, 7])
    kw = {"torque_limits": (np.full(7, 40.0), np.full(7, 40.0))}
    solver = "quadprog" if case == "quadprog" else "daqp"
    if case == "offsets":
        kw["offsets"] = rng.normal(0.0, 0.4, (2, 3))
    if case == "weights":
        kw["weights"] = (random_spd(rng, 7), 2.0)
    if case == "closed":
        kw["torque_limits"] = None
    problem = build_distribution(bs, js, f_o, **kw)
    assert isinstance(problem, DistributionProblem)
    two_step = solve_distribution(problem, solver=solver)
    one_call = distribute(bs, js, f_o, solver=solver, **kw)
    assert two_step.found and one_call.found
    np.testing.assert_allclose(two_step.wrenches, one_call.wrenches, rtol=1e-12, atol=1e-12)
    assert two_step.energy == pytest.approx(one_call.energy, rel=1e-12)
    assert two_step.problem is problem
    # the torques and the energy are those of the problem's own τ = c − G y
    tau = np.concatenate(two_step.torques)
    y = np.linalg.lstsq(problem.basis, (two_step.wrenches - problem.particular).ravel())[0]
    np.testing.assert_allclose(tau, problem.torques_at_zero - problem.torque_map @ y, atol=1e-9)
    assert problem.energy(y) == pytest.approx(two_step.energy, rel=1e-9, abs=1e-9)


def test_the_kernel_fills_the_builders_arrays_once():
    from tandem.load import build_distribution

    rng = np.random.default_rng(91)
    bs, js, f_o = _instance(rng, [7, 6])
    problem = build_distribution(bs, js, f_o, torque_limits=(30.0 * np.ones(7), np.full(6, 30.0)))
    # one G: the torque rows are the torque map itself, not a second assembly
    assert problem.constraints is problem.torque_map
    assert problem.even_share and problem.sizes == (7, 6)
    np.testing.assert_allclose(problem.hessian, problem.torque_map.T @ problem.torque_map)


def test_a_problem_is_built_by_keyword_only():
    from tandem.load import build_distribution

    rng = np.random.default_rng(92)
    bs, js, f_o = _instance(rng, [7, 7])
    problem = build_distribution(bs, js, f_o, torque_limits=None)
    with pytest.raises(TypeError):
        DistributionProblem(problem.hessian, problem.gradient)  # type: ignore[misc]


def test_solve_refuses_an_unknown_solver():
    from tandem.load import build_distribution, solve_distribution

    rng = np.random.default_rng(93)
    bs, js, f_o = _instance(rng, [7, 7])
    problem = build_distribution(bs, js, f_o, torque_limits=(30.0, 30.0))
    with pytest.raises(InputError, match="available"):
        solve_distribution(problem, solver="nope")


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, limit=st.floats(0.0, 40.0), solver=st.sampled_from(["daqp", "quadprog"]))
def test_one_failure_channel_a_result_is_always_a_finite_solution(seed, limit, solver):
    rng = np.random.default_rng(seed)
    bs, js, f_o = _instance(rng, [7, 7])
    try:
        got = distribute(bs, js, f_o, torque_limits=(limit, limit), solver=solver)
    except InfeasibleDistribution as exc:
        assert exc.violated is not None and exc.violated.startswith("torque_limits[")
        assert "unknown" not in str(exc) and "nan" not in str(exc)
        return
    assert got.found
    assert np.isfinite(got.wrenches).all() and math.isfinite(got.energy)
    assert all(np.isfinite(t).all() for t in got.torques)
    assert all(np.all(np.abs(t) <= limit + 1e-6 * (1 + limit)) for t in got.torques)


@pytest.mark.parametrize(
    ("where", "scale"),
    [("biases", 1e300), ("jacobians", 1e150), ("jacobians", 1e300), ("wrench", 1e150)],
)
@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_inputs_at_the_edge_of_the_float_range_name_the_argument(where, scale, solver):
    # never a NumPy warning, a qpsolvers error, or an InfeasibleDistribution naming
    # "unknown": the QP's terms would overflow inside the solvers, and the largest input
    # is named
    import warnings

    rng = np.random.default_rng(94)
    bs, js, f_o = _instance(rng, [7, 7])
    args = {"biases": bs, "jacobians": js, "wrench": [f_o]}
    args[where] = [a * scale for a in args[where]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(NonFiniteError, match=rf"{where}(\[\d\])? reaches"):
            distribute(
                args["biases"], args["jacobians"], args["wrench"][0],
                torque_limits=(30.0, 30.0), solver=solver,
            )  # fmt: skip


# --- the C-assembled two-arm problem against the NumPy builder --------------------------

_PROBLEM_ARRAYS = (
    "hessian", "gradient", "constraints", "lower", "upper", "wrench", "pseudo_inverse",
    "basis", "torques_at_zero", "torque_map",
)  # fmt: skip


def _kernel_limits(rng, sizes, kind):
    if kind == "none":
        return None
    limits = [rng.uniform(5.0, 60.0, n) for n in sizes]
    limits[0][rng.integers(0, sizes[0])] = np.inf  # an unlimited joint
    if kind == "arm models":
        return tuple(SimpleNamespace(effort_limit=lim) for lim in limits)
    return tuple(limits) if kind == "tuple" else limits


@settings(max_examples=40, deadline=None)
@given(
    seed=SEEDS,
    sizes=st.tuples(st.integers(1, 9), st.integers(1, 9)),
    kind=st.sampled_from(["tuple", "list", "arm models", "none"]),
)
def test_the_kernel_builds_the_numpy_builders_problem(seed, sizes, kind):
    from tandem._native import AVAILABLE
    from tandem.load.build import general_problem, two_arm_problem

    if not AVAILABLE:
        pytest.skip("the C kernels are not built")
    rng = np.random.default_rng(seed)
    bs, js, f_o = _instance(rng, list(sizes))
    limits = _kernel_limits(rng, sizes, kind)
    fast = two_arm_problem(bs, js, f_o, limits)
    slow = general_problem(bs, js, f_o, limits, None, None, None, None)
    assert fast is not None and isinstance(fast, DistributionProblem)
    for name in _PROBLEM_ARRAYS:
        got, want = getattr(fast, name), getattr(slow, name)
        assert got.shape == want.shape, name
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=name)
    assert fast.energy_offset == pytest.approx(slow.energy_offset, rel=1e-12)
    assert (fast.sizes, fast.segments, fast.labels) == (slow.sizes, slow.segments, slow.labels)
    assert fast.torque_weight is None and slow.torque_weight is None
    assert fast.internal_components == slow.internal_components == ()
    assert fast.even_share and slow.even_share
    # the problem owns its arrays: changing the inputs afterwards changes nothing
    before = fast.hessian.copy(), fast.wrench.copy()
    bs[0][:] += 1.0
    f_o[:] = 0.0
    np.testing.assert_array_equal(fast.hessian, before[0])
    np.testing.assert_array_equal(fast.wrench, before[1])


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, sizes=st.tuples(st.integers(1, 9), st.integers(1, 9)))
def test_the_kernel_finishes_as_the_numpy_path(seed, sizes):
    from tandem._native import AVAILABLE
    from tandem.load.build import general_problem

    if not AVAILABLE:
        pytest.skip("the C kernels are not built")
    solve = _distribute_module()._distribution
    rng = np.random.default_rng(seed)
    bs, js, f_o = _instance(rng, list(sizes))
    problem = general_problem(bs, js, f_o, None, None, None, None, None)
    y = rng.normal(0.0, 10.0, 6)
    fast = solve(problem, y, 0.0, "daqp", None)
    # the same problem without the even-share flag takes the NumPy path
    plain = DistributionProblem(
        **{name: getattr(problem, name) for name in DistributionProblem.__dataclass_fields__}
        | {"even_share": False}
    )
    slow = solve(plain, y, 0.0, "daqp", None)
    assert fast is not None and slow is not None
    np.testing.assert_allclose(fast.wrenches, slow.wrenches, rtol=1e-12, atol=1e-12)
    assert [t.shape for t in fast.torques] == [(sizes[0],), (sizes[1],)]
    for got, want in zip(fast.torques, slow.torques, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    assert fast.energy == pytest.approx(slow.energy, rel=1e-12)
    y[2] = np.inf  # a solver's non-finite answer is no result
    assert solve(problem, y, 0.0, "daqp", None) is None


def _distribute_module():
    import sys

    return sys.modules["tandem.load.distribute"]


@pytest.mark.parametrize(
    "layout",
    [
        "fortran jacobian",
        "int biases",
        "scalar limits",
        "negative limit",
        "nan limit",
        "three arms",
        "tuple subclass",
        "strided wrench",
        "nan bias",
    ],
)
def test_the_kernel_steps_aside_and_the_numpy_path_answers(layout):
    from tandem.load.build import two_arm_problem

    rng = np.random.default_rng(95)
    bs, js, f_o = _instance(rng, [7, 6])
    limits = (np.full(7, 80.0), np.full(6, 80.0))
    if layout == "fortran jacobian":
        js[1] = np.asfortranarray(js[1])
    elif layout == "int biases":
        bs[0] = np.round(bs[0]).astype(np.int64)
    elif layout == "scalar limits":
        limits = (80.0, 80.0)
    elif layout in ("negative limit", "nan limit"):
        limits[1][2] = -1.0 if layout == "negative limit" else np.nan
    elif layout == "three arms":
        bs, js = [*bs, bs[0]], [*js, js[0]]
        limits = (*limits, limits[0])
    elif layout == "tuple subclass":
        bs = type("Pair", (tuple,), {})(bs)
    elif layout == "strided wrench":
        f_o = np.repeat(f_o, 2)[::2]
    elif layout == "nan bias":
        bs[1][3] = np.nan
    assert two_arm_problem(bs, js, f_o, limits) is None
    if layout in ("negative limit", "nan limit", "nan bias"):
        error = InputError if layout == "negative limit" else NonFiniteError
        with pytest.raises(error, match=r"torque_limits\[1\]|biases\[1\]"):
            distribute(bs, js, f_o, torque_limits=limits)
        return
    got = distribute(bs, js, f_o, torque_limits=limits)
    want = distribute(
        [np.asarray(b, dtype=float) for b in bs],
        [np.ascontiguousarray(j, dtype=float) for j in js],
        np.ascontiguousarray(f_o),
        torque_limits=[np.broadcast_to(np.asarray(lim, dtype=float), (len(b),)).copy()
                       for lim, b in zip(limits, bs, strict=True)],
        solver="quadprog",
    )  # fmt: skip
    np.testing.assert_allclose(got.wrenches, want.wrenches, rtol=1e-6, atol=1e-6)
    assert got.energy == pytest.approx(want.energy, rel=1e-6, abs=1e-6)


def _friction_pair(cone):
    bs, js, f_o = _instance(np.random.default_rng(3), [7, 7])
    return distribute(bs, js, f_o, torque_limits=None, friction=[cone, None])


@pytest.mark.parametrize("facets", [3, 4.0, np.int64(5)])
def test_friction_facets_are_a_count(facets):
    assert FrictionCone((0, 0, -1), 0.5, facets).rows()[0].shape == (int(facets) + 1, 3)


def test_max_facets_is_accepted_and_more_are_refused_before_the_rows_are_built():
    from tandem.load.limits import MAX_FACETS

    assert FrictionCone((0, 0, -1), 0.5, MAX_FACETS).rows()[0].shape == (MAX_FACETS + 1, 3)
    for bad in (MAX_FACETS + 1, 2**40, 10**30, np.ones((3, 3)), 4.5, True):
        with pytest.raises(InputError, match=r"friction\[0\]\.facets") as info:
            _friction_pair(FrictionCone((0, 0, -1), 0.5, bad))
        assert "\n" not in str(info.value)


@settings(max_examples=50, deadline=None)
@given(
    direction=st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: max(map(abs, v)) > 0.1),
    exponent=st.integers(-300, 150),
)
def test_a_friction_normal_is_a_direction_of_any_length_up_to_max_normal(direction, exponent):
    import warnings

    unit = FrictionCone(direction, 0.5).rows()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scaled = FrictionCone(np.array(direction) * 10.0**exponent, 0.5).rows()
    for got, want in zip(scaled, unit, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("normal", [(0.0, 1e300, -1.0), (0.0, 0.0, -1e151), (-1e308, 1e308, 0)])
def test_a_friction_normal_beyond_max_normal_is_refused_without_warnings(normal):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"friction\[0\]\.normal.*MAX_NORMAL"):
            _friction_pair(FrictionCone(normal, 0.5))


@pytest.mark.parametrize("solver", [np.array(["daqp", "osqp"]), np.ones((3, 3)), None, 3])
def test_a_solver_that_is_not_a_name_is_an_input_error_on_one_line(solver):
    bs, js, f_o = _instance(np.random.default_rng(3), [7, 7])
    with pytest.raises(InputError, match="unknown solver") as info:
        distribute(bs, js, f_o, torque_limits=None, solver=solver)
    assert "\n" not in str(info.value)
