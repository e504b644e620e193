"""The torsional spring's turn in the MuJoCo certificate (``certificate_wrists.turn_work``)
against MuJoCo's own ball joint: the world moment's rate, by finite differences of the
joint's spring moment, is ``k_r ω_rel`` plus the turn."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from tandem.sim.mujoco.certificate_wrists import turn_work  # noqa: E402

STIFFNESS = 100.0
XML = f"""<mujoco><option gravity="0 0 0"/><worldbody>
<body name="ee" pos="0 0 1"><freejoint/>
 <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
 <body name="handle" pos="0.05 0 0"><joint name="ball" type="ball" stiffness="{STIFFNESS}"/>
  <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/></body>
</body></worldbody></mujoco>"""


def _moment(model, data):  # type: ignore[no-untyped-def]
    """The world moment the handle's spring exerts on the end-effector, and both spins."""
    mujoco.mj_forward(model, data)
    address = model.joint("ball").qposadr[0]
    theta = np.zeros(3)
    mujoco.mju_quat2Vel(theta, data.qpos[address : address + 4], 1.0)
    spins = []
    for name in ("ee", "handle"):
        twist = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, model.body(name).id,
                                 twist, 0)  # fmt: skip
        spins.append(twist[:3].copy())
    rotation = data.xmat[model.body("ee").id].reshape(3, 3)
    return STIFFNESS * rotation @ theta, spins[0], spins[1]


@pytest.mark.parametrize("seed", range(4))
def test_the_turn_is_the_ball_joints(seed: int) -> None:
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    address = model.joint("ball").qposadr[0]
    data.qpos[3:7] = rng.normal(size=4)
    data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
    turn = np.r_[1.0, 0.2 * rng.normal(size=3)]  # up to about half a radian
    data.qpos[address : address + 4] = turn / np.linalg.norm(turn)
    data.qvel[:] = rng.normal(size=model.nv)
    moment, ee, handle = _moment(model, data)
    state, step, rates = data.qpos.copy(), 1e-7, []
    for sign in (1.0, -1.0):
        moved = state.copy()
        mujoco.mj_integratePos(model, moved, data.qvel, sign * step)
        data.qpos[:] = moved
        rates.append(_moment(model, data)[0])
    measured = (rates[0] - rates[1]) / (2.0 * step)
    setup = SimpleNamespace(
        scene=SimpleNamespace(
            grasps=[
                SimpleNamespace(
                    compliance=SimpleNamespace(torsional_stiffness=STIFFNESS, torsional_damping=0.0)
                )
            ]
        )
    )
    relative = np.zeros((3, 1, 6))
    relative[..., 3:] = handle - ee
    true = np.zeros((3, 1, 6))
    true[..., 3:] = moment
    twists = np.zeros((3, 1, 6))
    twists[..., 3:] = ee
    ef = np.zeros((3, 1, 6))
    ef[:, 0, 3:] = STIFFNESS * np.eye(3)  # picks each component of the turn
    turned = turn_work(setup, ef, true, twists, relative)  # type: ignore[arg-type]
    expected = measured - STIFFNESS * (handle - ee)
    assert np.linalg.norm(turned - expected) < 1e-6 * np.linalg.norm(measured)
    assert np.linalg.norm(expected) > 1e-2 * np.linalg.norm(measured)  # the turn is there
