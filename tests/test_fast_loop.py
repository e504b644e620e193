"""The MuJoCo loop's C path (``tandem.sim.mujoco.fastloop``) against the reference loop.

The reference is the loop in Python, one ``loop._reference_step`` per control step
(``TANDEM_REFERENCE_LOOP=1``). On random short carries (the object's mass, the grasps,
the path, Pandas and a UR5, two and three arms, control periods of one to three physics
steps; friction carries under both splits) the C path must log the same rows (every
CarryLog array to 1e-12, the phases, the frames, the progress calls; a friction split's
grips, solved steps and margins), and stop for the same reason at the same step when a bound
is crossed, the wall-clock budget runs out or MuJoCo finds the state unstable; a plant
or controller stage that the C path does not implement, or a MuJoCo library without a
symbol it needs, runs the reference instead.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from tandem.control.carry_step import loop_entry
from tandem.errors import ScenarioError
from tandem.sim import parse_scenario
from tandem.sim.mujoco import fastloop, loop
from tandem.sim.mujoco.loop import CarryLog, run_loop
from tandem.sim.mujoco.plant import Plant
from tandem.sim.mujoco.setup import CarrySetup, build_setup

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {
    name: (ROOT / "scenarios" / f"{name}.toml").read_text()
    for name in ("beam_carry", "asymmetric_carry", "three_arm_plate")
}
TIMINGS = {"controller_time", "controller_us", "wall_time"}  # the clock's, not the run's

pytestmark = pytest.mark.skipif(
    fastloop.unavailable() is not None, reason=f"no C path: {fastloop.unavailable()}"
)


def _set(text: str, key: str, value: str) -> str:
    """The scenario text with the first ``key = …`` line's value replaced."""
    new, count = re.subn(rf"(?m)^{key} = [^#\n]*", f"{key} = {value}", text, count=1)
    assert count == 1, key
    return new


def _short(
    name: str,
    mass: float,
    grasp_scale: float,
    lift: float,
    side: float,
    grid: tuple[float, float],
    ur5: bool = False,
) -> str:
    """A shipped carry made short: 0.3 s approach, 0.2 s hold, a 0.4 s path, 1.1 s run."""
    text = SHIPPED[name].replace("video = true", "video = false")
    control_dt, physics_dt = grid
    for key, value in (
        ("duration", "1.1"), ("control_dt", repr(control_dt)), ("physics_dt", repr(physics_dt)),
        ("mass", repr(mass)), ("approach_time", "0.3"), ("close_time", "0.35"),
        ("identify_time", "0.2"), ("durations", "[0.2, 0.2]"),
        ("displacements", f"[[0.0, 0.0, {lift!r}], [0.0, {side!r}, {lift!r}]]"),
    ):  # fmt: skip
        text = _set(text, key, value)

    def scaled(match: re.Match[str]) -> str:
        values = [grasp_scale * float(v) for v in match.group(1).split(",")]
        return "grasp = [" + ", ".join(repr(v) for v in values) + "]"

    text = re.sub(r"grasp = \[([^\]]*)\]", scaled, text)
    if ur5:  # the follower of a beam carry is a UR5
        text = text.replace('model = "panda"\nbase = [1.2', 'model = "ur5"\nbase = [1.2')
    return text


def _run(
    setup: CarrySetup,
    reference: bool,
    load: float | None = None,
    kept: list[Any] | None = None,
    **options: Any,
) -> tuple[CarryLog, list[float]]:
    """One loop of the setup, by the reference or the C path; its log and progress calls
    (and, last, the controller's load estimate after the run). ``load``: the controller
    assumes this mass [kg] (at the leader's grasp) instead of identifying it; ``kept``
    gets the controller."""
    s = setup.scenario
    calls: list[float] = []
    monkey = pytest.MonkeyPatch()
    monkey.setenv("TANDEM_REFERENCE_LOOP", "1" if reference else "0")
    controller = setup.controller()
    if kept is not None:
        kept.append(controller)
    if load is not None:
        controller.assume_load(load, np.zeros(3))
    try:
        log = run_loop(
            Plant(setup.scene), controller, duration=s.duration,
            control_dt=s.control_dt, substeps=setup.substeps,
            weight_scale=s.object.mass * 9.81, progress=calls.append, **options,
        )  # fmt: skip
    finally:
        monkey.undo()
    calls += [controller.mass_estimate, *controller.com_estimate.tolist()]
    return log, calls


