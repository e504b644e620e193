"""The wrist force/torque sensors as they are: noise, bias, drift, latency and saturation.

MuJoCo's ``force`` and ``torque`` sensors are ideal. A real wrist sensor is not: its
reading carries white noise, a constant offset (the bias) that wanders slowly (the drift,
a random walk), it arrives late, and it saturates at the end of its range. This module
is the plant's side of that: :class:`WristSensors` turns MuJoCo's ideal values into what
the controller reads (:meth:`~tandem.sim.mujoco.plant.Plant.sensor_reading`), per wrist,
in the sensor's own frame ``[f_x, f_y, f_z, n_x, n_y, n_z]`` [N, N m]::

    measured_k(n) = clip(ideal_k(n − L) + b + d_k(n) + w_k(n), −s, s)

* ``ideal_k(m)``: MuJoCo's sensor values for the state after ``m`` physics steps (the
  ``sensordata`` that ``mj_step`` number ``m + 1`` computes from the state it starts
  at);
* ``L`` the latency in whole physics steps, ``n`` the physics steps taken when the
  controller reads. **L = 1 is the ideal plant's own timing**: after a step MuJoCo's
  sensor values belong to the state before it (:mod:`tandem.sim.mujoco.plant`), so the
  reading describes the state one physics step old, as a real sensor's filter delays it.
  L > 1 delays it further, from a ring buffer of the last L values: the history before
  the run's start is its first value (the sensor read the state at rest before t = 0);
* ``b`` the bias (a constant 6-vector, sensor frame), ``d_k(n)`` its drift: a random
  walk that starts at 0 and adds ``σ_d √Δt`` × a standard normal draw per axis and
  control step (``σ_d`` [N/√s] and [N m/√s]; Δt the control period), so its standard
  deviation grows as ``σ_d √t``;
* ``w_k(n)`` white noise, ``σ_w`` × a standard normal draw per axis and control step
  [N, N m rms];
* ``s`` the saturation range per axis [N] and [N m] (none: no clipping).

The draws are made at construction for the whole run, from ``numpy.random.default_rng``
of the seed's two children (``SeedSequence(seed).spawn(2)``: the white noise first, the
drift's increments second), each an array ``(steps, N, 6)`` of standard normal numbers
indexed by control step, wrist and axis; a run longer than that draws more from the
same generators, so the numbers depend on the seed alone. The loop logs what was added
(:attr:`WristSensors.added`), so that a replay needs no generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tandem._checks import FloatArray
from tandem.control.carry_plan import CarryPlan
from tandem.control.torque_offset import TorqueOffset
from tandem.control.wrist_filter import WristFilter, filter_delay, gripper_reading
from tandem.scenario.base import bad_key
from tandem.scenario.mujoco import MujocoScenario, SensorSection
from tandem.sim.mujoco.parts import HANDLE_MASS

if TYPE_CHECKING:
    from tandem.sim.mujoco.setup import CarrySetup as CarrySetupLike

__all__ = [
    "SensorModel",
    "WristSensors",
    "calibration_summary",
    "check_sensor",
    "controller_filter",
    "controller_offset",
    "delay_margin_z",
    "plant_sensors",
    "sensor_model",
    "sensor_summary",
]


@dataclass(frozen=True)
class SensorModel:
    """How each wrist sensor differs from MuJoCo's ideal one (the ``[sensor]`` keys).

    Attributes:
        noise_force, noise_moment: white noise per axis [N rms], [N m rms].
        bias: the constant offset, sensor frame ``[force, moment]`` [N, N m].
        drift_force, drift_moment: the random walk's intensity [N/√s], [N m/√s].
        latency: the reading's age in whole physics steps (≥ 1; 1 is MuJoCo's own).
        saturation_force, saturation_moment: the range per axis [N], [N m] (None: none).
        seed: the draws' seed.
    """

    noise_force: float = 0.0
    noise_moment: float = 0.0
    bias: tuple[float, float, float, float, float, float] = (0.0,) * 6
    drift_force: float = 0.0
    drift_moment: float = 0.0
    latency: int = 1
    saturation_force: float | None = None
    saturation_moment: float | None = None
    seed: int = 0

    @property
    def ideal(self) -> bool:
        """Whether the reading is MuJoCo's own (every stage off)."""
        return (
            self.noise_force == 0.0
            and self.noise_moment == 0.0
            and not any(self.bias)
            and self.drift_force == 0.0
            and self.drift_moment == 0.0
            and self.latency == 1
            and self.saturation_force is None
            and self.saturation_moment is None
        )


