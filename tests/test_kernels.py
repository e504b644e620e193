"""The C kernels agree with the NumPy paths they accelerate, and step aside when unsure."""

from __future__ import annotations

import importlib
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem import _native
from tandem.load import distribute, optimal_theta
from tandem.robots import load
from test_load_reference import theta_energy

# the packages re-export functions of the same names as these modules
build_module = importlib.import_module("tandem.load.build")  # the QP assembly
theta_module = importlib.import_module("tandem.load.theta")
opspace_module = importlib.import_module("tandem.robots.opspace")
needs_kernels = pytest.mark.skipif(not _native.AVAILABLE, reason="C kernels not built")
ARMS = {name: load(name) for name in ("panda", "ur5", "planar2")}


def test_kernels_are_built_in_ci() -> None:
    if os.environ.get("CI") and not os.environ.get("TANDEM_NO_KERNELS"):
        assert _native.AVAILABLE, "the C kernels failed to build"


@needs_kernels
@settings(max_examples=30, deadline=None)
@given(st.sampled_from(sorted(ARMS)), st.integers(0, 2**31 - 1), st.booleans())
def test_opspace_kernel_matches_numpy(name: str, seed: int, near_singular: bool) -> None:
    arm = ARMS[name]
    rng = np.random.default_rng(seed)
    q = arm.random_configuration(rng)
    if near_singular and name == "planar2":
        q[1] = rng.uniform(-1e-3, 1e-3)
    qd = rng.uniform(-2, 2, arm.nv)
    fast = arm.opspace(q, qd)
    saved = opspace_module._opspace_core
    opspace_module._opspace_core = None
    try:
        slow = arm.opspace(q, qd)
    finally:
        opspace_module._opspace_core = saved
    assert fast.sigma_min == pytest.approx(slow.sigma_min, rel=1e-7, abs=1e-9)
    assert fast.damping == pytest.approx(slow.damping, rel=1e-6, abs=1e-12)
    # the two implementations round differently, by up to about 1e3 eps · cond(J D⁻¹ Jᵀ)
    jac = arm.jacobian(q)[list(arm.task_rows)]
    cond = np.linalg.cond(jac @ np.linalg.solve(arm.mass_matrix(q), jac.T))
    rounding = max(1e-8, 1e-13 * cond)
    for a, b in zip(fast, slow, strict=True):
        scale = 1.0 + np.abs(b).max()
        np.testing.assert_allclose(a, b, atol=rounding * scale)


def _pair(rng: np.random.Generator, n1: int = 7, n2: int = 7):
    bs = (rng.normal(0, 5, n1), rng.normal(0, 5, n2))
    js = (rng.normal(0, 1, (6, n1)), rng.normal(0, 1, (6, n2)))
    f_o = rng.normal(0, 20, 6)
    return bs, js, f_o


def _numpy_theta(*args, **kwargs):
    """optimal_theta with the kernels switched off (the validating NumPy path)."""
    saved = theta_module._theta_pair, theta_module._theta_batch
    theta_module._theta_pair = theta_module._theta_batch = None
    try:
        return optimal_theta(*args, **kwargs)
    finally:
        theta_module._theta_pair, theta_module._theta_batch = saved


def _reference_vertex(bs, js, f_o, f_i, offsets):
    """The minimiser of the reference E(θ) (eq 36 through the reference split)."""
    e_m, e_0, e_p = (theta_energy(bs, js, f_o, t, f_i, offsets) for t in (-1.0, 0.0, 1.0))
    return 0.5 * (e_m - e_p) / (e_m - 2.0 * e_0 + e_p)


@needs_kernels
@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 9), st.integers(1, 9), st.booleans())
def test_theta_kernel_matches_numpy(seed: int, n1: int, n2: int, clamp: bool) -> None:
    bs, js, f_o = _pair(np.random.default_rng(seed), n1, n2)
    fast = optimal_theta(bs, js, f_o, clamp=clamp)
    slow = _numpy_theta(bs, js, f_o, clamp=clamp)
    assert fast == pytest.approx(slow, rel=1e-10, abs=1e-12)


