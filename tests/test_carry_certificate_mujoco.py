"""The certificate in motion on MuJoCo carries: a short carry within it, the same carry
with a destabilizing change injected into a copy of the controller caught with its time
and phase, and the vectorised references equal to the controller's own."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.control.carry import CarryController
from tandem.control.carry_references import references_many
from tandem.scenario.mujoco import MujocoScenario
from tandem.scenario.read import read_scenario
from tandem.sim.mujoco.run import CarryRun, run_carry_setup
from tandem.sim.mujoco.setup import CarrySetup, build_setup

ROOT = Path(__file__).resolve().parents[1]
FLIP_AT = 4.2  # [s] inside the path, after the carry's settling window


def _short_beam() -> CarrySetup:
    """beam_carry with a 0.1 m lift and a 0.1 m move in 2 s (the shipped path's speed)."""
    text = (ROOT / "scenarios" / "beam_carry.toml").read_text()
    text = text.replace("duration = 12.0", "duration = 6.5").replace(
        "video = true", "video = false"
    )
    text = text.replace(
        "displacements = [[0.0, 0.0, 0.2], [0.0, 0.3, 0.2]]",
        "displacements = [[0.0, 0.0, 0.1], [0.0, 0.1, 0.1]]",
    ).replace("durations = [2.0, 4.0]", "durations = [1.0, 1.0]")
    scenario = read_scenario(text, source=ROOT / "scenarios")
    assert isinstance(scenario, MujocoScenario)
    return build_setup(scenario)


class _WrongSignFollower(CarryController):
    """A test double: the controller with its followers' damping of the wrong sign from
    ``FLIP_AT`` on (it pushes along the end-effector's twist instead of against it)."""

    def step(self, t: float, joint_states: Any, readings: Any) -> Any:
        command = super().step(t, joint_states, readings)
        if t >= FLIP_AT:
            for k in range(1, self.count):
                q, qd = joint_states[k]
                jacobian = self.arms[k].control_terms(q, qd).jacobian
                push = 2.0 * self._follower_damping * (jacobian @ qd)
                command.torques[k] = command.torques[k] + jacobian.T @ push
        return command


@cache
def _carry(wrong: bool) -> tuple[CarryRun, CarryController]:
    """The short carry's run and the controller that ran it (its blends set)."""
    setup = _short_beam()
    made = setup.controller
    kept: list[CarryController] = []

    def controller() -> CarryController:
        good = made()
        if wrong:
            arms = setup.controller_arms
            starts = [arm.ee_pose(q) for arm, q in zip(arms, setup.start_q, strict=True)]
            good, wrist = _WrongSignFollower(arms, setup.plan, setup.gains, starts), good
            good.wrist_filter = wrist.wrist_filter
        kept.append(good)
        return good

    object.__setattr__(setup, "controller", controller)
    return run_carry_setup(setup), kept[0]


def _run(wrong: bool) -> CarryRun:
    return _carry(wrong)[0]


def test_a_short_carry_is_within_its_certificate() -> None:
    summary = _run(False).summary
    assert summary["Vdot_within_certificate"] is True, summary["Vdot_certificate_failure"]
    assert summary["passed"], summary["failures"]
    assert summary["first_Vdot_excess_t"] is None
    columns = _run(False).columns
    for name in ("Vt", "Vt_S", "Vt_H", "Vt_allow"):
        assert np.isfinite(columns[name]).any()


def test_a_wrong_sign_in_the_followers_damping_is_caught_when_and_where_it_starts() -> None:
    summary = _run(True).summary
    assert summary["passed"] is False
    assert summary["Vdot_within_certificate"] is False
    assert FLIP_AT <= summary["first_Vdot_excess_t"] <= FLIP_AT + 0.02
    assert summary["first_Vdot_excess_phase"] == "path"
    line = summary["Vdot_certificate_failure"]
    assert line in summary["failures"] and "from t = 4.2" in line and "(path)" in line


def test_the_check_needs_the_controllers_references() -> None:
    from tandem.sim.mujoco.verdict import carry_summary

    run = _run(False)
    summary = carry_summary(run.setup, run.log, 2.0)
    assert summary["passed"] is False
    assert "V̇ not checked along the carry: no controller's references" in summary["failures"]


@given(picks=st.lists(st.integers(0, 10**6), min_size=1, max_size=20))
@settings(max_examples=10, deadline=None)
def test_the_vectorised_references_are_the_controllers_own(picks: list[int]) -> None:
    """references_many on any rows of the carry equals CarryMotion.references there."""
    run, motion = _carry(False)
    log = run.log
    carry = np.flatnonzero([p == "carry" for p in log.phase])
    rows = carry[np.array(picks) % carry.size]
    held, offsets = np.stack(log.held, axis=1), np.stack(log.offsets, axis=1)
    many = references_many(motion, log.t[rows], held[rows], offsets[rows])
    for i, j in enumerate(rows):
        one = motion.references(float(log.t[j]), held[j], offsets[j])
        assert many.leader_target[i, :3] == pytest.approx(one.leader_target[:3], abs=1e-12)
        for field in one._fields[1:]:
            assert getattr(many, field)[i] == pytest.approx(getattr(one, field), abs=1e-12)


def test_the_compiled_plants_torques_are_what_the_plant_does_beyond_the_model() -> None:
    """At the final hold's rest, each arm's logged torque balanced against the model's
    dynamics and the true wrist wrench leaves a residual torque: it is the compiled
    scene's Δτ (sign reversed), to within a twentieth of it (2 % measured), on a Panda whose
    link masses the scene's XML rounds (up to 4e-5 N m)."""
    from tandem.sim.mujoco.certificate_plant import compiled_torques
    from tandem.sim.mujoco.certificate_terms import arm_terms

    run = _run(False)
    log, setup = run.log, run.setup
    rows = np.flatnonzero(log.t > log.t[-1] - 0.3)[:-1]
    torques = compiled_torques(setup, log, rows)
    for k, arm in enumerate(setup.scene.arms):
        damping = np.asarray(arm.damping, dtype=float)
        qdd = np.gradient(log.qd[k], log.t, axis=0)
        for i, j in enumerate(rows):
            terms = arm_terms(arm, arm.chain_terms(), log.q[k][j], log.qd[k][j])
            wrench = log.true_grasp_wrench[k][j]
            lever = log.true_grasp_point[k][j] - terms.ee_pose[:3, 3]
            at_flange = np.r_[wrench[:3], wrench[3:] + np.cross(lever, wrench[:3])]
            residual = (log.tau[k][j] + terms.jacobian.T @ at_flange - damping * log.qd[k][j]
                        - terms.mass @ qdd[j] - terms.bias)  # fmt: skip
            size = float(np.abs(torques[k][i]).max())
            assert 1e-5 < size < 1e-4
            assert np.abs(residual + torques[k][i]).max() < 0.05 * size


def test_a_ur5_leader_with_a_panda_follower_is_within_its_certificate_in_the_hold() -> None:
    """beam_carry's carry with a UR5 leader: the compiled Panda's gravity torques did work
    on the final hold's slow motion (1.8 nW above the bound without W_c)."""
    text = (
        (ROOT / "scenarios" / "beam_carry.toml")
        .read_text()
        .replace("video = true", "video = false")
    )
    text = text.replace('model = "panda"\nbase = [0.0', 'model = "ur5"\nbase = [0.0', 1)
    scenario = read_scenario(text, source=ROOT / "scenarios")
    assert isinstance(scenario, MujocoScenario)
    summary = run_carry_setup(build_setup(scenario)).summary
    assert summary["Vdot_within_certificate"] is True, summary["Vdot_certificate_failure"]
    assert summary["passed"], summary["failures"]


@given(mass=st.floats(0.6, 4.0))
@settings(max_examples=5, deadline=None)
def test_the_certificates_object_is_the_compiled_scenes(mass: float) -> None:
    """The object's mass and inertia the certificate takes are the compiled scene's (its
    body and grippers), within the XML's six digits of the scenario's."""
    import mujoco

    from tandem.sim.mujoco.certificate_plant import compiled_object
    from tandem.sim.mujoco.parts import HANDLE_INERTIA

    text = (
        (ROOT / "scenarios" / "beam_carry.toml")
        .read_text()
        .replace("video = true", "video = false")
    )
    scenario = read_scenario(
        text.replace("mass = 2.0 ", f"mass = {mass!r} "), source=ROOT / "scenarios"
    )
    assert isinstance(scenario, MujocoScenario)
    setup = build_setup(scenario)
    scene = setup.scene
    found, inertia = compiled_object(setup)
    model = scene.model
    compiled = model.body_mass[scene.object_body] + sum(
        model.body_mass[h] for h in scene.handle_body
    )
    assert found == pytest.approx(compiled, abs=1e-12)
    assert found == pytest.approx(mass, rel=5e-6)
    body = scene.body
    planned = (
        body.rotation_world @ np.diag(body.inertia + 2 * HANDLE_INERTIA) @ body.rotation_world.T
    )
    assert np.abs(inertia - planned).max() <= 1e-5 * np.abs(planned).max()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert found == pytest.approx(
        float(data.cinert[scene.object_body][9])
        + sum(float(data.cinert[h][9]) for h in scene.handle_body),
        abs=1e-12,
    )
