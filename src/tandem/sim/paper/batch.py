"""Batched runs of the reduced model (``model = "point"``), vectorised over the batch.

A sweep runs the same point-model loop thousands of times with different numbers; paying
scipy's per-run overhead (a Python right-hand side called at every step of every run)
each time is what makes that slow. With a constant operational-space mass (the only
mass a ``point`` scenario has) the closed loop of eqs 7, 8 is *affine* in the state

    ẏ = A y + c,    y = [x1, ẋ1, x2, ẋ2],

in the continuous loop, and with the commands u held over a period (the discrete loop,
zero-order hold) ``ẏ = A_p y + B_u u + c_p``. Its exact one-period map is the matrix
exponential (the exponential integrator, a fixed-step method with no truncation error
for an affine ODE)::

    exp(dt · [[A, c], [0, 0]]) = [[Φ, γ], [0, 1]],    y_{k+1} = Φ y_k + γ.

So the whole batch is propagated with batched matrix products, a block of 64 periods at a
time (``y_{k+j} = Φ^j y_k + γ_j``). A, c, B_u, the sensor's F_c and the controllers'
commands are not written out here: they are read off the engine's own right-hand side
(``tandem.sim.paper.loop``: the controllers of ``tandem.control``, the bodies of
``tandem.sim.common.point``) by evaluating it at the unit states, and a check at a random state
confirms that it is affine. The trajectory then goes through the same V, predicted V̇
(``tandem.sim.common.energy``) and certificate (:func:`tandem.stability.certify`,
through :func:`tandem.sim.paper.run.run_summary`) as ``tandem simulate``; the summaries
agree to the reference integrator's tolerance (``tests/test_sweep_batch.py`` checks both
against scipy's ``solve_ivp``).

A delayed force reading (``sensor_delay`` = lag·dt) is stepped one period at a time:
the reading at sample k is F_c at sample k − lag (F_c(0) before the start), as in the
paper engine's discrete loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control import self_motion
from tandem.errors import InputError
from tandem.sim.common import energy as _energy
from tandem.sim.common.point import ConstantMass, PointArm
from tandem.sim.common.timing import sample_times
from tandem.sim.paper.log import Trajectory
from tandem.sim.paper.loop import (
    ClosedLoop,
    Disturbance,
    Solver,
    divergence_reason,
    divergence_threshold,
)
from tandem.sim.paper.run import run_summary
from tandem.sim.paper.setup import Setup

__all__ = ["BatchRun", "batchable", "run_batch"]

_BLOCK = 64  # periods per batched block product
_AFFINE_RTOL = 1e-9  # a right-hand side that misses its affine fit by more is not affine


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch: the trajectory and the summary ``tandem simulate`` writes."""

    trajectory: Trajectory
    summary: dict[str, Any]


def batchable(setup: object) -> str | None:
    """Why ``setup`` (of any engine) cannot run in a batch (``None`` when it can): the
    two-arm paper engine, the ``point`` model with constant masses, and a uniform grid."""
    if not isinstance(setup, Setup):
        return "only the two-arm paper engine's point model runs batched"
    scenario = setup.scenario
    if not scenario.is_point:
        return "only the paper engine's point model runs batched"
    bodies = (setup.leader, setup.follower)
    if not all(isinstance(b, PointArm) and isinstance(b.task_mass, ConstantMass) for b in bodies):
        return "only constant point masses run batched"
    steps = scenario.duration / scenario.control_dt
    if abs(steps - round(steps)) > 1e-9 * steps:
        return "duration is not a whole number of control periods"
    return None


@dataclass(frozen=True)
class _Affine:
    """One run's loop as affine maps of the state y (and the held commands u)."""

    dynamics: tuple[FloatArray, FloatArray]  # ẏ = A y + c (continuous) or A_p [y; u] + c_p
    force: tuple[FloatArray, FloatArray]  # F_c = S y + s0
    command: tuple[FloatArray, FloatArray, FloatArray]  # u = K y + R reading + k0