def _per_axis(force: float, moment: float) -> FloatArray:
    return np.r_[np.full(3, force), np.full(3, moment)]


class WristSensors:
    """N wrists' sensors over a run of ``steps`` control periods (see the module
    docstring).

    Args:
        model: the sensors' imperfections.
        count: the number of wrists N.
        steps: the control steps to draw for (more are drawn if the run goes on).
        control_dt: the control period Δt [s] (the drift's increments scale with √Δt).
    """

    def __init__(self, model: SensorModel, count: int, steps: int, control_dt: float) -> None:
        self.model = model
        self.count = count
        self.latency = int(model.latency)
        seeds = np.random.SeedSequence(model.seed).spawn(2)
        self._noise_rng, self._drift_rng = (np.random.default_rng(s) for s in seeds)
        self._noise_scale = _per_axis(model.noise_force, model.noise_moment)
        self._drift_scale = _per_axis(model.drift_force, model.drift_moment) * math.sqrt(control_dt)
        self._bias = np.asarray(model.bias, dtype=float)
        high = _per_axis(
            math.inf if model.saturation_force is None else model.saturation_force,
            math.inf if model.saturation_moment is None else model.saturation_moment,
        )
        self._high, self._low = high, -high
        self._noise = np.zeros((0, count, 6))
        self._drift = np.zeros((0, count, 6))
        self._extend(max(int(steps), 1))
        self._history: np.ndarray | None = None  # (L, N, 6) ring buffer, once started
        self._head = 0  # where the newest ideal value is in the ring
        self.added = np.zeros((count, 6))
        """The last reading's ``b + d_k + w_k`` (N, 6), before saturation [N, N m]."""

    def _extend(self, steps: int) -> None:
        """Draw ``steps`` more control steps of white noise and drift."""
        shape = (steps, self.count, 6)
        noise = self._noise_rng.standard_normal(shape) * self._noise_scale
        increments = self._drift_rng.standard_normal(shape) * self._drift_scale
        # one running sum, step after step, whatever the blocks: d(0) = 0 (the first
        # block's first increment goes unused), then d(n) = d(n − 1) + its increment
        if len(self._drift):
            drift = np.cumsum(np.concatenate((self._drift[-1:], increments)), axis=0)[1:]
        else:
            increments[0] = 0.0
            drift = np.cumsum(increments, axis=0)
        self._noise = np.concatenate((self._noise, noise))
        self._drift = np.concatenate((self._drift, drift))

    def error(self, step: int) -> FloatArray:
        """``b + d_k(step) + w_k(step)`` (N, 6) [N, N m] at control step ``step``."""
        while step >= len(self._noise):
            self._extend(len(self._noise))
        return self._bias + self._drift[step] + self._noise[step]

    # --- the latency's ring buffer (L > 1) --------------------------------------------

    def record(self, ideal: FloatArray) -> None:
        """Keep the ideal values of every wrist (N, 6) after one physics step (L > 1)."""
        if self._history is None:
            self._history = np.repeat(ideal[None], self.latency, axis=0)
            return
        self._head = (self._head + 1) % self.latency
        self._history[self._head] = ideal

    def delayed(self, ideal: FloatArray) -> FloatArray:
        """The ideal values ``L − 1`` physics steps older than ``ideal`` (N, 6), the
        current ones: the oldest of the ring (L = 1: ``ideal`` itself)."""
        if self.latency == 1:
            return ideal
        if self._history is None:
            self.record(ideal)
        assert self._history is not None
        return self._history[(self._head + 1) % self.latency]

    def measured(self, step: int, delayed: FloatArray) -> FloatArray:
        """What the sensors report (N, 6) at control step ``step`` from the delayed ideal
        values: the error added, then clipped to the range. Sets :attr:`added`."""
        self.added = self.error(step)
        out = delayed + self.added
        np.clip(out, self._low, self._high, out=out)
        return out


