"""The mujoco engine: two Pandas carry a beam on a physics engine tandem did not write.

One short carry (the beam_carry scenario with a shorter path and hold) runs once for the
module; the tests check its goals against independent recomputations: a plain-MuJoCo
replay of the logged torques through the saved scene.xml, the sensor balance against the
object's weight, θ* and the energies recomputed with Pinocchio and a dense θ scan.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import ScenarioError
from tandem.load import split
from tandem.load.pair import split_pair
from tandem.results import Results
from tandem.sim import parse_scenario
from tandem.sim.mujoco.run import run_carry, save_carry

ROOT = Path(__file__).resolve().parents[1]
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text()
SHORT = BEAM.replace("duration = 12.0", "duration = 10.0").replace("video = true", "video = false")
"""The beam carry at its own path speed with a shorter final hold (the carry's tracking
tolerances are per control step: a path run faster asks F_d to change faster)."""
runner = CliRunner()


@pytest.fixture(scope="module")
def carried(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    scenario = parse_scenario(SHORT)
    run = run_carry(scenario)
    out = tmp_path_factory.mktemp("carry") / "run"
    save_carry(run, out, video=False)
    return run, out


def test_short_carry_meets_the_goals(carried: tuple[object, Path]) -> None:
    run, _ = carried
    summary = run.summary  # type: ignore[attr-defined]
    assert summary["passed"], summary["failures"]
    assert not summary["incomplete"]
    assert summary["final_object_error"] < 5e-3
    assert summary["final_force_error"] < 1.0
    assert summary["mass_error_fraction"] < 0.02
    assert summary["sensor_balance_error_fraction"] < 0.01
    assert summary["max_energy_ratio_step"] <= 1.0 + 1e-9
    assert summary["V_nonincreasing_in_hold"]
    for k, arm in enumerate(run.setup.scene.arms):  # type: ignore[attr-defined]
        logged = np.abs(run.log.tau[k])  # type: ignore[attr-defined]
        assert np.all(logged <= arm.effort_limit + 1e-12)  # the torque applied, not asked


def test_results_reload_with_the_issue_columns(carried: tuple[object, Path]) -> None:
    _, out = carried
    results = Results.load(out)
    names = set(results.columns)
    for a in (1, 2):
        for i in range(7):
            assert {f"q{a}_{i}", f"qd{a}_{i}", f"tau{a}_{i}"} <= names
        for j in range(6):
            assert f"F{a}_{j}" in names
    assert {"theta", "energy", "energy_even", "obj_x", "obj_y", "obj_z"} <= names
    summary = json.loads((out / "summary.json").read_text())
    for key in ("realtime_factor", "mass_estimate", "max_internal_force_error",
                "final_object_error", "energy_ratio_optimal_vs_even", "physics_dt",
                "control_dt", "incomplete"):  # fmt: skip
        assert key in summary
    assert (out / "scene.xml").is_file()


def _wrist_rates_from_joints(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Each wrist's δ̇ (2, 6) from its own joints at the state in ``data``: the slides'
    velocities along their world axes and the ball's angular velocity (in the gripper's
    frame) turned to the world; ``[v, ω]``."""
    mujoco.mj_kinematics(model, data)
    out = np.zeros((2, 6))
    for k in range(2):
        for axis in "xyz":
            joint = model.joint(f"arm{k}/tandem_sensor_{axis}")
            out[k, :3] += data.qvel[joint.dofadr[0]] * data.xaxis[joint.id]
        ball = model.joint(f"arm{k}/tandem_sensor_rot").dofadr[0]
        gripper = data.xmat[model.body(f"arm{k}/tandem_handle").id].reshape(3, 3)
        out[k, 3:] = gripper @ data.qvel[ball : ball + 3]
    return out


