"""The wrist sensors as they are (tandem.sim.mujoco.sensors) and the controller's filter
and bias estimate (tandem.control.wrist_filter): the noise's statistics, the bias added
exactly, the latency against MuJoCo's own sensor history, the saturation, the filter's
step response and delay against their formulas, the bias estimate against noise/√n, the
neutral stages bit for bit, a replay of a noisy run, and each bad key refused."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tandem.control.wrist_filter import WristFilter, filter_delay, gripper_reading
from tandem.sim import parse_scenario
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.run import run_carry_setup, save_carry
from tandem.sim.mujoco.sensors import SensorModel, WristSensors
from tandem.sim.mujoco.setup import build_setup
from test_hostile_mujoco import _refused as refused

ROOT = Path(__file__).resolve().parents[1]
BEAM = (ROOT / "scenarios" / "beam_carry.toml").read_text().replace("video = true", "video = false")
SHORT = BEAM.replace("duration = 12.0", "duration = 3.2")
"""The beam carry up to the carry's first 0.2 s: approach, grasp, identification."""


def _with_sensor(text: str, keys: str) -> str:
    return text.replace("[sensor]\n", "[sensor]\n" + keys + "\n", 1)


# --- the plant's side: noise, bias, drift, saturation -----------------------------------


@settings(max_examples=20, deadline=None)
@given(
    force=st.floats(0.01, 10.0),
    moment=st.floats(0.001, 1.0),
    seed=st.integers(0, 2**32),
)
def test_white_noise_has_its_rms_within_sampling_error(
    force: float, moment: float, seed: int
) -> None:
    steps, count = 5000, 2
    sensors = WristSensors(SensorModel(noise_force=force, noise_moment=moment, seed=seed),
                           count, steps, 1e-3)  # fmt: skip
    noise = np.stack([sensors.error(n) for n in range(steps)])  # (T, N, 6)
    samples = steps * count
    rms = np.sqrt(np.mean(noise**2, axis=(0, 1)))
    expected = np.r_[np.full(3, force), np.full(3, moment)]
    # the rms of n normal draws has a relative standard error 1/√(2n): five of them
    assert np.all(np.abs(rms / expected - 1.0) < 5.0 / math.sqrt(2 * samples))
    assert np.all(np.abs(noise.mean(axis=(0, 1))) < 5.0 * expected / math.sqrt(samples))


@settings(max_examples=30, deadline=None)
@given(bias=st.lists(st.floats(-100.0, 100.0), min_size=6, max_size=6), step=st.integers(0, 50))
def test_a_bias_is_added_exactly(bias: list[float], step: int) -> None:
    sensors = WristSensors(SensorModel(bias=tuple(bias)), 2, 10, 1e-3)  # type: ignore[arg-type]
    ideal = np.arange(12.0).reshape(2, 6)
    measured = sensors.measured(step, ideal)
    assert np.array_equal(measured, ideal + np.array(bias))
    assert np.array_equal(sensors.added, np.broadcast_to(np.array(bias), (2, 6)))


@settings(max_examples=10, deadline=None)
@given(intensity=st.floats(0.1, 5.0), seed=st.integers(0, 2**32))
def test_the_drift_is_a_random_walk_of_its_intensity(intensity: float, seed: int) -> None:
    dt, steps, count = 1e-3, 400, 500  # 500 wrists: the walk's spread at each step
    sensors = WristSensors(SensorModel(drift_force=intensity, seed=seed), count, steps, dt)
    walk = np.stack([sensors.error(n)[:, 0] for n in range(steps)])  # (T, N)
    assert np.array_equal(walk[0], np.zeros(count))  # it starts at the bias
    variance = walk[-1].var()
    expected = intensity**2 * (steps - 1) * dt
    assert abs(variance / expected - 1.0) < 5.0 * math.sqrt(2.0 / count)
    increments = np.diff(walk, axis=0)
    assert abs(increments.std() / (intensity * math.sqrt(dt)) - 1.0) < 0.02