# --- from a scenario ---------------------------------------------------------------------


def sensor_model(section: SensorSection) -> SensorModel | None:
    """The ``[sensor]`` table's imperfections, or None when the reading is MuJoCo's own."""
    if section.ideal:
        return None
    b = [float(x) for x in section.bias]
    return SensorModel(
        noise_force=section.noise_force, noise_moment=section.noise_moment,
        bias=(b[0], b[1], b[2], b[3], b[4], b[5]), drift_force=section.drift_force,
        drift_moment=section.drift_moment, latency=section.latency,
        saturation_force=section.saturation_force, saturation_moment=section.saturation_moment,
        seed=section.seed,
    )  # fmt: skip


def plant_sensors(s: MujocoScenario, count: int) -> WristSensors | None:
    """The run's :class:`WristSensors` for ``count`` wrists (None: ideal sensors)."""
    model = sensor_model(s.sensor)
    if model is None:
        return None
    return WristSensors(model, count, round(s.duration / s.control_dt) + 1, s.control_dt)


def check_sensor(s: MujocoScenario) -> None:
    """The ``[sensor]`` and ``[calibration]`` keys that need more than their own value:
    the filter's cutoff below the control rate's Nyquist frequency, the bias and torque
    offset windows within the rest before the grasp closes (after the approach: the arms
    hold still)."""
    sensor, p = s.sensor, s.path
    nyquist = 0.5 / s.control_dt
    if sensor.filter_cutoff is not None and not sensor.filter_cutoff < nyquist:
        raise bad_key(
            "sensor.filter_cutoff",
            f"must be below the control rate's Nyquist frequency {nyquist:g} Hz, got "
            f"{sensor.filter_cutoff:g}",
        )
    rest = p.close_time - p.approach_time
    windows = (
        ("sensor.bias_estimate_time", sensor.bias_estimate_time),
        ("calibration.torque_offset_time", s.calibration.torque_offset_time),
    )
    for key, window in windows:
        if window > rest * (1.0 + 1e-12):
            raise bad_key(
                key,
                f"must be at most path.close_time − path.approach_time ({rest:g} s, the arms' "
                f"rest at the grasp before it closes), got {window:g}",
            )
        if 0.0 < window < s.control_dt:
            raise bad_key(
                key,
                f"must be 0 (off) or at least control_dt ({s.control_dt:g} s: one step), got "
                f"{window:g}",
            )


def controller_offset(s: MujocoScenario, plan: CarryPlan, count: int) -> TorqueOffset | None:
    """The controller's :class:`~tandem.control.torque_offset.TorqueOffset` for
    ``[calibration] torque_offset_time`` (None: off)."""
    window = s.calibration.torque_offset_time
    return TorqueOffset(count, plan.close_time, window) if window > 0.0 else None


def controller_filter(s: MujocoScenario, plan: CarryPlan, count: int) -> WristFilter | None:
    """The controller's :class:`~tandem.control.wrist_filter.WristFilter` for the
    ``[sensor]`` keys ``filter_cutoff`` and ``bias_estimate_time`` (None: neither). Each
    gripper's reading at rest is that of its datasheet mass (the scene's ``HANDLE_MASS``)
    at its planned grasp orientation."""
    sensor = s.sensor
    if sensor.filter_cutoff is None and sensor.bias_estimate_time == 0.0:
        return None
    at_rest = np.stack(
        [gripper_reading(HANDLE_MASS, plan.grasp_pose(k, plan.object_start)[:3, :3])
         for k in range(count)]
    )  # fmt: skip
    return WristFilter(
        count, s.control_dt, sensor.filter_cutoff, plan.close_time,
        sensor.bias_estimate_time, at_rest,
    )  # fmt: skip