def test_replay_through_scene_xml_reproduces_the_log(carried: tuple[object, Path]) -> None:
    """Plain MuJoCo, the saved scene and the logged torques give the logged trajectory:
    the joints, the object's centre and twist at each row's state, and each wrist's
    deflection rate, from the wrist's own joints, at the period's last physics step."""
    _, out = carried
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    results = Results.load(out)
    cols = results.columns
    summary = json.loads((out / "summary.json").read_text())
    substeps = summary["physics_substeps"]
    qadr = [
        np.array([model.joint(f"arm{k}/panda_joint{i + 1}").qposadr[0] for i in range(7)])
        for k in range(2)
    ]
    grasps = [model.equality(f"arm{k}/grasp").id for k in range(2)]
    fixture = model.equality("fixture").id
    rows = len(cols["t"])
    obj = model.joint("object")
    names = ("x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz")
    worst = np.zeros(3)  # the joints [rad], the object's state, the wrists' rates
    for row in range(rows):
        for k in range(2):
            logged = np.array([cols[f"q{k + 1}_{i}"][row] for i in range(7)])
            worst[0] = max(worst[0], float(np.abs(data.qpos[qadr[k]] - logged).max()))
        pose, v = data.qpos[obj.qposadr[0] :], data.qvel[obj.dofadr[0] :]
        turn = np.empty(9)
        mujoco.mju_quat2Mat(turn, pose[3:7])
        state = np.r_[pose[:3], v[:3], turn.reshape(3, 3) @ v[3:6]]
        logged = np.array([cols[f"obj_{n}"][row] for n in names])
        worst[1] = max(worst[1], float(np.abs(state - logged).max()))
        if row == rows - 1:
            break
        data.ctrl[:] = [cols[f"tau{k + 1}_{i}"][row] for k in range(2) for i in range(7)]
        closed = cols["grasp_closed"][row] > 0.5
        for index in grasps:
            data.eq_active[index] = closed
        data.eq_active[fixture] = not closed
        if substeps > 1:
            mujoco.mj_step(model, data, nstep=substeps - 1)
        rates = _wrist_rates_from_joints(model, data)
        logged = np.array([[cols[f"true_dwrist{k + 1}_{j}"][row] for j in range(6)]
                           for k in range(2)])  # fmt: skip
        worst[2] = max(worst[2], float(np.abs(rates - logged).max()))
        mujoco.mj_step(model, data)
    assert worst[0] < 1e-6  # the CSV keeps 17 digits: the replay is the run
    assert worst[1] < 1e-9 and worst[2] < 1e-9, worst


def test_static_sensors_carry_the_weight(carried: tuple[object, Path]) -> None:
    run, _ = carried
    log = run.log  # type: ignore[attr-defined]
    end = log.t >= log.t[-1] - 0.3
    total = log.wrench[0][end, 2] + log.wrench[1][end, 2]
    weight = -2.0 * 9.81
    assert np.all(np.abs(total - weight) < 0.01 * abs(weight))


def test_theta_and_energies_agree_with_a_dense_scan(carried: tuple[object, Path]) -> None:
    """θ* from the log minimises Σ|B − Jᵀ F(θ)|² over a dense θ grid, recomputed with the
    controller's own Pinocchio models at logged states."""
    run, _ = carried
    log, setup = run.log, run.setup  # type: ignore[attr-defined]
    arms = setup.scene.arms
    rows = np.flatnonzero(np.array([p == "carry" for p in log.phase]))[::500]
    grid = np.linspace(0.0, 1.0, 2001)
    for row in rows:
        dyns = [arms[k].dynamics(log.q[k][row], log.qd[k][row]) for k in range(2)]
        load = log.load[row]
        desired = np.stack([log.desired[0][row], log.desired[1][row]])
        rel = np.stack([log.offsets[0][row], log.offsets[1][row]])
        offsets = np.stack([d.ee_pose[:3, 3] for d in dyns])
        # one COM: the grasp points are the end-effectors up to the sensors' deflection
        assert np.linalg.norm((offsets[0] - rel[0]) - (offsets[1] - rel[1])) < 0.02
        energies = []
        for theta in grid:
            wrenches = split(load, theta, np.zeros(6), rel)
            energies.append(
                sum(
                    float(np.sum((d.bias - d.jacobian.T @ w) ** 2))
                    for d, w in zip(dyns, wrenches, strict=True)
                )
            )
        best = grid[int(np.argmin(energies))]
        assert abs(best - log.theta[row]) < 2e-3
        assert np.allclose(split_pair(load, log.theta[row], np.zeros(6), rel), desired, atol=1e-9)
        recomputed = sum(
            float(np.sum((d.bias - d.jacobian.T @ w) ** 2))
            for d, w in zip(dyns, desired, strict=True)
        )
        assert recomputed == pytest.approx(log.energy[row], rel=1e-9)


