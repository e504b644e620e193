"""The verdict under the wrist sensors' noise: the plan takes no reading, the checks on
measured means carry the noise's allowance, and a genuine sensor error still fails.

References are independent of the code under test: the allowance's formula written out
from its statistics (the variance of a mean of n white samples, σ²/n), the held wrench's
steps from the logged ``held`` columns, and the plant's true wrench (``true_F``) for what
the arms held.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.control.carry_held import HELD_MEAN_TIME
from tandem.sim import parse_scenario
from tandem.sim.mujoco.run import run_carry_setup
from tandem.sim.mujoco.setup import build_setup
from tandem.sim.mujoco.tracking import TrackingTolerances, carry_tracking
from tandem.sim.mujoco.verdict import NOISE_K, noise_allowances
from test_carry_tracking import _synthetic_log

ROOT = Path(__file__).resolve().parents[1]
SHORT = (ROOT / "scenarios" / "robustness_beam.toml").read_text().split("[sweep]")[0]
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text().replace("video = true", "video = false")
BEAM = BEAM.replace("duration = 12.0", "duration = 10.0")  # a 1 s final hold
SENSOR_LINE = "torsional_damping = 0.5      # [N m s/rad]"


def _short(noise: float, seed: int, mass: float = 2.0) -> str:
    """robustness_beam's short carry (no filter) with white force noise [N rms] on a beam
    of ``mass`` [kg]."""
    text = SHORT.replace("noise_force = 0.0 ", f"noise_force = {noise!r} ")
    text = text.replace("mass = 2.0                # [kg]", f"mass = {mass!r} # [kg]")
    assert f"mass = {mass!r} #" in text and f"noise_force = {noise!r}" in text
    return text.replace("seed = 0                  # the noise", f"seed = {seed} # the noise")


def _beam(keys: str) -> str:
    """beam_carry with a 1 s final hold and ``keys`` added to its [sensor] table."""
    return BEAM.replace(SENSOR_LINE, SENSOR_LINE + "\n" + keys)


def _run(text: str) -> object:
    return run_carry_setup(build_setup(parse_scenario(text)))


# --- the allowances -------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.0, 2.0), st.floats(0.0, 0.2), st.sampled_from([0.0, 0.1, 0.4]),
    st.floats(0.0, 0.1), st.integers(1, 2000),
)  # fmt: skip
def test_the_allowances_are_k_root3_sigma_of_each_mean(
    force: float, moment: float, bias_time: float, drift: float, rows: int
) -> None:
    """F_h's mean of n = 0.1 s/Δt readings (and the bias estimate's n_b), the final
    hold's mean of ``rows``: each √3 k σ_mean, σ_mean² = Σ σ²/n (+ the drift's d² T)."""
    keys = f"noise_force = {force!r}\nnoise_moment = {moment!r}\ndrift_force = {drift!r}\n"
    keys += f"bias_estimate_time = {bias_time!r}"
    s = parse_scenario(_beam(keys))
    dt, n = s.control_dt, round(HELD_MEAN_TIME / s.control_dt)
    carry = s.path.close_time + s.path.identify_time
    since = (carry - 0.5 * HELD_MEAN_TIME) - (
        s.path.close_time - 0.5 * bias_time if bias_time > 0 else 0.0
    )
    estimate = 1.0 / round(bias_time / dt) if bias_time > 0 else 0.0
    got = noise_allowances(s, rows)
    k = math.sqrt(3.0) * NOISE_K
    assert got["start_force"] == pytest.approx(
        k * math.sqrt(force**2 * (1.0 / n + estimate) + drift**2 * since), rel=1e-12, abs=1e-15
    )
    assert got["start_moment"] == pytest.approx(
        k * moment * math.sqrt(1.0 / n + estimate), rel=1e-12, abs=1e-15
    )
    assert got["final_force"] == pytest.approx(k * force / math.sqrt(rows), rel=1e-12, abs=1e-15)


def test_ideal_sensors_get_no_allowance() -> None:
    got = noise_allowances(parse_scenario(_beam("seed = 3")), 300)
    assert got == {"start_force": 0.0, "start_moment": 0.0, "final_force": 0.0}


def _jump_log(start_error: float, later_jump: float) -> tuple[object, object]:
    """A synthetic carry: F_h at its first step ``start_error`` [N] off the true wrench
    held, and a held force step of ``later_jump`` [N] at t = 1.7 s."""
    from tandem.control.carry_plan import CarryPlan
    from tandem.control.path import MinJerkPath

    path = MinJerkPath.through([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [1.0], start_time=1.0)
    plan = CarryPlan(
        (np.zeros(3), np.zeros(3)), (np.eye(3), np.eye(3)), np.eye(4), path, 0.5, 0.5, 0.5,
        np.zeros(6),
    )  # fmt: skip
    log = _synthetic_log(3000, 1e-3, 1000)
    log.true_grasp_wrench[1][999, 2] = start_error  # what the follower truly held
    log.held[1][1700:, 0] = later_jump  # a step of the plan itself
    log.true_grasp_wrench[1][1700:, 0] = later_jump
    return log, plan


@pytest.mark.parametrize("error", [0.06, 0.2])
def test_the_allowance_widens_the_first_step_alone(error: float) -> None:
    """The first step against the truth passes within jump_force + its allowance and
    fails beyond it, naming the first step; a later step of the same size gets none."""
    log, plan = _jump_log(error, 0.0)
    _, missed = carry_tracking(log, plan, TrackingTolerances(start_force_allowance=0.1))
    assert bool(missed) == (error > 0.05 + 0.1)
    if missed:
        assert "the carry's first step, against the true wrench held" in missed[0]
    log, plan = _jump_log(0.0, error)
    _, missed = carry_tracking(log, plan, TrackingTolerances(start_force_allowance=0.1))
    assert len(missed) == 1 and "first step" not in missed[0] and "t = 1.7 s" in missed[0]


# --- the plan under noise (robustness_beam's short carry: no filter) -----------------


def _steps(run: object) -> tuple[float, float, float]:
    """The held wrench's worst force and moment step after the carry's first, [N], [N m],
    and |F_h − true F| at the first step [N] (the worst arm), from the log."""
    log = run.log  # type: ignore[attr-defined]
    carry = np.flatnonzero([p == "carry" for p in log.phase])
    held = np.stack(log.held, axis=1)[carry]
    step = np.diff(held, axis=0)
    first = held[0] - np.stack(log.true_grasp_wrench, axis=1)[carry[0] - 1]
    return (
        float(np.linalg.norm(step[..., :3], axis=-1).max()),
        float(np.linalg.norm(step[..., 3:], axis=-1).max()),
        float(np.linalg.norm(first[:, :3], axis=-1).max()),
    )


@pytest.fixture(scope="module")
def quiet() -> tuple[object, tuple[float, float, float]]:
    run = _run(_short(0.0, 0))
    return run, _steps(run)


@settings(max_examples=4, deadline=None)
@given(st.floats(0.01, 0.3), st.integers(0, 2**16))
def test_the_plan_is_as_smooth_under_noise_as_without(
    quiet: tuple[object, tuple[float, float, float]], noise: float, seed: int
) -> None:
    """White force noise up to 0.3 N rms, unfiltered: after the carry's first step the
    held wrench steps no more than the noise-free run's (its blend and path, at most the
    blend's rate × control_dt), to 1 % of that rate's step; at the first step F_h is
    within 4 standard deviations of its mean's noise of the true wrench held."""
    run = _run(_short(noise, seed))
    (force, moment, first), (quiet_force, quiet_moment, quiet_first) = _steps(run), quiet[1]
    gains, dt = run.setup.gains, run.setup.scenario.control_dt  # type: ignore[attr-defined]
    assert (
        quiet_force <= gains.blend_force_rate * dt and quiet_moment <= gains.blend_moment_rate * dt
    )
    assert force <= quiet_force + 0.01 * gains.blend_force_rate * dt
    assert moment <= quiet_moment + 0.01 * gains.blend_moment_rate * dt
    sigma = noise * math.sqrt(3.0 / round(HELD_MEAN_TIME / dt))
    assert first <= quiet_first + NOISE_K * sigma
    assert run.summary["tracking_passed"]  # type: ignore[attr-defined]


