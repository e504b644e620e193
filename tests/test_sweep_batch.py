"""tandem.sim.paper.batch: batched point-model runs against scipy and against `tandem simulate`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tandem.errors import InputError
from tandem.sim import build, load_scenario, parse_scenario, run_scenario
from tandem.sim.paper.batch import batchable, run_batch
from tandem.sim.paper.loop import ClosedLoop, Disturbance

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

BASE = """
engine = "paper"
duration = {duration}
control_dt = 0.001
discrete = {discrete}
sensor_delay = {delay}
[arms]
model = "point"
dof = 1
leader_mass = {m1}
follower_mass = {m2}
[leader]
kp = {kp}
kv = {kv}
target = [0.2]
[follower]
kf = {kf}
desired_force = [10.0]
[sensor]
stiffness = {ks}
length = 0.5
[initial]
leader = [0.0]
follower = [0.5]
"""


def _text(**values: object) -> str:
    defaults: dict[str, object] = {
        "duration": 1.0, "discrete": "false", "delay": 0.0, "m1": 2.0, "m2": 3.0,
        "kp": 100.0, "kv": 20.0, "kf": 0.5, "ks": 1000.0,
    }  # fmt: skip
    return BASE.format(**{**defaults, **values})


def _same(reference: dict[str, object], batched: dict[str, object]) -> None:
    """Every scalar of the reference summary (but the wall time) is the batch's, to the
    reference integrator's tolerance: DOP853 at rtol 1e-9, atol 1e-11 on a state whose
    forces are k_s times it (1e-6 relative, or 1e-7 absolute for the near-zero errors)."""
    assert batched.keys() == reference.keys()
    for key, value in reference.items():
        got = batched[key]
        if key == "wall_time":
            continue
        if isinstance(value, float) and isinstance(got, float):
            assert got == pytest.approx(value, rel=1e-6, abs=1e-7), key
        elif isinstance(value, np.ndarray) or isinstance(got, np.ndarray):
            np.testing.assert_allclose(got, value, rtol=1e-12, err_msg=key)
        else:
            assert got == value, key


@pytest.mark.parametrize(
    "name",
    ["point1d", "point3d", "follower_damping", "unproven_kf", "sensor_delay"],
)
def test_batch_summary_equals_simulate(name: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    reference = run_scenario(scenario).summary
    (run,) = run_batch([build(scenario)])
    _same(reference, run.summary)


def test_batch_of_many_equals_each_alone() -> None:
    texts = [_text(kp=kp, kf=kf) for kp in (30.0, 300.0) for kf in (0.0, 2.0)]
    texts += [_text(discrete="true", delay=0.004, ks=ks) for ks in (500.0, 4000.0)]
    setups = [build(parse_scenario(t)) for t in texts]
    together = run_batch(setups)
    for setup, run in zip(setups, together, strict=True):
        (alone,) = run_batch([setup])
        np.testing.assert_array_equal(run.trajectory.x1, alone.trajectory.x1)
        np.testing.assert_array_equal(run.trajectory.lyapunov, alone.trajectory.lyapunov)


def _reference_states(text: str) -> tuple[np.ndarray, np.ndarray]:
    """The continuous closed loop through the engine's own right-hand side, by scipy at
    rtol 1e-12: the states at the sample times."""
    setup = build(parse_scenario(text))
    loop = ClosedLoop(setup.team, setup.leader, setup.follower, Disturbance())
    y0 = np.concatenate([setup.leader_state, setup.follower_state])
    duration = setup.scenario.duration
    times = np.linspace(0.0, duration, round(duration / setup.scenario.control_dt) + 1)
    sol = solve_ivp(
        lambda t, y: loop.derivative(y, None), (0.0, duration), y0, method="DOP853",
        t_eval=times, rtol=1e-12, atol=1e-14,
    )  # fmt: skip
    return times, sol.y.T


@settings(max_examples=8, deadline=None)
@given(
    m1=st.floats(0.5, 10.0), m2=st.floats(0.5, 10.0), kp=st.floats(10.0, 1000.0),
    kv=st.floats(2.0, 100.0), kf=st.floats(-0.9, 4.0), ks=st.floats(100.0, 20000.0),
)  # fmt: skip
def test_integrator_matches_solve_ivp(
    m1: float, m2: float, kp: float, kv: float, kf: float, ks: float
) -> None:
    """The exponential integrator's error against solve_ivp at tight tolerance."""
    text = _text(m1=m1, m2=m2, kp=kp, kv=kv, kf=kf, ks=ks)
    times, states = _reference_states(text)
    (run,) = run_batch([build(parse_scenario(text))])
    traj = run.trajectory
    np.testing.assert_array_equal(traj.t, times)
    got = np.column_stack([traj.x1, traj.v1, traj.x2, traj.v2])
    scale = np.abs(states).max(axis=0) + 1e-3
    assert np.abs(got - states).max(axis=0) / scale == pytest.approx(0.0, abs=1e-8)


def test_discrete_delayed_matches_stepwise_solve_ivp() -> None:
    """The discrete loop with a 5-period delay against the engine itself (scipy per
    period): the states at every sample."""
    text = _text(discrete="true", delay=0.005, ks=3000.0, duration=0.5)
    scenario = parse_scenario(text)
    reference = run_scenario(scenario)
    (run,) = run_batch([build(scenario)])
    np.testing.assert_allclose(run.trajectory.x1[:, 0], reference["x1"][:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        run.trajectory.fc_measured, reference["Fc_read"], rtol=1e-9, atol=1e-8
    )


def test_diverging_run_stops_like_the_engine() -> None:
    text = _text(kf=-3.0).replace("[follower]", "[follower]\nunproven = true")
    text = text.replace("duration = 1.0", "duration = 10.0")
    scenario = parse_scenario(text)
    reference = run_scenario(scenario).summary
    (run,) = run_batch([build(scenario)])
    assert reference["diverged"] and run.summary["diverged"]
    assert run.summary["t_end"] == reference["t_end"]
    assert math.isclose(
        run.summary["final_position_error"], reference["final_position_error"], rel_tol=1e-6
    )


def test_not_batchable() -> None:
    off_grid = build(parse_scenario(_text(duration=1.0005)))
    assert batchable(off_grid) is not None
    with pytest.raises(InputError, match="cannot run batched"):
        run_batch([off_grid])
    arms = build(load_scenario(SCENARIOS / "panda.toml"))
    assert "point model" in str(batchable(arms))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1e-3, 300.0))
@example(664, 220.0)
def test_expm_matches_a_40_digit_reference(seed: int, scale: float) -> None:
    """Against the exponential at 40 digits (mpmath). Not scipy's Padé ``expm``: at these
    norms it is itself off by up to 1e-11 relative (seed 664, scale 220: 9.9e-12, where
    this one is at 1.9e-13), and the test failed on scipy's error."""
    import mpmath

    from tandem.sim.paper.batch import _expm

    matrices = np.random.default_rng(seed).normal(size=(6, 5, 5)) * scale / 5
    with mpmath.workdps(40):
        exact = [mpmath.expm(mpmath.matrix(m.tolist())).tolist() for m in matrices]
    reference = np.array(exact, dtype=float)
    error = np.abs(_expm(matrices) - reference).max(axis=(1, 2))
    assert np.all(error <= 1e-11 * np.abs(reference).max(axis=(1, 2)) + 1e-300)