@pytest.mark.slow
def test_asymmetric_carry_saves_energy() -> None:
    """A Panda and a UR5, the COM near the UR5: θ* far from ½ and a large saving."""
    text = (ROOT / "scenarios" / "asymmetric_carry.toml").read_text()
    text = text.replace("duration = 12.0", "duration = 10.0")  # its path, a shorter hold
    summary = run_carry(parse_scenario(text.replace("video = true", "video = false"))).summary
    assert summary["passed"], summary["failures"]
    assert summary["theta_final"] < 0.2
    assert summary["energy_ratio_optimal_vs_even"] <= 0.8
    assert summary["max_energy_ratio_step"] <= 1.0


@pytest.mark.slow
def test_three_pandas_carry_a_triangular_plate() -> None:
    """Three arms in MuJoCo: one leader, two followers on the simplex shares, the
    certificate and the tracking in motion on."""
    text = (ROOT / "scenarios" / "three_arm_plate.toml").read_text()
    run = run_carry(parse_scenario(text.replace("video = true", "video = false")))
    summary = run.summary
    assert summary["passed"], summary["failures"]
    assert len(summary["shares_final"]) == 3
    assert sum(summary["shares_final"]) == pytest.approx(1.0, abs=1e-9)
    assert min(summary["shares_final"]) >= 0.0
    assert summary["max_energy_ratio_step"] <= 1.0 + 1e-9
    assert summary["sensor_balance_error_fraction"] < 0.01
    assert summary["mass_error_fraction"] < 0.02


def test_one_arm_is_not_a_carry(tmp_path: Path) -> None:
    lines = BEAM.split("[[arms]]")
    text = lines[0] + "[[arms]]" + lines[1] + "[sensor]" + BEAM.split("[sensor]", 1)[1]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.key == "arms"


BAD = [
    ("physics_dt = 0.001", "physics_dt = 0.0007", "control_dt"),
    ("grasp = [-0.3, 0.0, 0.0]", "grasp = [-0.5, 0.0, 0.0]", "arms[0].grasp"),
    ("base = [1.2, 0.0, 0.0]", "base = [3.0, 0.0, 0.0]", "arms[1].base"),
    ("mass = 2.0                # [kg]", "mass = -2.0", "object.mass"),
    ("mass = 2.0                # [kg]", "mass = 0.0", "object.mass"),
    (
        "mass = 2.0                # [kg]",
        "mass = 2.0\ninertia = [0.1, 0.01, 0.01]",
        "object.inertia",
    ),
    (
        "mass = 2.0                # [kg]",
        "mass = 2.0\ninertia = [0.1, -0.01, 0.1]",
        "object.inertia[1]",
    ),
    ("mass = 2.0                # [kg]", 'mass = 2.0\nmesh = "no/such/beam.stl"', "object.mesh"),
    ('model = "panda"\nbase = [1.2', 'model = "no/such/arm.urdf"\nbase = [1.2', "arms[1].model"),
    ("stiffness = 5000.0           # [N/m]", "stiffness = 5.0e6", "sensor.stiffness"),
    ("base = [1.2, 0.0, 0.0]", "base = [0.0, 0.0, 0.0]", "arms[1].base"),
    ("kf = 0.5", "kf = -1.0", "follower.kf"),
    ('shape = "box"', 'shape = "triangle"', "object.size"),
    ("duration = 12.0", "duration = 1.0e6", "duration"),  # logs that would not fit
    ("duration = 12.0", "duration = 5000.0\nwall_budget = 10.0", "wall_budget"),
]