def test_the_draws_depend_on_the_seed_alone() -> None:
    model = SensorModel(noise_force=1.0, drift_moment=0.5, seed=7)
    short, long = WristSensors(model, 2, 10, 1e-3), WristSensors(model, 2, 100, 1e-3)
    for n in (0, 5, 50, 99):  # the short one draws more when the run goes on
        assert np.array_equal(short.error(n), long.error(n))
    other = WristSensors(SensorModel(noise_force=1.0, drift_moment=0.5, seed=8), 2, 10, 1e-3)
    assert not np.array_equal(other.error(3), short.error(3))


@settings(max_examples=30, deadline=None)
@given(limit=st.floats(0.1, 50.0), moment=st.floats(0.01, 5.0), seed=st.integers(0, 1000))
def test_saturation_clips_each_axis(limit: float, moment: float, seed: int) -> None:
    model = SensorModel(
        noise_force=30.0, noise_moment=3.0, saturation_force=limit, saturation_moment=moment,
        seed=seed,
    )  # fmt: skip
    sensors = WristSensors(model, 2, 50, 1e-3)
    ideal = np.zeros((2, 6))
    for n in range(50):
        out = sensors.measured(n, ideal)
        bound = np.r_[np.full(3, limit), np.full(3, moment)]
        assert np.all(np.abs(out) <= bound)
        assert np.array_equal(out, np.clip(sensors.added, -bound, bound))


# --- the latency, against MuJoCo's own sensor history -----------------------------------


@pytest.fixture(scope="module")
def setup() -> object:
    return build_setup(parse_scenario(SHORT))


@pytest.mark.parametrize(("latency", "substeps"), [(1, 1), (2, 1), (5, 1), (4, 3), (7, 2)])
def test_the_latency_is_exactly_l_physics_steps(setup: object, latency: int, substeps: int) -> None:
    """A reading with latency L equals MuJoCo's ideal reading L − 1 physics steps earlier
    (the ideal one already describes the state one step old): recorded from a plant
    without the stage that runs the same torques one physics step at a time."""
    scene = setup.scene  # type: ignore[attr-defined]
    sensors = WristSensors(SensorModel(latency=latency), 2, 100, 1e-3)
    late, ideal = Plant(scene, sensors), Plant(scene)
    history = [ideal.true_readings()]  # after 0, 1, 2, ... physics steps
    rng = np.random.default_rng(latency)
    for _ in range(12):
        torques = [rng.normal(0.0, 2.0, 7) for _ in range(2)]
        reading = np.stack([late.sensor_reading(k) for k in range(2)])
        steps = len(history) - 1
        expected = history[max(steps - (latency - 1), 0)]
        assert np.array_equal(reading, expected)
        late.step(torques, substeps)
        for _ in range(substeps):
            ideal.step(torques, 1)
            history.append(ideal.true_readings())
    assert not np.array_equal(history[-1], history[-2])  # the readings did change


# --- the controller's side: the filter and the bias estimate ----------------------------


@settings(max_examples=30, deadline=None)
@given(cutoff=st.floats(0.5, 400.0), dt=st.sampled_from([1e-3, 5e-4, 2e-3]))
def test_the_filter_step_response_and_delay_follow_their_formulas(cutoff: float, dt: float) -> None:
    if cutoff >= 0.5 / dt:
        return
    wrist = WristFilter(1, dt, cutoff)
    a = math.exp(-2.0 * math.pi * cutoff * dt)
    out = [wrist.apply(k * dt, [np.zeros(6)])[0][0] for k in range(5)]
    assert out == [0.0] * 5
    response = [wrist.apply((5 + m) * dt, [np.ones(6)])[0] for m in range(200)]
    for m, y in enumerate(response):
        assert np.allclose(y, 1.0 - a ** (m + 1), rtol=0, atol=1e-12)
    # a ramp lags by the delay exactly, once the start has died out
    ramp = WristFilter(1, dt, cutoff)
    rate = 3.0
    steps = int(60 / (1.0 - a)) + 10
    for k in range(steps):
        y = ramp.apply(k * dt, [np.full(6, rate * k * dt)])[0]
    lag = (rate * (steps - 1) * dt - y[0]) / rate
    assert lag == pytest.approx(filter_delay(cutoff, dt), rel=1e-9, abs=1e-12)
    # ... which is the continuous filter's group delay 1/(2π f_c) less half a period
    x = 2.0 * math.pi * cutoff * dt
    assert abs(filter_delay(cutoff, dt) - (1.0 / (2.0 * math.pi * cutoff) - dt / 2)) <= (
        dt * x / 12.0 * 1.0001 + 1e-15
    )


