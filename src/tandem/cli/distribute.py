"""One load-distribution instance from a file (``tandem distribute FILE|-``), solved.

The file is JSON or TOML (JSON when its text starts with ``{``). Its keys:

===================  ========================================================================
``wrench``           ``F_o`` [N, N m], 6 numbers: the object's wrench on the arms (eq 23)
``biases``           ``[B_1, B_2]`` [N m]: each arm's free-space inverse dynamics, n_k numbers
``jacobians``        ``[J_1, J_2]``: each 6 × n_k, world-aligned at the end-effector
``robots``           instead of biases and jacobians: two robot names (``tandem robots``)
``q``, ``qd``        with ``robots``: the joint positions [rad] (and velocities [rad/s],
                     default 0); the biases are then ``C q̇ + G`` and the Jacobians the model's
``internal``         optional ``F_i`` [N, N m] (eq 31), arm 1's internal wrench
``offsets``          optional 2 × 3 grasp points from the object's reference point [m] (eq 29)
``theta``            optional: a given share θ ∈ [0, 1] of arm 1 instead of eq 37's θ*
``torque_limits``    optional: ``true`` for the robots' URDF limits, or ``[limits_1,
                     limits_2]`` [N m]: the constrained distribution (a QP) instead of eq 37
===================  ========================================================================

:func:`solve_instance` returns θ, the wrenches (eq 31), the torques (eqs 32, 33) and the
energy ``Σ_k |τ_k|²``, next to the even split's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from tandem._checks import ROUNDOFF
from tandem._files import MAX_TEXT_BYTES, parse, read_text
from tandem.errors import InputError

if TYPE_CHECKING:
    from tandem.robots import ArmModel

__all__ = ["KEYS", "MAX_MAGNITUDE", "MAX_PROBLEM_BYTES", "read_instance", "solve_instance"]

MAX_PROBLEM_BYTES = MAX_TEXT_BYTES
"""The largest problem file read (1 MiB; two 7-joint arms' terms take 2 KiB)."""
MAX_MAGNITUDE = 1e30
"""The largest magnitude of a number of the problem: torques are products of two of them
and the energy squares those, which stays far inside float64's range."""

KEYS = (
    "wrench", "biases", "jacobians", "robots", "q", "qd", "internal", "offsets", "theta",
    "torque_limits",
)  # fmt: skip


def _bad(key: str, message: str) -> InputError:
    return InputError(f"{key}: {message}")


def read_instance(source: str) -> dict[str, Any]:
    """The instance in the file ``source`` (``-`` for standard input), as data.

    Raises:
        InputError: no such file, larger than :data:`MAX_PROBLEM_BYTES`, nested deeper
            or with longer numbers than :mod:`tandem._files` reads, or the text is
            neither JSON nor TOML.
    """
    name = "<stdin>" if source == "-" else source
    text = read_text(source, limit=MAX_PROBLEM_BYTES, what="file")
    kind: Literal["toml", "json"] = "json" if text.lstrip().startswith("{") else "toml"
    return parse(text, name=name, kind=kind, dates=False)


def _array(data: dict[str, Any], key: str, ndim: int) -> np.ndarray:
    try:
        value = np.array(data[key], dtype=float)
    except (TypeError, ValueError):
        raise _bad(key, f"must be numbers, got {data[key]!r:.60}") from None
    if value.ndim != ndim:
        raise _bad(key, f"must have {ndim} dimension(s), got shape {value.shape}")
    if not np.isfinite(value).all():
        raise _bad(key, "must be finite numbers (no NaN or inf)")
    if value.size and np.abs(value).max() > MAX_MAGNITUDE:
        raise _bad(
            key,
            f"must be at most {MAX_MAGNITUDE:g} in magnitude (the torques square them), got "
            f"{np.abs(value).max():g}",
        )
    return value


def _clean(values: ArrayLike) -> list[float]:
    """``values`` as a list with round-off (below :data:`ROUNDOFF` of their largest
    magnitude) written as 0, so that an exact zero prints as 0 and not as -8.8e-19."""
    array = np.asarray(values, dtype=float)
    scale = float(np.abs(array).max()) if array.size else 0.0
    cleaned = np.where(np.abs(array) <= ROUNDOFF * scale, 0.0, array)
    return [float(v) for v in cleaned.ravel()] if array.ndim <= 1 else cleaned.tolist()


def _per_arm(data: dict[str, Any], key: str, ndim: int) -> list[np.ndarray]:
    value = data[key]
    if not isinstance(value, list) or len(value) != 2:
        raise _bad(key, "must be a list of two entries, one per arm")
    return [_array({f"{key}[{k}]": v}, f"{key}[{k}]", ndim) for k, v in enumerate(value)]


def _terms(
    data: dict[str, Any],
) -> tuple[list[np.ndarray], list[np.ndarray], Sequence[ArmModel | None]]:
    """The biases, Jacobians and (for robots) the models."""
    if "robots" in data:
        from tandem.robots import load

        names = data["robots"]
        if not isinstance(names, list) or len(names) != 2:
            raise _bad("robots", "must be a list of two robot names")
        arms = [load(name) for name in names]  # an unknown name lists the known ones
        if "q" not in data:
            raise _bad("q", "missing: give the two arms' joint positions [rad]")
        q = _per_arm(data, "q", 1)
        qd = _per_arm(data, "qd", 1) if "qd" in data else [np.zeros(a.nv) for a in arms]
        terms = []
        for k, arm in enumerate(arms):
            for key, value in ((f"q[{k}]", q[k]), (f"qd[{k}]", qd[k])):
                if value.shape != (arm.nv,):
                    raise _bad(key, f"must have {arm.nv} entries ({arm.name}), got {value.size}")
            terms.append(arm.control_terms(q[k], qd[k]))
        return [t.bias for t in terms], [t.jacobian for t in terms], arms
    missing = [key for key in ("biases", "jacobians") if key not in data]
    if missing:
        raise _bad(missing[0], "missing: give biases and jacobians, or robots and q")
    biases, jacobians = _per_arm(data, "biases", 1), _per_arm(data, "jacobians", 2)
    for k in range(2):
        if jacobians[k].shape != (6, biases[k].size):
            raise _bad(
                f"jacobians[{k}]",
                f"must be 6 × {biases[k].size} (biases[{k}] has {biases[k].size} joints), "
                f"got {jacobians[k].shape[0]} × {jacobians[k].shape[1]}",
            )
    return biases, jacobians, [None, None]


def _limits(
    data: dict[str, Any], arms: Sequence[ArmModel | None]
) -> tuple[ArmModel | None, ...] | tuple[np.ndarray, ...] | None:
    value = data.get("torque_limits")
    if value is None or value is False:
        return None
    if value is True:
        if arms[0] is None:
            raise _bad("torque_limits", "true needs robots; give [limits_1, limits_2] [N m]")
        return tuple(arms)
    limits = _per_arm(data, "torque_limits", 1)
    if any((lim <= 0).any() for lim in limits):
        raise _bad("torque_limits", "must be positive [N m]")
    return tuple(limits)


def solve_instance(data: dict[str, Any]) -> dict[str, Any]:
    """Solve one instance: θ (eq 37, or the one given), wrenches (eq 31), torques
    (eqs 32, 33), energy; or the constrained QP with ``torque_limits``.

    Raises:
        InputError: a bad key or value (the message names it); SingularityError (θ is
        undetermined), InfeasibleDistribution (the limits cannot be met).
    """
    from tandem.load import distribute, joint_torques, optimal_split, split

    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        import difflib

        hint = difflib.get_close_matches(unknown[0], KEYS, n=1)
        mean = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise _bad(unknown[0], f"unknown key{mean}; the keys are: {', '.join(KEYS)}")
    if "wrench" not in data:
        raise _bad("wrench", "missing: give F_o [N, N m], 6 numbers")
    wrench = _array(data, "wrench", 1)
    if wrench.shape != (6,):
        raise _bad("wrench", f"must be 6 numbers [force, torque], got {wrench.size}")
    biases, jacobians, arms = _terms(data)
    internal = _array(data, "internal", 1) if "internal" in data else None
    offsets = _array(data, "offsets", 2) if "offsets" in data else None
    limits = _limits(data, arms)
    even = joint_torques(biases, jacobians, split(wrench, 0.5, internal, offsets))
    out: dict[str, Any] = {"energy_even": float(sum(float(t @ t) for t in even))}
    if limits is not None:
        best = distribute(biases, jacobians, wrench, torque_limits=limits, offsets=offsets)
        wrenches, torques = np.asarray(best.wrenches), [np.asarray(t) for t in best.torques]
        out.update(method="constrained QP (torque limits)", theta=None)
    elif "theta" in data:
        theta = data["theta"]
        if isinstance(theta, bool) or not isinstance(theta, int | float):
            raise _bad("theta", f"must be a number in [0, 1], got {theta!r:.40}")
        if not (math.isfinite(theta) and 0.0 <= theta <= 1.0):
            raise _bad("theta", f"must be in [0, 1] (arm 1's share of F_o), got {theta}")
        wrenches = split(wrench, float(theta), internal, offsets)
        torques = joint_torques(biases, jacobians, wrenches)
        out.update(method="the given θ (eq 31)", theta=float(theta))
    else:
        optimal = optimal_split(biases, jacobians, wrench, internal, offsets=offsets)
        wrenches, torques = optimal.wrenches, optimal.torques
        out.update(method="energy-optimal θ* (eq 37)", theta=float(optimal.theta))
        out["theta_unclamped"] = float(optimal.theta_unclamped)
    out["wrenches"] = _clean(wrenches)
    out["torques"] = [_clean(t) for t in torques]
    out["energy"] = float(sum(float(np.asarray(t) @ np.asarray(t)) for t in torques))
    return out