@functools.cache
def _quiet_passed(mass: float) -> bool:
    return bool(_run(_short(0.0, 0, mass)).summary["passed"])  # type: ignore[attr-defined]


@settings(max_examples=5, deadline=None)
@given(st.sampled_from([1.0, 2.0, 4.0]), st.floats(0.01, 0.3), st.integers(0, 2**16))
def test_noise_alone_does_not_fail_a_carry_that_passes_without_it(
    mass: float, noise: float, seed: int
) -> None:
    """White force noise up to 0.3 N rms, unfiltered, on the short carry of a 1–4 kg
    beam that passes without noise: its whole verdict passes, the certificate in motion
    included (its per-step check under noise, docs/stability.md *The plant's own rates*)."""
    assert _quiet_passed(mass)
    summary = _run(_short(noise, seed, mass)).summary  # type: ignore[attr-defined]
    assert summary["passed"], (mass, noise, seed, summary["failures"])


# --- passed under noise, and a genuine error (beam_carry, a 1 s final hold) ------------


def test_the_quiet_beam_carry_passes() -> None:
    summary = _run(_beam("seed = 0")).summary  # type: ignore[attr-defined]
    assert summary["passed"], summary["failures"]


@pytest.mark.parametrize(("noise", "seed"), [(0.02, 1), (0.05, 2)])
def test_noise_leaves_the_beam_carrys_verdict_passing(noise: float, seed: int) -> None:
    """White force noise of 0.02–0.05 N rms on the beam carry that passes without it:
    every check holds, the certificate in motion included."""
    summary = _run(_beam(f"noise_force = {noise}\nseed = {seed}")).summary  # type: ignore[attr-defined]
    assert summary["passed"], summary["failures"]
    assert summary["max_Vdot_excess"] < 0.0