@settings(max_examples=10, deadline=None)
@given(cutoff=st.floats(2.0, 100.0), seed=st.integers(0, 1000))
def test_the_filter_leaves_the_noise_its_formula_says(cutoff: float, seed: int) -> None:
    dt, sigma, steps = 1e-3, 1.0, 20000
    wrist = WristFilter(1, dt, cutoff)
    noise = np.random.default_rng(seed).normal(0.0, sigma, (steps, 6))
    out = np.array([wrist.apply(k * dt, [noise[k]])[0] for k in range(steps)])[2000:]
    expected = sigma * math.sqrt(wrist.alpha / (2.0 - wrist.alpha))
    # correlated samples: the effective count is about n (1 − a) / (1 + a)
    a = 1.0 - wrist.alpha
    effective = out.size * (1.0 - a) / (1.0 + a)
    assert abs(out.std() / expected - 1.0) < 6.0 / math.sqrt(2.0 * effective)


@settings(max_examples=20, deadline=None)
@given(
    bias=st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
    window=st.floats(0.05, 0.5),
    sigma=st.floats(0.01, 1.0),
    seed=st.integers(0, 1000),
)
def test_the_bias_estimate_removes_a_constant_bias_to_within_noise_over_root_n(
    bias: list[float], window: float, sigma: float, seed: int
) -> None:
    dt, close = 1e-3, 2.0
    rotation = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # the Panda's, pointing down
    at_rest = np.stack([gripper_reading(0.1, rotation)] * 2)
    wrist = WristFilter(2, dt, None, close, window, at_rest)
    rng = np.random.default_rng(seed)
    offset = np.array(bias)
    steps = round(2.5 / dt)
    out = None
    for k in range(steps):
        reading = at_rest + offset + rng.normal(0.0, sigma, (2, 6))
        out = np.stack(wrist.apply(k * dt, list(reading)))
        if k * dt < close - window - 1e-9:
            assert not wrist.estimated
    assert wrist.estimated and out is not None
    n = wrist.samples
    assert abs(n - window / dt) <= 1.5
    assert np.all(np.abs(wrist.bias - offset) < 5.0 * sigma / math.sqrt(n))
    # the gripper's own weight stays in the reading
    assert np.all(np.abs(out - at_rest).mean() < 5.0 * sigma)


def test_the_gripper_reading_holds_its_weight_up() -> None:
    reading = gripper_reading(0.1, np.eye(3))
    assert np.allclose(reading, [0.0, 0.0, 0.981, 0.0, 0.0, 0.0])


# --- runs ------------------------------------------------------------------------------


def _columns(text: str) -> dict[str, np.ndarray]:
    return run_carry_setup(build_setup(parse_scenario(text))).columns


def test_neutral_stages_reproduce_the_ideal_log_bit_for_bit() -> None:
    """Every stage on but doing nothing (a saturation and a rate limit never reached, no
    noise, latency 1): the log's shared columns are the ideal plant's to the bit."""
    ideal = _columns(SHORT)
    neutral = _columns(
        _with_sensor(SHORT, "saturation_force = 1e6\nsaturation_moment = 1e6\nseed = 3")
        + "\n[actuators]\ntorque_rate_limit = 1e6\n"
    )
    assert set(ideal) < set(neutral)
    for name, values in ideal.items():
        if name.startswith(("t", "q", "F", "tau", "true_", "obj", "V", "energy")):
            assert np.array_equal(values, neutral[name], equal_nan=True), name
    for k in (1, 2):
        for j in range(6):
            assert np.array_equal(neutral[f"reading{k}_{j}"], neutral[f"true_reading{k}_{j}"])


NOISY = _with_sensor(
    SHORT,
    "noise_force = 0.3\nnoise_moment = 0.02\nbias = [0.5, 0.5, 0.5, 0.01, 0.0, 0.0]\n"
    "drift_force = 0.05\nlatency = 2\nsaturation_force = 40.0\nseed = 11\n"
    "filter_cutoff = 80.0\nbias_estimate_time = 0.4",
)