def _assert_same(a: CarryLog, b: CarryLog) -> None:
    """Every field of two logs the same (arrays to 1e-12 [their units], NaN where NaN)."""
    for f in dataclasses.fields(CarryLog):
        if f.name in TIMINGS:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, list) and x and isinstance(x[0], np.ndarray):
            assert len(x) == len(y), f.name
            for u, v in zip(x, y, strict=True):
                np.testing.assert_allclose(v, u, rtol=0, atol=1e-12, err_msg=f.name)
        elif isinstance(x, np.ndarray):
            np.testing.assert_allclose(y, x, rtol=0, atol=1e-12, err_msg=f.name)
        else:
            assert x == y, f.name
    assert np.isfinite(b.controller_us).all() and (b.controller_us > 0).all()


@st.composite
def carries(draw: st.DrawFn) -> str:
    name = draw(st.sampled_from(sorted(SHIPPED)))
    grid = draw(st.sampled_from([(0.001, 0.001), (0.002, 0.001), (0.001, 0.0005), (0.003, 0.001)]))
    return _short(
        name,
        mass=draw(st.floats(1.0, 6.0)),
        grasp_scale=draw(st.floats(0.7, 1.0)),
        lift=draw(st.floats(0.0, 0.08)),
        side=draw(st.floats(-0.08, 0.08)),
        grid=grid,
        ur5=name == "beam_carry" and draw(st.booleans()),
    )


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=carries())
def test_the_c_path_logs_what_the_reference_logs(text: str) -> None:
    try:
        setup = build_setup(parse_scenario(text))  # type: ignore[arg-type]
    except ScenarioError:  # a carry the setup refuses (its own checks, tested elsewhere)
        reject()
    reference, reference_calls = _run(setup, True, frame_every=7)
    fast, fast_calls = _run(setup, False, frame_every=7)
    _assert_same(reference, fast)
    assert fast_calls == reference_calls
    assert set(reference.phase) >= {"approach", "identify"}


FRICTION = (ROOT / "scenarios" / "friction_beam_carry.toml").read_text()


@st.composite
def friction_carries(draw: st.DrawFn) -> str:
    """Short friction carries: the shipped cell's lift and side move shortened, its mass,
    μ, grip and split drawn, control periods of one or two physics steps."""
    text = FRICTION.replace("video = true", "video = false")
    control_dt = draw(st.sampled_from([0.001, 0.002]))
    lift, side = draw(st.floats(0.0, 0.08)), draw(st.floats(-0.08, 0.08))
    for key, value in (
        ("duration", "1.3"), ("control_dt", repr(control_dt)), ("approach_time", "0.2"),
        ("close_time", "0.3"), ("identify_time", "0.3"), ("durations", "[0.3, 0.3]"),
        ("displacements", f"[[0.0, 0.0, {lift!r}], [0.0, {side!r}, {lift!r}]]"),
        ("mass", repr(draw(st.floats(0.5, 3.0)))), ("friction", repr(draw(st.floats(0.3, 1.0)))),
        ("grip", repr(draw(st.floats(15.0, 40.0)))),
        ("distribution", '"' + draw(st.sampled_from(["constrained", "paper"])) + '"'),
    ):  # fmt: skip
        text = _set(text, key, value)
    return text.replace("approach_time = 0.2", "approach_time = 0.2\napproach_height = 0.02")


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=friction_carries())
def test_friction_carries_log_on_the_c_path_what_the_reference_logs(text: str) -> None:
    """Friction grasps on the C path (the grip motors held at their command, the pads'
    rows, the constrained split's carry step in C): the same log as the reference, the
    pads' contact wrench, slip and normal force included, the same grips, solved steps
    and planned margins; and the C path ran the steps (those whose last active set did
    not hold go back to the reference, which solves their QP; after a QP without a
    solution the active set is not renewed, so a cell the split cannot hold runs its
    carry there)."""
    try:
        setup = build_setup(parse_scenario(text))  # type: ignore[arg-type]
    except ScenarioError:
        reject()
    ran: list[int] = []
    original = fastloop.FastLoop._block

    def counted(self: fastloop.FastLoop, first: int, stop: int) -> Any:
        result = original(self, first, stop)
        ran.append(result[0] - first)
        return result

    controllers: list[Any] = []
    monkey = pytest.MonkeyPatch()
    monkey.setattr(fastloop.FastLoop, "_block", counted)
    try:
        reference, reference_calls = _run(setup, True, kept=controllers, frame_every=7)
        assert not ran
        fast, fast_calls = _run(setup, False, kept=controllers, frame_every=7)
    finally:
        monkey.undo()
    _assert_same(reference, fast)
    assert fast_calls == reference_calls
    assert fast.true_pads.shape == (fast.steps, 2, 8) and np.isfinite(fast.true_pads).all()
    first, second = (c.split for c in controllers)
    assert len(first.grips) == len(second.grips) == fast.steps
    assert all(np.array_equal(a, b) for a, b in zip(first.grips, second.grips, strict=True))
    assert first.solved == second.solved
    np.testing.assert_allclose(second.margins, first.margins, rtol=0, atol=1e-12)
    carrying = np.array(fast.phase) == "carry"
    if first.constrained:  # a QP without a solution keeps the paper's split, in Python
        if np.asarray(first.solved)[carrying].all():
            assert sum(ran) >= 0.9 * fast.steps
    else:
        assert sum(ran) >= 0.9 * fast.steps and not any(first.solved)