@pytest.mark.parametrize(("old", "new", "key"), BAD, ids=[b[2] + ":" + b[1][:20] for b in BAD])
def test_bad_scenario_names_its_key(old: str, new: str, key: str, tmp_path: Path) -> None:
    assert old in BEAM
    text = BEAM.replace(old, new, 1)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.key == key, str(info.value)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    result = runner.invoke(app, ["simulate", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert key in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


PLATE = (ROOT / "scenarios" / "three_arm_plate.toml").read_text()
PLATE_BAD = [
    ("grasp = [0.3, 0.0, 0.0]", "grasp = [0.4, 0.0, 0.0]", "arms[0].grasp"),
    ("grasp = [0.3, 0.0, 0.0]", "grasp = [0.3, 0.0, 0.02]", "arms[0].grasp"),
    ("base = [-0.3, -0.519615, 0.0]", "base = [-0.3, 0.519615, 0.0]", "arms[2].base"),
]


@pytest.mark.parametrize(("old", "new", "key"), PLATE_BAD, ids=[b[1] for b in PLATE_BAD])
def test_bad_plate_names_its_key(old: str, new: str, key: str) -> None:
    assert old in PLATE
    with pytest.raises(ScenarioError) as info:
        parse_scenario(PLATE.replace(old, new, 1))
    assert info.value.key == key, str(info.value)


class _Kicked:
    """The real controller, until it commands NaN torques at ``at`` [s] (a broken one)."""

    def __init__(self, controller: object, at: float) -> None:
        self.controller, self.at = controller, at

    def step(self, t: float, states: list, readings: list) -> object:
        command = self.controller.step(t, states, readings)  # type: ignore[attr-defined]
        if t >= self.at:
            command.torques = [np.full_like(tau, np.nan) for tau in command.torques]
        return command


def test_a_blow_up_stops_with_one_line_and_keeps_the_log() -> None:
    from tandem.sim.mujoco.loop import run_loop
    from tandem.sim.mujoco.plant import Plant
    from tandem.sim.mujoco.setup import build_setup

    setup = build_setup(parse_scenario(SHORT))
    log = run_loop(
        Plant(setup.scene), _Kicked(setup.controller(), 0.5), duration=2.0,  # type: ignore[arg-type]
        control_dt=0.001, substeps=1, weight_scale=19.62,
    )  # fmt: skip
    assert log.incomplete
    assert log.stop_reason is not None and log.stop_reason.startswith("diverged at t = 0.5")
    assert "\n" not in log.stop_reason
    assert 500 <= log.steps < 2001  # the partial log is kept, up to the blow-up
    assert np.isfinite(log.q[0][: log.steps - 1]).all()


@pytest.mark.parametrize("reference", [False, True], ids=["c_path", "python_loop"])
def test_the_wall_clock_budget_stops_a_run(reference: bool, monkeypatch) -> None:
    """A budget above half the up-front estimate (the setup refuses less) stops a run that
    outlasts it, on either loop: the progress observer, called every 100 control steps,
    takes 5 ms of wall time, so the 10 s carry takes at least 0.5 s whatever the machine's
    speed, against its 0.31 s budget."""
    import time

    monkeypatch.setenv("TANDEM_REFERENCE_LOOP", "1" if reference else "0")
    text = SHORT.replace("video = false", "video = false\nwall_budget = 0.31")
    run = run_carry(parse_scenario(text), progress=lambda t: time.sleep(0.005))
    summary = run.summary
    assert summary["incomplete"] and not summary["passed"]
    assert "wall-clock budget" in summary["stop_reason"]
    assert run.log.t[-1] < 10.0  # stopped before the end


@pytest.mark.parametrize("speed", [1e12, np.inf, np.nan])
def test_the_plant_reports_mujocos_own_instability_verdict(
    speed: float, tmp_path, monkeypatch
) -> None:
    """A huge or non-finite velocity (MuJoCo's bad-state warnings; it resets the state):
    the plant says unstable, and a healthy step does not."""
    from tandem.sim.mujoco.plant import Plant
    from tandem.sim.mujoco.setup import build_setup

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs
    setup = build_setup(parse_scenario(SHORT))
    plant = Plant(setup.scene)
    zero = [np.zeros(len(a)) for a in setup.scene.dof_arm]
    plant.step(zero, 1)
    assert not plant.unstable()
    plant.data.qvel[0] = speed
    plant.step(zero, 1)
    assert plant.unstable()