@pytest.fixture(scope="module")
def noisy(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    setup = build_setup(parse_scenario(NOISY))
    run = run_carry_setup(setup)
    out = tmp_path_factory.mktemp("noisy") / "run"
    save_carry(run, out, video=False)
    return run, out


def test_a_noisy_run_logs_what_the_sensors_added(noisy: tuple[object, Path]) -> None:
    """measured = clip(ideal one physics step earlier + the logged error): the columns
    alone give the measured reading (latency 2, physics_dt = control_dt)."""
    run, _ = noisy
    cols = run.columns  # type: ignore[attr-defined]
    for k in (1, 2):
        ideal = np.column_stack([cols[f"true_reading{k}_{j}"] for j in range(6)])
        error = np.column_stack([cols[f"true_sensor_error{k}_{j}"] for j in range(6)])
        measured = np.column_stack([cols[f"reading{k}_{j}"] for j in range(6)])
        delayed = np.vstack((ideal[:1], ideal[:-1]))
        bound = np.r_[np.full(3, 40.0), np.full(3, np.inf)]
        assert np.array_equal(measured, np.clip(delayed + error, -bound, bound))
        assert 0.2 < np.std(error[:, 2] - np.mean(error[:, 2])) < 0.5
    summary = run.summary  # type: ignore[attr-defined]
    estimate = np.array(summary["sensor"]["bias_estimate"])
    assert np.all(np.abs(estimate[:, :3] - 0.5) < 0.1)  # 0.3 N / √400 and the drift


def test_the_replay_reproduces_both_laws_and_the_plant(noisy: tuple[object, Path]) -> None:
    """From the logged measured readings and joint states, a fresh controller commands
    the logged torques of both arms; and the logged applied torques, replayed in plain
    MuJoCo from scene.xml, give the logged states and ideal readings."""
    run, out = noisy
    cols = run.columns  # type: ignore[attr-defined]
    controller = run.setup.controller()  # type: ignore[attr-defined]
    rows = len(cols["t"])
    for row in range(rows):
        states = [
            (np.array([cols[f"q{k}_{i}"][row] for i in range(7)]),
             np.array([cols[f"qd{k}_{i}"][row] for i in range(7)]))
            for k in (1, 2)
        ]  # fmt: skip
        readings = [np.array([cols[f"reading{k}_{j}"][row] for j in range(6)]) for k in (1, 2)]
        command = controller.step(float(cols["t"][row]), states, readings)
        for k in (1, 2):
            logged = np.array([cols[f"tau{k}_{i}"][row] for i in range(7)])
            assert np.allclose(command.torques[k - 1], logged, rtol=0, atol=1e-9), (row, k)
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    mujoco.mj_forward(model, data)
    welds = np.array([model.equality(f"arm{k}/grasp").id for k in range(2)])
    fixture = model.equality("fixture").id
    adr = [model.sensor(f"arm{k}/{kind}").adr[0] + np.arange(3)
           for k in range(2) for kind in ("force", "torque")]  # fmt: skip
    sensed = np.concatenate(adr)  # arm 1's force, torque, then arm 2's
    ideal = np.column_stack([cols[f"true_reading{k}_{j}"] for k in (1, 2) for j in range(6)])
    ctrl = np.column_stack([cols[f"tau{k}_{i}"] for k in (1, 2) for i in range(7)])
    closed = cols["grasp_closed"] > 0.5
    worst = float(np.abs(data.sensordata[sensed] - ideal[0]).max())
    for row in range(rows - 1):
        data.ctrl[:] = ctrl[row]
        data.eq_active[welds], data.eq_active[fixture] = closed[row], not closed[row]
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.abs(data.sensordata[sensed] - ideal[row + 1]).max()))
    assert worst < 1e-6


# --- bad keys, each refused in one line naming it ----------------------------------------