@pytest.fixture(scope="module")
def beam() -> CarrySetup:
    text = _short("beam_carry", 2.0, 1.0, 0.05, 0.05, (0.001, 0.001))
    return build_setup(parse_scenario(text))  # type: ignore[arg-type]


def test_the_c_path_runs_and_the_switch_turns_it_off(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The C path is taken for the ideal plant (and gives the whole carry), not with
    TANDEM_REFERENCE_LOOP=1."""
    blocks: list[tuple[int, int]] = []
    original = fastloop.FastLoop._block

    def counted(self: fastloop.FastLoop, first: int, stop: int) -> Any:
        blocks.append((first, stop))
        return original(self, first, stop)

    monkeypatch.setattr(fastloop.FastLoop, "_block", counted)
    fast, _ = _run(beam, False)
    assert sum(stop - first for first, stop in blocks) >= fast.steps - 3
    blocks.clear()
    reference, _ = _run(beam, True)
    assert not blocks
    _assert_same(reference, fast)


def test_steps_the_fused_step_declines_run_the_controllers_own_path(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A load that counts as zero (m̂ = 0) is the NumPy path's case: the C path hands each
    carry step back to the reference step, and the log is the reference's."""
    blocks: list[tuple[int, int]] = []
    original = fastloop.FastLoop._block

    def counted(self: fastloop.FastLoop, first: int, stop: int) -> Any:
        result = original(self, first, stop)
        blocks.append((first, result[1]))
        return result

    monkeypatch.setattr(fastloop.FastLoop, "_block", counted)
    fast, _ = _run(beam, False, load=0.0)
    declined = [first for first, event in blocks if event == 1]
    assert len(declined) > 100  # the carry's steps, one block each
    reference, _ = _run(beam, True, load=0.0)
    _assert_same(reference, fast)


def test_a_crossed_bound_stops_both_at_the_same_step(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A wrist-force limit below the load's weight: both stop when the grasp takes it."""
    monkeypatch.setattr(loop, "MAX_WRENCH_FACTOR", 0.05)
    reference, _ = _run(beam, True)
    fast, _ = _run(beam, False)
    assert reference.incomplete and "wrist force" in str(reference.stop_reason)
    _assert_same(reference, fast)


def test_a_spent_wall_budget_stops_both_at_once(beam: CarrySetup) -> None:
    reference, _ = _run(beam, True, wall_budget=0.0)
    fast, _ = _run(beam, False, wall_budget=0.0)
    assert reference.steps == fast.steps == 1
    assert "wall-clock budget" in str(fast.stop_reason)
    _assert_same(reference, fast)


def test_a_budget_that_runs_out_mid_run_stops_the_c_path_there(beam: CarrySetup) -> None:
    s = beam.scenario
    log, _ = _run(beam, False, wall_budget=0.02)
    assert log.incomplete and "wall-clock budget of 0.02 s" in str(log.stop_reason)
    assert 1 <= log.steps < round(s.duration / s.control_dt) + 1
    assert math.isclose(log.t[-1], (log.steps - 1) * s.control_dt)


def test_an_unstable_state_stops_both_after_the_same_step(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A huge object velocity (not a bounded quantity): MuJoCo resets the state in the
    first physics step and counts a warning; both paths stop there, saying so."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs
    original = Plant.__init__

    def kicked(self: Plant, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        dof = self.scene.dof_object
        self.data.qvel[dof : dof + 3] = 1e12

    monkeypatch.setattr(Plant, "__init__", kicked)
    reference, _ = _run(beam, True)
    fast, _ = _run(beam, False)
    assert reference.steps == 1 and "MuJoCo met a non-finite" in str(reference.stop_reason)
    _assert_same(reference, fast)


def test_a_non_ideal_plant_runs_the_reference(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    called: list[int] = []
    monkeypatch.setattr(Plant, "fast_path_supported", lambda self: False)
    monkeypatch.setattr(fastloop.FastLoop, "_block", lambda *a: called.append(1))
    log, _ = _run(beam, False)
    assert not called and not log.incomplete


def test_a_plant_stage_overridden_runs_the_reference(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    class Noisy(Plant):
        def sensor_reading(self, k: int) -> Any:
            return super().sensor_reading(k) + 0.01

    made = fastloop.FastLoop.of
    seen: list[object] = []
    monkeypatch.setattr(fastloop.FastLoop, "of", lambda run: seen.append(made(run)))
    s = beam.scenario
    run_loop(
        Noisy(beam.scene), beam.controller(), duration=0.01, control_dt=s.control_dt,
        substeps=beam.substeps, weight_scale=s.object.mass * 9.81,
    )  # fmt: skip
    assert seen == [None]


def test_a_library_without_a_symbol_runs_the_reference(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fastloop, "_opened", "libmujoco.so has no mj_step")
    assert fastloop.unavailable() == "libmujoco.so has no mj_step"
    reference, _ = _run(beam, True)
    fallback, _ = _run(beam, False)
    _assert_same(reference, fallback)


def test_a_missing_library_is_named(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from tandem._native import kernel

    opener = kernel("loop_open")
    assert opener is not None
    answer = opener(str(tmp_path / "libmujoco.so.0"))
    assert isinstance(answer, str) and "libmujoco.so.0" in answer


# --- the fused step's outputs: reused only when nobody holds them -----------------------


@settings(max_examples=25, deadline=None)
@given(
    plan=st.lists(
        st.tuples(st.sampled_from(["carry", "approach", "identify"]), st.booleans(),
                  st.floats(0.5, 2.0)),
        min_size=1, max_size=12,
    )
)  # fmt: skip
def test_a_command_kept_by_the_caller_never_changes(
    beam: CarrySetup, plan: list[tuple[str, bool, float]]
) -> None:
    """Commands (and views of their arrays) that a caller keeps stay as they were while
    the fused step runs on with other inputs; the ones it drops may be written again."""
    controller = beam.controller()
    entry = loop_entry(controller)
    assert entry is not None
    fused = entry[0]
    fused.set_load(beam.scenario.object.mass, np.zeros(3))
    plant = Plant(beam.scene)
    states = [plant.joint_state(k) for k in range(2)]
    readings = [plant.sensor_reading(k) for k in range(2)]
    kept: list[tuple[Any, list[np.ndarray]]] = []
    for phase, keep, scale in plan:
        command = fused.command(
            0.7 if phase != "carry" else 4.0, phase, None, 0.3, states,
            [scale * r for r in readings],
        )  # fmt: skip
        assert command is not None
        arrays = [*command.torques, command.wrenches, command.desired_wrenches,
                  command.held, command.offsets, command.shares, command.load_wrench]  # fmt: skip
        if keep:
            kept.append((command, [a.copy() for a in arrays]))
        elif phase == "carry":
            kept.append((command.torques[1][2:5], [command.torques[1][2:5].copy()]))
        for held, copies in kept:
            now = (
                [held] if isinstance(held, np.ndarray)
                else [*held.torques, held.wrenches, held.desired_wrenches, held.held,
                      held.offsets, held.shares, held.load_wrench]
            )  # fmt: skip
            for a, b in zip(now, copies, strict=True):
                np.testing.assert_array_equal(a, b)


class _InterruptedError(Exception):
    pass


def test_a_signal_stops_the_c_path_mid_block(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The C path lets signal handlers run between its steps (every 100): a handler's
    exception, raised 10 ms into the carry's long block, ends the run there, as it would
    end the reference loop, not at the block's end."""
    import signal

    def handler(signum: int, frame: object) -> None:
        raise _InterruptedError

    tables: list[np.ndarray] = []
    original = fastloop.FastLoop._block

    def timed(self: fastloop.FastLoop, first: int, stop: int) -> Any:
        if first * self.state.control_dt > self.carry_time:  # the carry's one block
            tables.append(self.state.table.data)
            signal.setitimer(signal.ITIMER_REAL, 0.01)
        return original(self, first, stop)

    monkeypatch.setattr(fastloop.FastLoop, "_block", timed)
    monkeypatch.setenv("TANDEM_REFERENCE_LOOP", "0")
    s = beam.scenario
    previous = signal.signal(signal.SIGALRM, handler)
    try:
        with pytest.raises(_InterruptedError):
            run_loop(
                Plant(beam.scene), beam.controller(), duration=5.0, control_dt=s.control_dt,
                substeps=beam.substeps, weight_scale=s.object.mass * 9.81,
            )  # fmt: skip
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    (table,) = tables
    written = int(np.isfinite(table[:, 0]).sum())
    assert written < len(table) - 1000  # stopped well before the block's 4,450 steps ran


def test_a_mujoco_error_is_raised_as_the_bindings_raise_it(
    beam: CarrySetup, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """An error inside ``mj_step`` (here: an integrator MuJoCo does not know) leaves the
    C path as ``mujoco.FatalError`` with MuJoCo's message, as it leaves the reference."""
    import mujoco

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs

    original = Plant.__init__

    def broken(self: Plant, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        self.model.opt.integrator = 99

    monkeypatch.setattr(Plant, "__init__", broken)
    integrator = int(beam.scene.model.opt.integrator)
    messages = []
    try:
        for reference in (True, False):
            with pytest.raises(mujoco.FatalError) as raised:
                _run(beam, reference)
            messages.append(str(raised.value))
    finally:
        beam.scene.model.opt.integrator = integrator  # the module's scene, as it was
    assert messages[0] == messages[1] == "mj_step: invalid integrator"
    monkeypatch.undo()
    log, _ = _run(beam, False)  # and the next run goes on as before
    assert not log.incomplete


def test_a_library_without_mj_step_is_named_and_changes_nothing(beam: CarrySetup) -> None:
    """``loop_open`` on a library that is not MuJoCo's (the C maths library) names the
    missing symbol and keeps the MuJoCo it found before: the next run's C path works."""
    import ctypes.util

    from tandem._native import kernel

    name = ctypes.util.find_library("m")
    if name is None:
        pytest.skip("no C maths library to open")
    opener = kernel("loop_open")
    assert opener is not None
    assert opener(name) == f"{name} has no mj_step"
    reference, _ = _run(beam, True)
    fast, _ = _run(beam, False)
    _assert_same(reference, fast)


@pytest.mark.parametrize("stage", ["wrist_filter", "torque_offset"])
def test_a_controller_stage_around_the_fused_step_turns_the_c_path_off(
    beam: CarrySetup, stage: str
) -> None:
    """The wrist filter and the torque offset act in ``CarryController.step`` around the
    fused step, which the C path calls alone (friction grasps' split is the C path's:
    :func:`test_friction_carries_log_on_the_c_path_what_the_reference_logs`)."""
    controller = beam.controller()
    assert loop_entry(controller) is not None
    setattr(controller, stage, object())
    assert loop_entry(controller) is None