def test_an_uncompensated_bias_fails_by_what_it_does() -> None:
    """A 2 N bias on each force axis with no bias estimate: F_h is 2√3 N off the true
    wrench held at the carry's first step (no allowance: the sensors have no noise),
    and the follower holds the bias as a force error in motion."""
    summary = _run(_beam("bias = [2.0, 2.0, 2.0, 0.0, 0.0, 0.0]")).summary  # type: ignore[attr-defined]
    failures = summary["failures"]
    assert not summary["passed"]
    first = [f for f in failures if "the carry's first step, against the true wrench held" in f]
    assert len(first) == 1 and summary["max_held_force_jump"] == pytest.approx(
        2.0 * math.sqrt(3.0), rel=0.02
    )
    assert any(f.startswith("follower force error in the carry") for f in failures)


# --- the imperfect cell (scenarios/imperfect_beam_carry.toml) --------------------------


def test_the_shipped_imperfect_cell_passes_within_its_derived_tolerances() -> None:
    """The cell's [tracking] table is what its comments derive (the internal moment is the
    follower's moment plus the 0.6 m between the grasps times its force; the path the
    beam's turn on the leader's 50 N m/rad in series plus the leader's own give), the run
    passes within it, and the certificate's W is its named parts: the model error, the
    torque offset and the joints' friction, which hold most of the carry's work."""
    from tandem.sim.mujoco.verdict import tolerances

    text = (ROOT / "scenarios" / "imperfect_beam_carry.toml").read_text()
    s = parse_scenario(text.replace("video = true", "video = false"))
    tol, lead = tolerances(s), s.leader
    grasps = float(np.linalg.norm(np.subtract(s.arms[1].grasp, s.arms[0].grasp)))
    assert tol.internal_force == tol.follower_force
    assert tol.internal_moment == pytest.approx(tol.follower_moment + grasps * tol.follower_force)
    series = 1.0 / (1.0 / lead.kp_rot + 1.0 / s.sensor.torsional_stiffness)
    turn = 0.5 * grasps * grasps * tol.follower_force / series  # the centre of mass at ℓ/2
    own = tol.follower_force / lead.kp + tol.follower_force / s.sensor.stiffness
    assert turn + own <= tol.path < turn + own + 1e-3
    summary = run_carry_setup(build_setup(s)).summary
    assert summary["passed"], summary["failures"]
    assert summary["final_object_error"] < 5e-3 and summary["max_follower_force_error"] <= 2.0
    work = summary["certificate_work"]
    assert work["W"] == pytest.approx(work["model"] + work["offset"] + work["friction"], rel=1e-9)
    assert work["friction"] > 0.5 * work["W"] > 0.0 and abs(work["jitter"]) < 1e-3 * work["W"]
    assert summary["hold_explained_work"] > 0.0 and summary["V_nonincreasing_in_hold"]


def test_the_plans_grasp_points_are_the_same_in_c_and_numpy() -> None:
    """A noisy short carry through the fused C step and through the controller's NumPy
    path (HeldPlan._plan_grasps, _keep_plan): the same held wrenches, grasp levers and
    torques at every row, the plan's grasp points following the held wrenches in both."""
    from tandem.sim.mujoco.loop import run_loop
    from tandem.sim.mujoco.plant import Plant
    from tandem.sim.mujoco.sensors import plant_sensors

    setup = build_setup(parse_scenario(_short(0.05, 3)))
    s, logs = setup.scenario, []
    for kernels in (True, False):
        controller = setup.controller()
        controller.use_kernels = kernels
        plant = Plant(setup.scene, plant_sensors(s, 2), None, s.control_dt)
        logs.append(
            run_loop(plant, controller, duration=s.duration, control_dt=s.control_dt,
                     substeps=setup.substeps, weight_scale=9.81 * s.object.mass)
        )  # fmt: skip
    fast, slow = logs
    for name, atol in (("held", 1e-9), ("offsets", 1e-11), ("tau", 1e-8)):
        a, b = np.stack(getattr(fast, name), axis=1), np.stack(getattr(slow, name), axis=1)
        assert np.allclose(a, b, rtol=0.0, atol=atol, equal_nan=True), name
