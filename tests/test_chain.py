"""The one-pass chain kernel (tandem.robots.chain) against Pinocchio, on random chains.

Each chain is a random serial URDF: revolute, continuous and prismatic joints about
random unit axes, random joint origins, masses, centres of mass, inertias (inside the
triangle inequality), armature, base pose and an end-effector on a link of the chain.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem._native import AVAILABLE
from tandem.robots import from_urdf, load
from tandem.robots.chain import ChainTerms, chain_parameters

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="the C kernels are not built")


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def _rpy(rotation: np.ndarray) -> str:
    """URDF roll-pitch-yaw of a rotation (R = Rz(y) Ry(p) Rx(r))."""
    pitch = np.arcsin(-np.clip(rotation[2, 0], -1.0, 1.0))
    roll = np.arctan2(rotation[2, 1], rotation[2, 2])
    yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    return f"{float(roll)!r} {float(pitch)!r} {float(yaw)!r}"


def _random_urdf(tmp_path, rng: np.random.Generator, joints: int, ee_link: int) -> str:
    links, chain = [], []
    for i in range(joints + 1):
        mass = 0.2 + 3.0 * rng.random()
        principal = 0.01 + 0.1 * rng.random(3)
        principal[2] = min(principal[2], principal[0] + principal[1] - 1e-3)  # triangle
        principal[2] = max(principal[2], abs(principal[0] - principal[1]) + 1e-3)
        rot = _rotation(rng)
        inertia = rot @ np.diag(principal) @ rot.T
        com = " ".join(repr(float(c)) for c in 0.1 * rng.normal(size=3))
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        terms = dict(zip(keys, inertia[np.triu_indices(3)], strict=True))
        tensor = " ".join(f"{key}='{float(value)!r}'" for key, value in terms.items())
        links.append(
            f"<link name='l{i}'><inertial><origin xyz='{com}' rpy='0 0 0'/>"
            f"<mass value='{float(mass)!r}'/><inertia {tensor}/></inertial></link>"
        )
    for i in range(joints):
        kind = rng.choice(["revolute", "continuous", "prismatic"])
        axis = rng.normal(size=3)
        if rng.random() < 0.5:  # often an axis-aligned joint, as real arms have
            axis = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
        axis /= np.linalg.norm(axis)
        xyz = " ".join(repr(float(c)) for c in 0.3 * rng.normal(size=3))
        limit = (
            "" if kind == "continuous" else "<limit lower='-3' upper='3' effort='50' velocity='2'/>"
        )
        chain.append(
            f"<joint name='j{i}' type='{kind}'><parent link='l{i}'/><child link='l{i + 1}'/>"
            f"<origin xyz='{xyz}' rpy='{_rpy(_rotation(rng))}'/>"
            f"<axis xyz='{' '.join(repr(float(a)) for a in axis)}'/>{limit}</joint>"
        )
    tip = " ".join(repr(float(c)) for c in 0.1 * rng.normal(size=3))
    chain.append(
        f"<joint name='ee_joint' type='fixed'><parent link='l{ee_link}'/><child link='ee'/>"
        f"<origin xyz='{tip}' rpy='{_rpy(_rotation(rng))}'/></joint>"
    )
    links.append("<link name='ee'/>")
    path = tmp_path / f"chain_{rng.integers(1 << 30)}.urdf"
    path.write_text("<robot name='chain'>" + "".join(links + chain) + "</robot>")
    return str(path)


def _pinocchio(arm, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    """Eq 1's terms from Pinocchio's own algorithms (the reference)."""
    model, data = arm.pinocchio_model, arm.pinocchio_model.createData()
    frame, lwa = arm.pinocchio_model.getFrameId(arm.ee_frame), pin.LOCAL_WORLD_ALIGNED
    out = {"coriolis": pin.computeCoriolisMatrix(model, data, q, qd)}
    out["jacobian"] = pin.getFrameJacobian(model, data, frame, lwa).reshape(6, -1)
    jdot = pin.getFrameJacobianTimeVariation(model, data, frame, lwa).reshape(6, -1)
    out["jacobian_dot"] = jdot
    out["jacobian_dot_qd"] = jdot @ qd
    out["ee_pose"] = pin.updateFramePlacement(model, data, frame).homogeneous
    out["mass"] = pin.crba(model, data, q)
    out["bias"] = pin.rnea(model, data, q, qd, np.zeros(arm.nv))
    out["gravity"] = pin.computeGeneralizedGravity(model, data, q)
    return {key: np.array(value) for key, value in out.items()}


def _agrees(arm, chain: ChainTerms, rng: np.random.Generator) -> None:
    """The kernel's terms, ArmModel.control_terms and ArmModel.dynamics (which take it)
    against Pinocchio's, at random states."""
    for _ in range(5):
        q = arm.random_configuration(rng)
        qd = 2.0 * rng.normal(size=arm.nv)
        ref = _pinocchio(arm, q, qd)
        got = chain(q, qd)
        assert got is not None
        named = dict(zip(("mass", "bias", "gravity", "jacobian", "ee_pose"), got, strict=True))
        named_terms = arm.control_terms(q, qd)._asdict()
        named_dynamics = arm.dynamics(q, qd)._asdict()
        full = chain.dynamics(q, qd, jacobian_dot=True)
        assert full is not None
        named_rate = {"jacobian_dot": full[7]}
        for terms in (named, named_terms, named_dynamics, named_rate):
            for name, value in terms.items():
                expected = ref[name]
                scale = max(1.0, float(np.abs(expected).max()))
                assert np.abs(value - expected).max() <= 1e-11 * scale, name


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8), st.data())
def test_the_kernel_equals_pinocchio_on_random_chains(tmp_path_factory, seed, joints, data):
    rng = np.random.default_rng(seed)
    ee_link = data.draw(st.integers(1, joints), label="ee link")  # a mid link, or the last
    path = _random_urdf(tmp_path_factory.mktemp("chains"), rng, joints, ee_link)
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = _rotation(rng), rng.normal(size=3)
    arm = from_urdf(path, "ee", base=base, armature=0.1 * rng.random(joints))
    chain = arm.chain_terms()
    assert chain is not None
    _agrees(arm, chain, rng)


@pytest.mark.parametrize("name", ["panda", "ur5", "planar2"])
def test_the_kernel_equals_pinocchio_on_the_named_robots(name: str) -> None:
    arm = load(name)
    chain = arm.chain_terms()
    assert chain is not None
    _agrees(arm, chain, np.random.default_rng(3))


def test_a_state_of_the_wrong_length_or_type_is_left_to_the_caller() -> None:
    chain = load("panda").chain_terms()
    assert chain is not None
    assert chain(np.zeros(6), np.zeros(7)) is None
    assert chain(np.zeros(7), np.zeros(7, dtype=np.float32)) is None
    assert chain(np.zeros(7), [0.0] * 7) is None  # type: ignore[arg-type]


def test_a_model_that_is_not_a_serial_chain_is_not_taken() -> None:
    import pinocchio as pin

    model = pin.buildSampleModelHumanoidRandom()  # a tree with a free-flyer root
    assert chain_parameters(model, model.nframes - 1) is None


def test_the_buffers_are_reused_and_the_model_is_read_once() -> None:
    arm = load("panda")
    chain = arm.chain_terms()
    assert chain is not None
    first = chain(np.zeros(7), np.zeros(7))
    second = chain(np.full(7, 0.1), np.zeros(7))
    assert first is not None and second is not None
    assert first[0] is second[0]  # one buffer: valid until the next call
