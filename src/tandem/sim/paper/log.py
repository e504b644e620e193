"""A logger that observes the control loop, and the trajectory it records.

The loop calls :meth:`Recorder.record` once per control sample; the recorder computes
nothing that feeds back into the loop. V (eq 14) and the predicted V̇ (eq 20) are
evaluated over the whole run when the trajectory is built (:mod:`tandem.sim.common.energy`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tandem._checks import FloatArray
from tandem.control import ArmFeedback, Team, self_motion
from tandem.sim.common import energy as _energy


@dataclass(frozen=True)
class Trajectory:
    """A run of the paper engine, sampled every ``control_dt``.

    Task-space arrays have shape (samples, m); joint arrays (samples, nv), where nv is the
    arm's number of joints (for the point model, m).

    Attributes:
        t: sample times [s].
        x1, x2: leader / follower end-effector positions [m] (task dims, world frame).
        v1, v2: their velocities [m/s].
        q1, q2: generalised coordinates (joint angles [rad], or x for the point model).
        qd1, qd2: generalised velocities.
        tau1, tau2: the commands applied (joint torques [N·m], or forces [N]).
        fc: the sensor force ``F_c = k_s(x2 − x1 − L)`` [N] at the sample.
        fc_measured: the reading the follower used (differs from fc with a delay).
        kinetic1, kinetic2: ``½ q̇ᵀ D(q) q̇`` of each arm [J].
        lyapunov: V of eq 14 [J] (NaN when k_f is outside the proof).
        vdot_predicted: V̇ of eq 20 plus the extra dissipation [W] (NaN likewise).
        diverged: the run stopped early because the state grew without bound.
        stop_reason: why the run stopped early (what grew, or the wall-clock budget), or
            ``None`` when it reached its end.
    """

    t: FloatArray
    x1: FloatArray
    x2: FloatArray
    v1: FloatArray
    v2: FloatArray
    q1: FloatArray
    q2: FloatArray
    qd1: FloatArray
    qd2: FloatArray
    tau1: FloatArray
    tau2: FloatArray
    fc: FloatArray
    fc_measured: FloatArray
    kinetic1: FloatArray
    kinetic2: FloatArray
    lyapunov: FloatArray
    vdot_predicted: FloatArray
    diverged: bool = False
    stop_reason: str | None = None


_FIELDS = (
    "t", "x1", "x2", "v1", "v2", "q1", "q2", "qd1", "qd2", "tau1", "tau2", "fc", "fc_measured",
    "kinetic1", "kinetic2",
)  # fmt: skip


@dataclass
class Recorder:
    """Observes the loop and records a :class:`Trajectory`."""

    team: Team
    _rows: dict[str, list[FloatArray]] = field(default_factory=dict)

    def record(
        self,
        t: float,
        leader: ArmFeedback,
        follower: ArmFeedback,
        generalised: tuple[FloatArray, FloatArray],
        commands: tuple[FloatArray, FloatArray],
        sensor_force: FloatArray,
        sensor_reading: FloatArray,
    ) -> None:
        """Record one sample."""
        qd1, qd2 = leader.joint_velocity, follower.joint_velocity
        values = {
            "t": t,
            "x1": leader.position,
            "x2": follower.position,
            "v1": leader.velocity,
            "v2": follower.velocity,
            "q1": generalised[0],
            "q2": generalised[1],
            "qd1": qd1,
            "qd2": qd2,
            "tau1": commands[0],
            "tau2": commands[1],
            "fc": sensor_force,
            "fc_measured": sensor_reading,
            "kinetic1": 0.5 * float(qd1 @ leader.mass @ qd1),
            "kinetic2": 0.5 * float(qd2 @ follower.mass @ qd2),
            "self1": self_motion(leader),
            "self2": self_motion(follower),
            "mass1": leader.mass,
            "mass2": follower.mass,
        }
        for key, value in values.items():
            self._rows.setdefault(key, []).append(np.array(value, dtype=float, copy=True))

    @property
    def last_time(self) -> float:
        """The time of the last sample recorded [s]."""
        return float(self._rows["t"][-1])

    def trajectory(self, *, diverged: bool = False, stop_reason: str | None = None) -> Trajectory:
        """The recorded samples as arrays, with V and the predicted V̇."""
        log = {key: np.asarray(rows) for key, rows in self._rows.items()}
        return Trajectory(
            **{key: log[key] for key in _FIELDS},
            lyapunov=_energy.lyapunov_values(self.team, log),
            vdot_predicted=_energy.predicted_vdots(self.team, log),
            diverged=diverged,
            stop_reason=stop_reason,
        )
