"""Load identification from static wrist readings."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.errors import NonFiniteError, ShapeError, UnidentifiableLoadError
from tandem.load import identify_load
from test_load_reference import G_WORLD, rotation

SEEDS = st.integers(0, 2**32 - 1)


def _readings(rng, mass, com_ee, count, *, noise=0.0, same_orientation=False):
    poses, wrenches = [], []
    fixed = rotation(rng)
    for _ in range(count):
        t = np.eye(4)
        t[:3, :3] = fixed if same_orientation else rotation(rng)
        t[:3, 3] = rng.normal(0.0, 0.5, 3)
        r_world = t[:3, :3] @ com_ee
        weight = mass * G_WORLD
        w = np.concatenate([weight, np.cross(r_world, weight)])  # what the object exerts
        poses.append(t)
        wrenches.append(w + rng.normal(0.0, noise, 6))
    return np.array(wrenches), np.array(poses)


@settings(max_examples=50, deadline=None)
@given(seed=SEEDS, count=st.integers(2, 12))
def test_exact_readings_give_the_load_back(seed, count):
    rng = np.random.default_rng(seed)
    mass = rng.uniform(0.1, 20.0)
    com = rng.normal(0.0, 0.2, 3)
    wrenches, poses = _readings(rng, mass, com, count)
    est = identify_load(wrenches, poses)
    assert est.mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(est.com, com, atol=1e-9)
    assert est.residual < 1e-9 and est.readings == count
    np.testing.assert_allclose(
        est.com_world(poses[0]), poses[0][:3, :3] @ com + poses[0][:3, 3], atol=1e-9
    )


def test_noisy_readings_converge_and_report_their_residual():
    rng = np.random.default_rng(1)
    wrenches, poses = _readings(rng, 3.0, np.array([0.05, -0.02, 0.12]), 400, noise=0.05)
    est = identify_load(wrenches, poses)
    assert est.mass == pytest.approx(3.0, abs=0.01)
    np.testing.assert_allclose(est.com, [0.05, -0.02, 0.12], atol=5e-3)
    assert est.force_residual == pytest.approx(0.05, rel=0.15)
    assert est.torque_residual == pytest.approx(0.05, rel=0.15)


def test_one_orientation_leaves_the_com_along_gravity_undetermined():
    rng = np.random.default_rng(2)
    wrenches, poses = _readings(rng, 2.0, np.array([0.0, 0.0, 0.1]), 10, same_orientation=True)
    with pytest.raises(UnidentifiableLoadError, match="same direction"):
        identify_load(wrenches, poses)


def test_too_few_readings():
    rng = np.random.default_rng(3)
    wrenches, poses = _readings(rng, 2.0, np.zeros(3), 1)
    with pytest.raises(UnidentifiableLoadError, match="at least two"):
        identify_load(wrenches, poses)


def test_no_load():
    rng = np.random.default_rng(4)
    _, poses = _readings(rng, 2.0, np.zeros(3), 5)
    with pytest.raises(UnidentifiableLoadError, match="no significant load"):
        identify_load(np.zeros((5, 6)), poses)
    with pytest.raises(UnidentifiableLoadError, match="no significant load"):
        identify_load(rng.normal(0.0, 1.0, (5, 6)), poses)  # noise only
    upward, _ = _readings(rng, -2.0, np.zeros(3), 5)
    with pytest.raises(UnidentifiableLoadError):
        identify_load(upward, poses)


def test_bad_inputs():
    rng = np.random.default_rng(5)
    wrenches, poses = _readings(rng, 2.0, np.zeros(3), 4)
    with pytest.raises(ShapeError, match="wrenches"):
        identify_load(wrenches[:, :5], poses)
    with pytest.raises(ShapeError, match="poses"):
        identify_load(wrenches, poses[:3])
    bad = wrenches.copy()
    bad[1, 2] = np.nan
    with pytest.raises(NonFiniteError):
        identify_load(bad, poses)
    skewed = poses.copy()
    skewed[2, :3, :3] *= 2.0
    with pytest.raises(ShapeError, match="rotation"):
        identify_load(wrenches, skewed)
    with pytest.raises(UnidentifiableLoadError, match="gravity"):
        identify_load(wrenches, poses, gravity=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("scale", [1e300, 1e160, 1e-160, 1e-300])
def test_readings_at_the_edge_of_the_float_range_scale_exactly(scale):
    # the fit is linear: readings scaled by s give the mass scaled by s, the same centre
    # of mass and residuals scaled by s; no square over- or underflows, no NumPy warning
    import warnings

    rng = np.random.default_rng(40)
    wrenches, poses = _readings(rng, 2.0, np.array([0.1, -0.05, 0.2]), 5, noise=0.01)
    unit = identify_load(wrenches, poses)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = identify_load(wrenches * scale, poses)
    assert est.mass == pytest.approx(unit.mass * scale, rel=1e-12)
    np.testing.assert_allclose(est.com, unit.com, rtol=1e-10, atol=1e-12)
    for got, want in [
        (est.residual, unit.residual),
        (est.force_residual, unit.force_residual),
        (est.torque_residual, unit.torque_residual),
    ]:
        assert np.isfinite(got) and got == pytest.approx(want * scale, rel=1e-8)


def test_a_mass_beyond_the_float_range_is_an_input_error():
    from tandem.errors import InputError

    rng = np.random.default_rng(41)
    wrenches, poses = _readings(rng, 2.0, np.array([0.1, 0.0, 0.0]), 4)
    with pytest.raises(InputError, match="floating-point range"):
        identify_load(wrenches * 1e300, poses, gravity=(0.0, 0.0, -1e-300))