BAD_SENSOR_KEYS = [
    ("noise_force = -0.1", "sensor.noise_force"),
    ("noise_moment = 1e7", "sensor.noise_moment"),
    ("bias = [0, 0, 0, 0, 0]", "sensor.bias"),
    ("bias = [0, 0, nan, 0, 0, 0]", "sensor.bias[2]"),
    ("drift_force = -1.0", "sensor.drift_force"),
    ("drift_moment = inf", "sensor.drift_moment"),
    ("latency = 0", "sensor.latency"),
    ("latency = 1.5", "sensor.latency"),
    ("latency = 1001", "sensor.latency"),
    ("saturation_force = 0.0", "sensor.saturation_force"),
    ("saturation_moment = -2.0", "sensor.saturation_moment"),
    ("seed = -1", "sensor.seed"),
    ("filter_cutoff = 0.0", "sensor.filter_cutoff"),
    ("filter_cutoff = 500.0", "sensor.filter_cutoff"),
    ("bias_estimate_time = -0.1", "sensor.bias_estimate_time"),
    ("bias_estimate_time = 0.6", "sensor.bias_estimate_time"),
    ("bias_estimate_time = 1e-5", "sensor.bias_estimate_time"),
]
"""Each bad ``[sensor]`` value and the key its one line names."""


@pytest.mark.parametrize(("line", "key"), BAD_SENSOR_KEYS, ids=[v for v, _ in BAD_SENSOR_KEYS])
def test_a_bad_sensor_key_is_refused_in_one_line(line: str, key: str, tmp_path: Path) -> None:
    refused(_with_sensor(BEAM, line), key, tmp_path)


# --- the delay against limit (b)'s margin ---------------------------------------------


def test_the_sensor_delay_is_held_to_the_delay_margin() -> None:
    """kf = 2 without the follower damping: the 1-D margin is a few ms; a latency of 8
    physics steps passes it (a failure of the run), a latency of 1 does not."""
    text = SHORT.replace("kf = 0.5", "kf = 2.0") + "\n[feedforward]\nenabled = false\n"
    from tandem.sim.mujoco.sensors import delay_margin_z, sensor_summary

    setup = build_setup(parse_scenario(text))
    margin = delay_margin_z(setup)
    assert 1e-3 < margin < 8e-3
    assert sensor_summary(setup, None)["within_delay_margin"]
    late = build_setup(parse_scenario(_with_sensor(text, "latency = 8")))
    table = sensor_summary(late, None)
    assert table["sensor_delay"] == 8e-3 and not table["within_delay_margin"]
    summary = run_carry_setup(late).summary
    assert not summary["passed"]
    assert any("delay margin" in failure for failure in summary["failures"])
    # with the follower damping (the feed-forward's) the margin is larger
    damped = build_setup(parse_scenario(text.replace("enabled = false", "enabled = true")))
    assert delay_margin_z(damped) > 2.0 * margin


# --- the joint-torque offset measured before the grasp ----------------------------------