def _fit(
    fn: Callable[[FloatArray], FloatArray], size: int, probe: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(M, b)`` with ``fn(z) = M z + b``, read off ``fn`` at 0 and the unit vectors, and
    checked at ``probe``. Raises InputError when ``fn`` is not affine."""
    base = np.asarray(fn(np.zeros(size)), dtype=float)
    eye = np.eye(size)
    matrix = np.stack([np.asarray(fn(eye[i]), dtype=float) - base for i in range(size)], axis=-1)
    expected = matrix @ probe + base
    got = np.asarray(fn(probe), dtype=float)
    scale = np.abs(matrix).sum(axis=-1) * np.abs(probe).max() + np.abs(base) + 1e-300
    if not np.all(np.abs(got - expected) <= _AFFINE_RTOL * scale):
        raise InputError("the loop is not affine in its state: it cannot run batched")
    return matrix, base


def _affine(
    loop: ClosedLoop, size: int, dof: int, rng: np.random.Generator, *, discrete: bool
) -> _Affine:
    """The maps of one run: the continuous closed loop, or the plant with held commands.

    The sensor force and the commands (and, for the continuous loop, ẏ) are read off in
    one fit over ``[y; reading]``: one evaluation of the loop per unit vector for all of
    them (ẏ and F_c do not depend on the reading; their columns for it come out zero).
    """

    def outputs(z: FloatArray) -> FloatArray:
        y, reading = z[:size], z[size:]
        fb1, fb2 = loop.feedback(y)
        tau1, tau2 = loop.team.torques(fb1, fb2, reading)
        rate = () if discrete else (loop.derivative(y, None),)
        return np.concatenate([*rate, loop.sensor_force(fb1, fb2), tau1, tau2])

    def plant(z: FloatArray) -> FloatArray:
        y, u = z[:size], z[size:]
        return loop.derivative(y, (u[:dof], u[dof:]))

    probe = rng.normal(size=size + 2 * dof)
    maps, offsets = _fit(outputs, size + dof, probe[: size + dof])
    if discrete:
        dynamics = _fit(plant, size + 2 * dof, probe)
    else:
        dynamics = (maps[:size, :size], offsets[:size])
        maps, offsets = maps[size:], offsets[size:]
    force = (maps[:dof, :size], offsets[:dof])
    command = (maps[dof:, :size], maps[dof:, size:], offsets[dof:])
    return _Affine(dynamics=dynamics, force=force, command=command)


def _expm(matrices: FloatArray) -> FloatArray:
    """``exp(X)`` for a batch ``(B, n, n)``: scaling and squaring of an 18-term Taylor
    series, ``exp(X) = (T(X / 2^s))^(2^s)`` with ``‖X / 2^s‖₁ ≤ ½`` per matrix (the
    truncation error is below ½¹⁹/19! ≈ 2e-23 relative). scipy's ``expm`` costs some ms
    per small matrix in a batch; this is the same result (checked in the tests)."""
    norms = np.abs(matrices).sum(axis=-2).max(axis=-1)
    squarings = np.maximum(0, np.ceil(np.log2(np.maximum(norms, 1e-300) / 0.5))).astype(int)
    scaled = matrices / (2.0**squarings)[:, None, None]
    eye = np.broadcast_to(np.eye(matrices.shape[-1]), matrices.shape)
    result = eye + scaled
    term = scaled
    for k in range(2, 19):
        term = term @ scaled / k
        result = result + term
    for level in range(int(squarings.max(initial=0))):
        more = squarings > level
        result[more] = result[more] @ result[more]
    return result


def _exponential(blocks: FloatArray, dt: float) -> FloatArray:
    """``expm(dt · [[X, …], [0, 0]])`` for a batch of ``(B, s, s + r)`` right blocks."""
    b, s, width = blocks.shape
    full = np.zeros((b, width, width))
    full[:, :s, :] = blocks
    return _expm(full * dt)[:, :s, :]


def _propagate_affine(m: FloatArray, g: FloatArray, y0: FloatArray, steps: int) -> FloatArray:
    """``y_{k+1} = m y_k + g`` for ``steps`` periods over the batch: ``(B, steps + 1, s)``.

    Blocks of :data:`_BLOCK` periods are one batched product each, with the powers
    ``m^j`` and offsets ``γ_j = Σ_{i<j} m^i g`` computed once.
    """
    count, size = y0.shape
    width = max(1, min(_BLOCK, steps))
    powers = np.empty((count, width, size, size))
    offsets = np.empty((count, width, size))
    powers[:, 0], offsets[:, 0] = m, g
    for j in range(1, width):
        powers[:, j] = m @ powers[:, j - 1]
        offsets[:, j] = np.einsum("bst,bt->bs", m, offsets[:, j - 1]) + g
    out = np.empty((count, steps + 1, size))
    out[:, 0] = y0
    k = 0
    while k < steps:
        n = min(width, steps - k)
        stacked = powers[:, :n].reshape(count, n * size, size)  # one matmul per block
        out[:, k + 1 : k + 1 + n] = (stacked @ out[:, k, :, None]).reshape(count, n, size)
        out[:, k + 1 : k + 1 + n] += offsets[:, :n]
        k += n
    return out


def _propagate_delayed(
    maps: list[_Affine], phi: FloatArray, y0: FloatArray, steps: int, lag: int
) -> tuple[FloatArray, FloatArray]:
    """The discrete loop with a reading ``lag`` periods old: states and readings."""
    count, size = y0.shape
    gamma_u, gamma_c = phi[:, :, size:-1], phi[:, :, -1]
    gain_y = np.stack([a.command[0] for a in maps])
    gain_r = np.stack([a.command[1] for a in maps])
    k0 = np.stack([a.command[2] for a in maps])
    sense, s0 = np.stack([a.force[0] for a in maps]), np.stack([a.force[1] for a in maps])
    step_y = phi[:, :, :size] + gamma_u @ gain_y
    step_r = gamma_u @ gain_r
    step_c = np.einsum("bsu,bu->bs", gamma_u, k0) + gamma_c
    out = np.empty((count, steps + 1, size))
    forces = np.empty((count, steps + 1, s0.shape[1]))
    out[:, 0] = y0
    for k in range(steps + 1):
        forces[:, k] = np.einsum("bfs,bs->bf", sense, out[:, k]) + s0
        if k == steps:
            break
        reading = forces[:, max(k - lag, 0)]
        out[:, k + 1] = (
            np.einsum("bst,bt->bs", step_y, out[:, k])
            + np.einsum("bsf,bf->bs", step_r, reading)
            + step_c
        )
    readings = forces[:, np.maximum(np.arange(steps + 1) - lag, 0)]
    return out, readings


def _samples_kept(states: FloatArray, limit: float) -> tuple[int, bool]:
    """How many samples the recorder keeps, and whether the run diverged: it stops before
    the first sample with an entry beyond ``limit`` (or not finite)."""
    with np.errstate(invalid="ignore"):
        if np.abs(states).max(initial=0.0) <= limit:  # one reduction for a bounded run
            return states.shape[0], False
        beyond = ~(np.abs(states).max(axis=1) <= limit)
    return int(np.argmax(beyond)), True


def _trajectory(
    setup: Setup, maps: _Affine, states: FloatArray, readings: FloatArray | None, times: FloatArray
) -> Trajectory:
    """One run's :class:`Trajectory` from its sampled states, as the recorder logs it
    (one run at a time: its arrays stay in the cache)."""
    limit = divergence_threshold(setup.team, states[0], Solver().divergence_limit)
    end, diverged = _samples_kept(states, limit)
    reason = (
        divergence_reason(
            states[0], states[end], states.shape[1] // 2, limit, float(times[end - 1])
        )
        if diverged
        else None
    )
    y, t = states[:end], times[:end]
    dof = setup.team.dof
    x1, v1, x2, v2 = (y[:, i * dof : (i + 1) * dof] for i in range(4))
    s, s0 = maps.force
    fc = y @ s.T + s0
    reading = fc if readings is None else readings[:end]
    gain_y, gain_r, k0 = maps.command
    tau = y @ gain_y.T + reading @ gain_r.T + k0
    mass1 = setup.leader.task_mass.constant
    mass2 = setup.follower.task_mass.constant
    # no self-motions N q̇ in the log: a point arm has none (run_batch checks it)
    log = {
        "t": t, "x1": x1, "x2": x2, "v1": v1, "v2": v2, "q1": x1, "q2": x2, "qd1": v1,
        "qd2": v2, "tau1": tau[:, :dof], "tau2": tau[:, dof:], "fc": fc, "fc_measured": reading,
        "kinetic1": 0.5 * np.einsum("ti,ij,tj->t", v1, mass1, v1),
        "kinetic2": 0.5 * np.einsum("ti,ij,tj->t", v2, mass2, v2),
        "mass1": np.broadcast_to(mass1, (t.shape[0], dof, dof)),
        "mass2": np.broadcast_to(mass2, (t.shape[0], dof, dof)),
    }  # fmt: skip
    fields = {k: v for k, v in log.items() if k not in ("mass1", "mass2")}
    lyapunov = _energy.lyapunov_values(setup.team, log)
    return Trajectory(
        **fields,
        lyapunov=lyapunov,
        vdot_predicted=_energy.predicted_vdots(setup.team, log, lyapunov),
        diverged=diverged,
        stop_reason=reason,
    )


def _group_key(setup: Setup) -> tuple[Any, ...]:
    scenario = setup.scenario
    lag = round(scenario.sensor_delay / scenario.control_dt) if scenario.discrete else -1
    steps = round(scenario.duration / scenario.control_dt)
    return (scenario.discrete, lag, steps, scenario.control_dt, 4 * setup.team.dof)


def run_batch(setups: Sequence[Setup], *, seed: int = 0) -> list[BatchRun]:
    """Run point-model setups together (see the module docstring); in input order.

    Runs with the same loop (continuous or discrete, lag, periods, dt, dimension) are
    propagated together. Each summary is what :func:`tandem.sim.paper.run.run_setup` gives
    for the same setup, with ``wall_time`` the batch's wall time shared among its runs.

    Raises:
        InputError: a setup that cannot run batched (:func:`batchable` says why).
    """
    for setup in setups:
        reason = batchable(setup)
        if reason is not None:
            raise InputError(f"cannot run batched: {reason}")
    rng = np.random.default_rng(seed)
    out: list[BatchRun | None] = [None] * len(setups)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, setup in enumerate(setups):
        groups.setdefault(_group_key(setup), []).append(i)
    for (discrete, lag, steps, dt, size), members in groups.items():
        start = time.perf_counter()
        chosen = [setups[i] for i in members]
        maps = []
        y0 = np.empty((len(chosen), size))
        for j, setup in enumerate(chosen):
            disturbance = Disturbance(setup.disturbance_leader, setup.disturbance_follower)
            loop = ClosedLoop(setup.team, setup.leader, setup.follower, disturbance)
            y0[j] = np.concatenate([setup.leader_state, setup.follower_state])
            if np.any(self_motion(loop.feedback(y0[j])[0])):
                raise InputError("cannot run batched: the point arm has a self-motion")
            maps.append(_affine(loop, size, setup.team.dof, rng, discrete=discrete))
        times = sample_times(chosen[0].scenario.duration, dt)
        readings: FloatArray | None = None
        with np.errstate(over="ignore", invalid="ignore"):
            blocks = np.stack([np.column_stack(a.dynamics) for a in maps])
            phi = _exponential(blocks, dt)
            if not discrete:
                states = _propagate_affine(phi[:, :, :-1], phi[:, :, -1], y0, steps)
            else:
                if lag == 0:
                    m, g = _closed_step(maps, phi, size)
                    states = _propagate_affine(m, g, y0, steps)
                else:
                    states, readings = _propagate_delayed(maps, phi, y0, steps, lag)
        share = (time.perf_counter() - start) / len(members)
        for j, index in enumerate(members):
            run_start = time.perf_counter()
            trajectory = _trajectory(
                chosen[j], maps[j], states[j], None if readings is None else readings[j], times
            )
            summary = run_summary(chosen[j], trajectory, {})
            summary["wall_time"] = share + time.perf_counter() - run_start
            out[index] = BatchRun(trajectory, summary)
    return [run for run in out if run is not None]


def _closed_step(maps: list[_Affine], phi: FloatArray, size: int) -> tuple[FloatArray, FloatArray]:
    """The one-period map of the discrete loop without delay (reading = F_c now)."""
    gamma_u, gamma_c = phi[:, :, size:-1], phi[:, :, -1]
    gain_y = np.stack([a.command[0] + a.command[1] @ a.force[0] for a in maps])
    k0 = np.stack([a.command[2] + a.command[1] @ a.force[1] for a in maps])
    m = phi[:, :, :size] + gamma_u @ gain_y
    g = np.einsum("bsu,bu->bs", gamma_u, k0) + gamma_c
    return m, g