@needs_kernels
@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 9),
    st.integers(1, 9),
    st.booleans(),
    st.floats(0.0, 30.0),
    st.sampled_from(["C", "F", "strided"]),
)
def test_theta_kernel_with_internal_force_and_offsets_matches_a_dense_scan(
    seed: int, n1: int, n2: int, offsets: bool, internal_scale: float, layout: str
) -> None:
    rng = np.random.default_rng(seed)
    bs, js, f_o = _pair(rng, n1, n2)
    f_i = rng.normal(0, internal_scale, 6)
    off = rng.normal(0, 0.4, (2, 3)) if offsets else None
    if layout == "F":
        js = tuple(np.asfortranarray(j) for j in js)
    elif layout == "strided":  # every other column of a wider array
        js = tuple(np.repeat(j, 2, axis=1)[:, ::2] for j in js)
        bs = tuple(np.repeat(b, 3)[::3] for b in bs)
    fast = optimal_theta(bs, js, f_o, f_i, clamp=False, offsets=off)
    assert theta_module._theta_pair(bs, js, f_o, f_i, off, False) == fast  # the kernel answered
    slow = _numpy_theta(bs, js, f_o, f_i, clamp=False, offsets=off)
    assert fast == pytest.approx(slow, rel=1e-10, abs=1e-12)
    # independent reference: the vertex of the reference quadratic, and a dense scan
    assert fast == pytest.approx(_reference_vertex(bs, js, f_o, f_i, off), rel=1e-8, abs=1e-9)
    grid = fast + np.linspace(-1.0, 1.0, 401)
    energies = np.array([theta_energy(bs, js, f_o, t, f_i, off) for t in grid])
    assert theta_energy(bs, js, f_o, fast, f_i, off) <= energies.min() * (1 + 1e-12) + 1e-9
    assert abs(grid[np.argmin(energies)] - fast) <= 0.005
    clamped = optimal_theta(bs, js, f_o, f_i, offsets=off)
    assert clamped == min(max(fast, 0.0), 1.0)
    assert clamped == pytest.approx(
        _numpy_theta(bs, js, f_o, f_i, offsets=off), rel=1e-10, abs=1e-12
    )


@needs_kernels
def test_theta_kernel_uses_the_libraries_zero_threshold() -> None:
    from tandem import _kernels
    from tandem.load._zero import ZERO_RATIO

    assert _kernels.ZERO_RATIO == ZERO_RATIO