def sensor_summary(setup: CarrySetupLike, wrist: WristFilter | None) -> dict[str, Any]:
    """The summary's ``sensor`` table: the ``[sensor]`` keys of the sensor as it is and
    of the controller's side, and the delays they add to the force loop: the latency
    ``latency × physics_dt``, the filter's (:func:`~tandem.control.wrist_filter.
    filter_delay`) and their sum, ``sensor_delay`` [s], the delay that section (b) of the
    stability limits holds to its margin, and that margin for the carry reduced to 1-D
    (:func:`delay_margin_z`; null: every delay is stable) and whether the delay is within
    it; the bias estimate per wrist (null without it) and how many readings it averaged."""
    s = setup.scenario
    keys = (
        "noise_force", "noise_moment", "bias", "drift_force", "drift_moment", "latency",
        "saturation_force", "saturation_moment", "seed", "filter_cutoff",
        "bias_estimate_time",
    )  # fmt: skip
    table: dict[str, Any] = {key: getattr(s.sensor, key) for key in keys}
    table["bias"] = [float(x) for x in s.sensor.bias]
    latency = s.sensor.latency * s.physics_dt
    delay = filter_delay(s.sensor.filter_cutoff, s.control_dt)
    estimated = wrist is not None and wrist.estimated
    margin = delay_margin_z(setup)
    table.update(
        latency_delay=latency,
        filter_delay=delay,
        sensor_delay=latency + delay,
        delay_margin=margin if math.isfinite(margin) else None,
        within_delay_margin=latency + delay < margin,
        bias_estimate=[[float(x) for x in row] for row in wrist.bias] if estimated else None,  # type: ignore[union-attr]
        bias_estimate_samples=wrist.samples if wrist is not None else 0,
    )
    return table


def delay_margin_z(setup: CarrySetupLike) -> float:
    """The delay margin τ* [s] of the follower's force reading (limit (b),
    :func:`tandem.stability.limits.delay_margin`) for the carry reduced to the 1-D point
    model of eqs 7–8 along world z (the load's axis): each arm's task-space mass along z
    at its grasp configuration, ``1 / (J D⁻¹ Jᵀ)_zz`` of the controller's model; the
    leader's ``kp``, ``kv``; ``k_f``; the sensor's ``k_s``; and the follower damping
    when the feed-forward is on (0 without). ``inf``: every delay is stable. A reduction,
    not the 6-D star: the object's mass and the rotations are left out."""
    from tandem.stability.limits import delay_margin
    from tandem.stability.loop import LinearLoop

    masses = []
    for arm, q in zip(setup.controller_arms[:2], setup.grasp_q[:2], strict=True):
        terms = arm.control_terms(q, np.zeros_like(q))
        mobility = terms.jacobian @ np.linalg.solve(terms.mass, terms.jacobian.T)
        masses.append(1.0 / float(mobility[2, 2]))
    g = setup.gains
    damping = g.follower_damping if g.feedforward else 0.0
    loop = LinearLoop(masses[0], masses[1], g.kp, g.kv, float(g.kf), g.stiffness, damping)
    return float(delay_margin(loop).delay)


def calibration_summary(s: MujocoScenario, offset: TorqueOffset | None) -> dict[str, Any]:
    """The summary's ``calibration`` table: ``torque_offset_time`` [s], the offsets the
    controller added per arm [N m] (null without them) and the steps it averaged."""
    offsets = None if offset is None else offset.offsets
    return {
        "torque_offset_time": s.calibration.torque_offset_time,
        "torque_offsets": None if offsets is None else [[float(x) for x in o] for o in offsets],
        "torque_offset_samples": 0 if offset is None else offset.samples,
    }