@settings(max_examples=30, deadline=None)
@given(
    offsets=st.lists(st.floats(-5.0, 5.0), min_size=14, max_size=14),
    window=st.floats(0.01, 0.5),
    seed=st.integers(0, 999),
)
def test_the_torque_offset_is_the_mean_excess_over_the_models_gravity(
    offsets: list[float], window: float, seed: int
) -> None:
    from tandem.control.torque_offset import RAMP_TIME, TorqueOffset

    dt, close = 1e-3, 2.0
    true = [np.array(offsets[:7]), np.array(offsets[7:])]
    rng = np.random.default_rng(seed)
    estimate = TorqueOffset(2, close, window)

    def gravity(k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.sin(q) * (k + 1.0)

    for step in range(round(2.5 / dt)):
        t = step * dt
        states = [(rng.normal(size=7), np.zeros(7)) for _ in range(2)]
        laws = [gravity(k, q, qd) + true[k] for k, (q, qd) in enumerate(states)]
        out = estimate.apply(t, states, [tau.copy() for tau in laws], gravity)
        if t < close:
            assert all(np.array_equal(o, tau) for o, tau in zip(out, laws, strict=True))
        else:  # ramped in from the grasp
            assert estimate.offsets is not None
            share = min(1.0, (t - close) / RAMP_TIME)
            for k in range(2):
                assert np.allclose(out[k] - laws[k], share * true[k], rtol=0, atol=1e-12)
    assert abs(estimate.samples - window / dt) <= 1.5


def test_a_carry_adds_the_torque_offset_it_measured(tmp_path: Path) -> None:
    """With a 10 % link-mass error: the offset in the summary is the mean of the logged
    τ − G(q) over the window (G of the controller's model, recomputed), the C path is
    off, and from the grasp on the commands are those without it plus the offset, ramped
    in (at the grasp's second step, where both runs are still in the same state: a
    hundredth of it)."""
    from tandem.control.carry_step import loop_entry
    from tandem.control.torque_offset import RAMP_TIME

    text = SHORT + "\n[model_error]\nlink_mass = 0.1\n[calibration]\ntorque_offset_time = 0.3\n"
    setup = build_setup(parse_scenario(text))
    assert loop_entry(setup.controller()) is None
    run = run_carry_setup(setup)
    cols, summary = run.columns, run.summary
    window = (cols["t"] >= 2.0 - 0.3 - 1e-9) & (cols["t"] < 2.0 - 1e-9)
    table = summary["calibration"]
    assert table["torque_offset_samples"] == int(window.sum()) == 300
    for k, arm in enumerate(setup.controller_arms):
        rows = np.flatnonzero(window)
        q = np.column_stack([cols[f"q{k + 1}_{i}"] for i in range(7)])
        qd = np.column_stack([cols[f"qd{k + 1}_{i}"] for i in range(7)])
        tau = np.column_stack([cols[f"tau{k + 1}_{i}"] for i in range(7)])
        excess = [tau[r] - arm.control_terms(q[r], qd[r]).gravity for r in rows]
        assert np.allclose(table["torque_offsets"][k], np.mean(excess, axis=0), atol=1e-8)
    assert np.abs(np.array(table["torque_offsets"])).max() > 0.1  # the model's error
    plain = run_carry_setup(build_setup(parse_scenario(text.replace("= 0.3\n", "= 0.0\n"))))
    assert plain.summary["calibration"]["torque_offsets"] is None
    at = int(np.flatnonzero(cols["t"] >= 2.0 - 1e-9)[0]) + 1  # the grasp's second step
    for k in (1, 2):
        for i in range(7):
            same = cols[f"q{k}_{i}"][: at + 1], plain.columns[f"q{k}_{i}"][: at + 1]
            assert np.array_equal(*same)
        added = [cols[f"tau{k}_{i}"][at] - plain.columns[f"tau{k}_{i}"][at] for i in range(7)]
        share = 1e-3 / RAMP_TIME
        assert np.allclose(added, share * np.array(table["torque_offsets"][k - 1]), atol=1e-12)


def test_a_torque_offset_window_into_the_approach_is_refused(tmp_path: Path) -> None:
    refused(
        BEAM + "\n[calibration]\ntorque_offset_time = 0.6\n",
        "calibration.torque_offset_time",
        tmp_path,
    )


def test_a_negative_torque_offset_window_is_refused(tmp_path: Path) -> None:
    refused(
        BEAM + "\n[calibration]\ntorque_offset_time = -1.0\n",
        "calibration.torque_offset_time",
        tmp_path,
    )


def test_the_shipped_imperfect_carry_meets_its_two_goals() -> None:
    """scenarios/imperfect_beam_carry.toml (README, *The beam carry on an imperfect
    cell*): the object within 5 mm of its target at the end and the follower's force
    error in motion at most 2 N, with a 10 % link-mass error, joint friction, noisy and
    biased sensors; the bias and the torque offset estimated, the delay within τ*."""
    path = ROOT / "scenarios" / "imperfect_beam_carry.toml"
    text = path.read_text().replace("video = true", "video = false")
    summary = run_carry_setup(build_setup(parse_scenario(text))).summary
    assert not summary["incomplete"]
    assert summary["final_object_error"] < 5e-3
    assert summary["max_follower_force_error"] <= 2.0
    assert abs(summary["mass_estimate"] - 2.0) < 0.01
    assert summary["sensor"]["within_delay_margin"]
    estimate = np.array(summary["sensor"]["bias_estimate"])
    assert np.all(np.abs(estimate[:, :3] - 0.5) < 0.05)  # 0.3 N / √400 and more