@needs_kernels
@pytest.mark.parametrize("where", ["internal", "offsets", "wrench", "j1", "b0"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_theta_kernel_steps_aside_for_non_finite_inputs(where: str, bad: float) -> None:
    from tandem.errors import NonFiniteError

    rng = np.random.default_rng(7)
    bs, js, f_o = _pair(rng)
    bs, js = [b.copy() for b in bs], [j.copy() for j in js]
    f_i, off = rng.normal(0, 3, 6), rng.normal(0, 0.4, (2, 3))
    target = {"internal": f_i, "offsets": off, "wrench": f_o, "j1": js[1], "b0": bs[0]}[where]
    target.flat[2] = bad
    assert theta_module._theta_pair(bs, js, f_o, f_i, off, True) is None
    name = {"j1": r"jacobians\[1\]", "b0": r"biases\[0\]"}.get(where, where)
    with pytest.raises(NonFiniteError, match=name):
        optimal_theta(bs, js, f_o, f_i, offsets=off)


@needs_kernels
def test_theta_kernel_steps_aside_for_other_layouts_and_zero_loads() -> None:
    rng = np.random.default_rng(8)
    bs, js, f_o = _pair(rng)
    f_i = rng.normal(0, 3, 6)
    pair = theta_module._theta_pair
    assert pair(bs, js, np.zeros(6), f_i, None, True) is None  # zero load: 0.5 from the Python path
    assert optimal_theta(bs, js, np.zeros(6), f_i) == 0.5
    assert pair(np.array(bs), js, f_o, f_i, None, True) is None  # not a list or tuple
    assert pair(bs, js, f_o.astype(np.float32), f_i, None, True) is None
    assert pair(bs, js, f_o, f_i[:5], None, True) is None
    assert pair(bs, js, f_o, f_i, np.zeros((3, 3)), True) is None
    assert pair(bs, [js[0], js[1][:, :6]], f_o, None, None, True) is None
    assert pair([*bs, bs[0]], [*js, js[0]], f_o, None, None, True) is None
    assert pair(bs, js, list(f_o), None, None, True) is None
    assert pair(bs, js, f_o, None, None, "no") is None  # clamp must be a bool
    assert pair(bs, js, f_o, None, None, True) == optimal_theta(bs, js, f_o)
    # batched inputs are not one pair
    assert pair([np.stack([bs[0]] * 2), bs[1]], js, f_o, None, None, True) is None


def _batch(rng: np.random.Generator, count: int, n1: int, n2: int, layout: str, internal: bool):
    """A batch of pairs in one of the layouts the batched kernel reads: ``C`` (each input
    ``(count, ...)``), ``F`` (Fortran order), ``strided`` (every other joint of wider
    arrays), ``shared`` (arm 2's B, J and F_o without a batch dimension), ``grid``
    (batch dims ``(2, count)``)."""
    lead = (2, count) if layout == "grid" else (count,)
    bs = [rng.normal(0, 5, (*lead, n)) for n in (n1, n2)]
    js = [rng.normal(0, 0.5, (*lead, 6, n)) for n in (n1, n2)]
    f_o = rng.normal(0, 20, (*lead, 6))
    f_i = rng.normal(0, 4, (*lead, 6)) if internal else None
    if layout == "F":
        js = [np.asfortranarray(j) for j in js]
    elif layout == "strided":
        js = [np.repeat(j, 2, axis=-1)[..., ::2] for j in js]
        bs = [np.repeat(b, 3, axis=-1)[..., ::3] for b in bs]
    elif layout == "shared":
        bs[1], js[1], f_o = bs[1][0], js[1][0], f_o[0]
    return bs, js, f_o, f_i


def _instance(bs, js, f_o, f_i, index):
    """Instance ``index`` of a batch made by :func:`_batch` (shared inputs as they are)."""

    def at(arr, tail):
        return arr if arr.ndim == tail else arr.reshape(-1, *arr.shape[arr.ndim - tail :])[index]

    return (
        [at(b, 1) for b in bs],
        [at(j, 2) for j in js],
        at(f_o, 1),
        None if f_i is None else at(f_i, 1),
    )


@needs_kernels
@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 6),
    st.integers(1, 9),
    st.integers(1, 9),
    st.booleans(),
    st.booleans(),
    st.booleans(),
    st.sampled_from(["C", "F", "strided", "shared", "grid"]),
)
def test_theta_batch_kernel_matches_numpy_and_a_reference(
    seed: int,
    count: int,
    n1: int,
    n2: int,
    internal: bool,
    offsets: bool,
    clamp: bool,
    layout: str,
) -> None:
    rng = np.random.default_rng(seed)
    bs, js, f_o, f_i = _batch(rng, count, n1, n2, layout, internal)
    off = rng.normal(0, 0.4, (2, 3)) if offsets else None
    fast = optimal_theta(bs, js, f_o, f_i, clamp=clamp, offsets=off)
    answered = theta_module._kernel_batch(bs, js, f_o, f_i, off, clamp)
    assert answered is not None  # the kernel computed it
    np.testing.assert_array_equal(answered, fast)
    slow = _numpy_theta(bs, js, f_o, f_i, clamp=clamp, offsets=off)
    assert fast.shape == slow.shape == ((2, count) if layout == "grid" else (count,))
    np.testing.assert_allclose(fast, slow, rtol=1e-10, atol=1e-12)
    # independent reference: the vertex of the reference quadratic, instance by instance
    for index in range(fast.size):
        one = _instance(bs, js, f_o, f_i, index)
        vertex = _reference_vertex(*one, off)
        want = min(max(vertex, 0.0), 1.0) if clamp else vertex
        assert fast.flat[index] == pytest.approx(want, rel=1e-8, abs=1e-9)


