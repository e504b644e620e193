"""The arms' motors as a real arm's are: effort limits and a torque-rate limit.

Every joint's torque is clipped to its effort limit (the URDF's, which MuJoCo enforces
as the actuator's force range: the Panda's 87 N m on joints 1–4 and 12 N m on 5–7).
A real arm also limits how fast its torque changes: the Panda's controller refuses a
command whose torque changes faster than 1000 N m/s. With ``[actuators]
torque_rate_limit`` set, :class:`TorqueLimits` applies both, joint by joint, each
control period (Δt)::

    τ_applied(k) = clip(clip(τ_cmd(k), τ_applied(k−1) ± ρ Δt), τ_low, τ_high)

(ρ the rate limit [N m/s]; the rate clip first, then the effort clip, so that both hold:
the previous torque is within the effort range, and clipping towards it only shrinks
the change). The first control step's command is applied as it is (within the effort
range): the arm starts holding itself, as a Panda whose brakes open under its own
gravity compensation. Off (no rate limit, the default), only the effort clip acts, as it
always did.

:func:`saturation` says afterwards, from the log's commanded and applied torques, how
often and how far each arm's commands exceeded the limits (the summary's
``actuators`` table).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tandem._checks import FloatArray

__all__ = ["TorqueLimits", "saturation"]


class TorqueLimits:
    """The torque each joint applies for a command (see the module docstring).

    Args:
        low, high: the effort limits per joint, all arms in order [N m] (±inf: none).
        rate_limit: ρ [N m/s], or None for no rate limit.
        control_dt: the control period Δt [s].
    """

    def __init__(
        self, low: FloatArray, high: FloatArray, rate_limit: float | None, control_dt: float
    ) -> None:
        self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        self.rate_limit = rate_limit
        self.control_dt = float(control_dt)
        self._step = math.inf if rate_limit is None else float(rate_limit) * self.control_dt
        self._previous: FloatArray | None = None

    def apply(self, flat: FloatArray) -> FloatArray:
        """The applied torques for the commanded ``flat`` (every joint of every arm), in
        place; the next call's rate limit starts from them."""
        previous = self._previous
        if previous is not None and self._step < math.inf:
            np.clip(flat, previous - self._step, previous + self._step, out=flat)
        np.maximum(flat, self.low, out=flat)
        np.minimum(flat, self.high, out=flat)
        self._previous = flat.copy()
        return flat


def saturation(
    t: FloatArray,
    commanded: list[FloatArray],
    applied: list[FloatArray],
    limits: tuple[FloatArray, FloatArray],
    rate_limit: float | None,
    control_dt: float,
) -> dict[str, Any]:
    """What happened at the limits, per arm (leader first), from the log.

    Args:
        t: the control steps' times (T,) [s].
        commanded, applied: per arm (T, n) the torques commanded and applied [N m].
        limits: the effort limits ``(low, high)`` per joint, all arms in order [N m].
        rate_limit: ρ [N m/s], or None.
        control_dt: Δt [s].

    Returns the summary's ``actuators`` table: ``torque_rate_limit``; per arm the
    control steps where some joint's command exceeded its effort limit
    (``effort_saturated_steps``, and as a fraction of the steps,
    ``effort_saturated_fraction``) and where the rate limit cut some joint's change
    (``rate_saturated_steps``, ``rate_saturated_fraction``); the worst excess of a
    command over its effort limit (``max_effort_excess`` [N m], ``..._t`` [s], null when
    none), and of a command's rate over ρ (``max_rate_excess`` [N m/s], ``..._t``).
    A step whose command is NaN (not logged: the loop's C path, which runs the ideal
    plant only, keeps the applied torques) counts as effort-saturated when a joint's
    applied torque sits at its limit; the worst excess is over the logged steps.
    """
    low_all, high_all = limits
    table: dict[str, Any] = {"torque_rate_limit": rate_limit}
    columns: dict[str, list[Any]] = {
        name: []
        for name in (
            "effort_saturated_steps", "effort_saturated_fraction", "rate_saturated_steps",
            "rate_saturated_fraction", "max_effort_excess", "max_effort_excess_t",
            "max_rate_excess", "max_rate_excess_t",
        )
    }  # fmt: skip
    at = 0
    for command, done in zip(commanded, applied, strict=True):
        n = command.shape[1]
        low, high = low_all[at : at + n], high_all[at : at + n]
        at += n
        rows = max(len(command), 1)
        logged = np.isfinite(command).all(axis=1)
        effort = np.full(len(command), -math.inf)
        beyond = np.maximum(command - high, low - command)[logged]
        effort[logged] = beyond.max(axis=1, initial=-math.inf)
        # a step whose command was not logged (the loop's C path): at the limit is saturated
        at_limit = np.asarray(~logged & ((done >= high) | (done <= low)).any(axis=1))
        _worst(columns, "effort", effort, t, rows, at_limit)
        if rate_limit is None or len(command) < 2:
            rate = np.full(len(command), -math.inf)
        else:  # the change the command asked for, against the torque held before it
            wanted = np.clip(command[1:], low, high) - done[:-1]
            rate = np.r_[-math.inf, (np.abs(wanted) / control_dt - rate_limit).max(axis=1)]
        _worst(columns, "rate", rate, t, rows, np.zeros(len(command), dtype=bool))
    return {**table, **columns}


def _worst(
    columns: dict[str, list[Any]],
    name: str,
    excess: FloatArray,
    t: FloatArray,
    rows: int,
    unlogged: np.ndarray,
) -> None:
    """Append one arm's count, fraction, worst excess and its time for ``name``
    (``unlogged``: the steps counted as saturated whose excess is not known)."""
    over = excess > 0.0
    count = int(np.count_nonzero(over | unlogged))
    columns[f"{name}_saturated_steps"].append(count)
    columns[f"{name}_saturated_fraction"].append(count / rows)
    if over.any():
        worst = int(np.argmax(excess))
        columns[f"max_{name}_excess"].append(float(excess[worst]))
        columns[f"max_{name}_excess_t"].append(float(t[worst]))
    else:
        columns[f"max_{name}_excess"].append(None)
        columns[f"max_{name}_excess_t"].append(None)
