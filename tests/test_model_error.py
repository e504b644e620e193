"""A controller's model that is not the plant: wrong link inertias and armature (seeded),
and joint friction in the plant only (``[model_error]``)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import InputError
from tandem.robots import load
from tandem.robots.perturb import with_inertia_errors
from tandem.scenario.overrides import apply_overrides, toml_text
from tandem.scenario.read import read_scenario
from tandem.sim import build

ROOT = Path(__file__).resolve().parents[1]
Q = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
PANDA = load("panda", armature=0.1)


@settings(max_examples=8, deadline=None)
@given(
    mass=st.floats(0.0, 0.9),
    com=st.floats(0.0, 0.9),
    armature=st.floats(0.0, 0.9),
    seed=st.integers(0, 2**32),
)
def test_the_kinematics_stay_and_the_inertias_move_as_drawn(
    mass: float, com: float, armature: float, seed: int
) -> None:
    wrong, drawn = with_inertia_errors(
        PANDA, mass=mass, com=com, armature=armature, rng=np.random.default_rng(seed)
    )
    true, off = PANDA.dynamics(Q, np.zeros(7)), wrong.dynamics(Q, np.zeros(7))
    np.testing.assert_allclose(off.jacobian, true.jacobian, atol=1e-12)
    np.testing.assert_allclose(wrong.ee_pose(Q), PANDA.ee_pose(Q), atol=1e-12)
    model, wrong_model = PANDA.pinocchio_model, wrong.pinocchio_model
    total = sum(i.mass for i in model.inertias)
    assert sum(i.mass for i in wrong_model.inertias) == pytest.approx(
        total, rel=mass + 1e-12
    )  # every link within its fraction
    for factor in drawn.mass_factor.values():
        assert factor == pytest.approx(1 - mass) or factor == pytest.approx(1 + mass)
    for shift in drawn.com_shift.values():
        assert np.linalg.norm(shift) <= com * 1.0 + 1e-12  # Panda COM offsets are < 1 m
    np.testing.assert_allclose(
        wrong.armature, np.asarray(PANDA.armature) * np.array(drawn.armature_factor)
    )
    again, _ = with_inertia_errors(
        PANDA, mass=mass, com=com, armature=armature, rng=np.random.default_rng(seed)
    )
    np.testing.assert_array_equal(again.dynamics(Q, np.zeros(7)).gravity, off.gravity)


def test_no_error_is_the_same_model() -> None:
    same, _ = with_inertia_errors(PANDA, rng=np.random.default_rng(0))
    a, b = PANDA.dynamics(Q, np.ones(7)), same.dynamics(Q, np.ones(7))
    np.testing.assert_allclose(b.mass, a.mass, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(b.gravity, a.gravity, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("bad", [-0.1, 0.95, float("nan"), "x"])
def test_a_fraction_out_of_range_is_refused(bad: object) -> None:
    with pytest.raises(InputError, match=r"fraction from 0 to 0\.9"):
        with_inertia_errors(PANDA, mass=bad, rng=np.random.default_rng(0))  # type: ignore[arg-type]


def _carry(*sets: str):  # type: ignore[no-untyped-def]
    data = tomllib.loads((ROOT / "scenarios" / "beam_carry.toml").read_text())
    return build(read_scenario(toml_text(apply_overrides(data, ["video=false", *sets]))))


def test_without_model_error_the_controller_computes_with_the_plants_models() -> None:
    setup = _carry()
    assert setup.controller_arms == tuple(setup.scene.arms) and setup.inertia_errors == ()
    assert "frictionloss" not in setup.scene.xml


def test_the_plant_keeps_the_truth_and_friction_and_the_summary_rebuilds_the_model() -> None:
    """The saved scene holds the plant's joint friction and the true inertias; the
    controller's model, rebuilt independently from the URDF and the summary's draws,
    is the one it computes with."""
    from tandem.sim.mujoco.verdict import _model_error

    setup = _carry(
        "model_error.link_mass=0.1", "model_error.armature=0.2", "model_error.seed=7",
        "model_error.joint_viscous=0.4", "model_error.joint_coulomb=0.3",
    )  # fmt: skip
    plant = mujoco.MjModel.from_xml_string(setup.scene.xml)
    arm0 = [plant.joint(f"arm0/{name}").dofadr[0] for name in PANDA.joint_names]
    np.testing.assert_allclose(plant.dof_frictionloss[arm0], 0.3)
    truth = setup.scene.arms[0]
    np.testing.assert_allclose(plant.dof_damping[arm0], np.asarray(truth.damping) + 0.4)
    np.testing.assert_allclose(plant.dof_armature[arm0], truth.armature)  # the truth
    table = _model_error(setup)
    for k, controller in enumerate(setup.controller_arms):
        plant_arm = setup.scene.arms[k]
        factors, shifts = table["mass_factors"][k], table["com_shifts"][k]
        assert factors and {round(f, 12) for f in factors.values()} <= {0.9, 1.1}
        model = pin.buildModelFromXML(_rebuilt(plant_arm.urdf_xml, factors, shifts))
        q = PANDA.neutral() + 0.3
        expected = pin.computeGeneralizedGravity(model, model.createData(), q)
        got = controller.dynamics(q, np.zeros(controller.nv)).gravity
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10)
        true = plant_arm.dynamics(q, np.zeros(plant_arm.nv)).gravity
        assert np.abs(got - true).max() > 1e-3  # the controller's model is off
        np.testing.assert_allclose(
            controller.armature,
            np.asarray(plant_arm.armature) * np.asarray(table["armature_factors"][k]),
        )


def _rebuilt(xml: str, factors: dict[str, float], shifts: dict[str, list[float]]) -> str:
    """The URDF with each link's mass and inertia scaled and its centre of mass moved, as
    the summary says (written here apart from tandem's own perturbation)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "")
        mass = inertial.find("mass")
        assert mass is not None
        mass.set("value", str(float(mass.get("value", "0")) * factors[name]))
        tensor = inertial.find("inertia")
        assert tensor is not None
        for key, value in list(tensor.attrib.items()):
            tensor.set(key, str(float(value) * factors[name]))
        origin = inertial.find("origin")
        xyz = (
            [0.0, 0.0, 0.0]
            if origin is None
            else [float(v) for v in origin.get("xyz", "0 0 0").split()]
        )
        moved = [a + b for a, b in zip(xyz, shifts[name], strict=True)]
        if origin is None:
            origin = ET.SubElement(inertial, "origin")
        origin.set("xyz", " ".join(map(str, moved)))
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize(
    ("key", "value"),
    [("link_mass", "1.5"), ("link_com", "-0.1"), ("armature", "nan"), ("joint_viscous", "-1"),
     ("joint_coulomb", "1e400"), ("seed", "-3"), ("bogus", "1")],
)  # fmt: skip
def test_a_bad_model_error_key_is_one_line_naming_it(tmp_path: Path, key: str, value: str) -> None:
    args = ["simulate", str(ROOT / "scenarios" / "beam_carry.toml"), "--out", str(tmp_path / "o")]
    result = CliRunner().invoke(app, [*args, "--set", f"model_error.{key}={value}"])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and f"model_error.{key}" in lines[0], result.output


@pytest.mark.parametrize("friction", [(-0.1, 0.0), (0.0, float("nan")), ("x", 0.0), (1.0,)])
def test_build_scene_refuses_a_bad_joint_friction(friction: tuple[object, ...]) -> None:
    from tandem.sim.mujoco.scene import build_scene

    scene = _carry().scene
    with pytest.raises(InputError, match="joint_friction"):
        build_scene(
            scene.arms, scene.grasps, scene.body, physics_dt=0.001,
            joint_friction=friction,  # type: ignore[arg-type]
        )  # fmt: skip