@needs_kernels
@pytest.mark.parametrize("where", ["b0", "j1", "wrench", "internal"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_theta_batch_kernel_counts_non_finite_instances_and_steps_aside(
    where: str, bad: float
) -> None:
    from tandem.errors import NonFiniteError

    bs, js, f_o, f_i = _batch(np.random.default_rng(9), 5, 7, 7, "C", True)
    target = {"b0": bs[0], "j1": js[1], "wrench": f_o, "internal": f_i}[where]
    target[3].flat[2] = bad  # instance 3 only
    out = np.empty(5)
    assert theta_module._theta_batch(bs, js, f_o, f_i, None, True, out) == 1
    assert np.isnan(out[3]) and np.isfinite(np.delete(out, 3)).all()
    name = {"j1": r"jacobians\[1\]", "b0": r"biases\[0\]"}.get(where, where)
    with pytest.raises(NonFiniteError, match=name):
        optimal_theta(bs, js, f_o, f_i)


@needs_kernels
def test_theta_batch_kernel_steps_aside_for_other_layouts_and_zero_loads() -> None:
    bs, js, f_o, f_i = _batch(np.random.default_rng(10), 4, 7, 6, "C", True)
    batch = theta_module._theta_batch
    out = np.empty(4)
    loads = f_o.copy()
    loads[2] = 0.0
    assert batch(bs, js, loads, f_i, None, True, out) == 1  # a zero load: 0.5 from NumPy
    assert optimal_theta(bs, js, loads, f_i)[2] == 0.5
    assert batch(bs, js, f_o, f_i, None, True, out) == 0
    assert batch(np.array([bs[0], bs[0]]), js, f_o, None, None, True, out) is None
    assert batch(bs, js, f_o.astype(np.float32), f_i, None, True, out) is None
    assert batch(bs, js, f_o[:3], f_i, None, True, out) is None  # batch extents differ
    assert batch(bs, js, f_o, f_i[:, :5], None, True, out) is None
    assert batch(bs, [js[0], js[1][:, :5]], f_o, None, None, True, out) is None
    assert batch(bs, js, f_o, None, np.zeros((3, 3)), True, out) is None
    assert batch(bs, js, f_o, None, np.full((2, 3), np.nan), True, out) is None
    assert batch(bs, js, f_o, None, None, "no", out) is None  # clamp must be a bool
    assert batch(bs, js, f_o, None, None, True, np.empty(3)) is None  # out's extent
    assert batch([b[0] for b in bs], [j[0] for j in js], f_o[0], None, None, True, out) is None
    # inputs the kernel does not take go the validating way with the same answer
    listed = optimal_theta([b.tolist() for b in bs], js, f_o, f_i)
    np.testing.assert_allclose(listed, optimal_theta(bs, js, f_o, f_i), rtol=1e-12)


@needs_kernels
@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(1.0, 60.0))
def test_distribute_kernel_matches_numpy(seed: int, limit: float) -> None:
    bs, js, f_o = _pair(np.random.default_rng(seed))
    limits = (np.full(7, limit), np.full(7, limit))
    saved = build_module._distribute2

    def both():
        outcomes = []
        for kernel in (saved, None):
            build_module._distribute2 = kernel
            try:
                outcomes.append(distribute(bs, js, f_o, torque_limits=limits))
            except Exception as exc:  # the same error both ways
                outcomes.append(type(exc))
            finally:
                build_module._distribute2 = saved
        return outcomes

    fast, slow = both()
    if isinstance(fast, type) or isinstance(slow, type):
        assert fast == slow
        return
    assert fast.found == slow.found
    assert fast.energy == pytest.approx(slow.energy, rel=1e-7, abs=1e-9)
    np.testing.assert_allclose(fast.wrenches, slow.wrenches, atol=1e-6 * (1 + abs(f_o).max()))
    for a, b in zip(fast.torques, slow.torques, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6 * (1 + np.abs(b).max()))
    np.testing.assert_allclose(fast.problem.hessian, slow.problem.hessian, rtol=1e-12, atol=1e-9)


def test_non_contiguous_inputs_take_the_numpy_path_with_the_same_result() -> None:
    rng = np.random.default_rng(4)
    bs, js, f_o = _pair(rng)
    fortran = tuple(np.asfortranarray(j) for j in js)
    assert optimal_theta(bs, fortran, f_o) == pytest.approx(optimal_theta(bs, js, f_o), rel=1e-12)
    strided = np.zeros(12)
    strided[::2] = f_o
    limits = (np.full(7, 40.0), np.full(7, 40.0))
    a = distribute(bs, js, strided[::2], torque_limits=limits)
    b = distribute(bs, js, f_o, torque_limits=limits)
    np.testing.assert_allclose(a.wrenches, b.wrenches, atol=1e-8)


def test_a_negative_limit_is_still_refused_on_the_fast_path() -> None:
    from tandem.errors import InputError

    bs, js, f_o = _pair(np.random.default_rng(5))
    bad = np.full(7, 30.0)
    bad[2] = -1.0
    with pytest.raises(InputError, match="joint 2"):
        distribute(bs, js, f_o, torque_limits=(np.full(7, 30.0), bad))


def test_nan_in_a_jacobian_is_still_reported_on_the_fast_path() -> None:
    from tandem.errors import NonFiniteError

    bs, js, f_o = _pair(np.random.default_rng(6))
    js[1][3, 3] = np.nan
    with pytest.raises(NonFiniteError):
        distribute(bs, js, f_o, torque_limits=(np.full(7, 30.0), np.full(7, 30.0)))
    with pytest.raises(NonFiniteError):
        optimal_theta(bs, js, f_o)
