"""One exception hierarchy for tandem.

Every error tandem raises on purpose is a :class:`TandemError`. Errors caused by a bad
value also derive from :class:`ValueError` (or :class:`LookupError` for a name that is
not there), so that generic ``except ValueError`` code keeps working. Messages say what
was wrong and what would be valid.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the floor imports nothing of tandem at run time
    from tandem.load.problem import DistributionProblem
    from tandem.stability.proof import ProofReport


class TandemError(Exception):
    """Base class of every error raised by tandem."""


# --- bad values ---------------------------------------------------------------------


class InputError(TandemError, ValueError):
    """An argument has a bad value (wrong shape, not finite, out of range, ...)."""


class ShapeError(InputError):
    """An array does not have the shape the function needs."""


class NonFiniteError(InputError):
    """An array holds NaN or infinity where finite numbers are needed."""


class NotPositiveDefiniteError(InputError):
    """A matrix that must be symmetric positive definite (a mass, a gain) is not."""


class GainError(InputError):
    """A controller gain would break the stability proof or is otherwise invalid."""


# --- robot models -------------------------------------------------------------------


class ModelError(TandemError):
    """A robot model cannot be built."""


class ModelNotFoundError(ModelError, LookupError):
    """A robot name or a URDF file does not exist. The message lists what does."""


class UnknownFrameError(ModelError, LookupError):
    """A frame or joint name is not in the model. The message lists the model's names."""


class SingularityError(TandemError, ArithmeticError):
    """A Jacobian is singular where a non-singular one is required."""


# --- load distribution --------------------------------------------------------------


class InfeasibleDistribution(TandemError):  # noqa: N818 - the public name
    """No wrench distribution satisfies the constraints.

    Attributes:
        problem: the problem that was solved (kept for inspection).
        violated: the name of the limit that cannot be met, when it is known.
    """

    def __init__(
        self,
        message: str,
        *,
        problem: DistributionProblem | None = None,
        violated: str | None = None,
    ):
        super().__init__(message)
        self.problem = problem
        self.violated = violated


class UnidentifiableLoadError(InputError):
    """The wrench readings cannot determine the load's mass and centre of mass."""


# --- scenarios and runs -------------------------------------------------------------


class ScenarioError(InputError):
    """A scenario file is missing, malformed, or has a bad key.

    Attributes:
        key: the dotted name of the bad key (e.g. ``"leader.kp"``), when known.
    """

    def __init__(self, message: str, *, key: str | None = None):
        super().__init__(message)
        self.key = key


class SimulationError(TandemError, RuntimeError):
    """A simulation could not be completed (the integrator failed, the state blew up)."""


class OutOfTimeError(SimulationError):
    """The run's wall-clock budget (``wall_budget``) ran out before a phase finished."""


class ResultsError(TandemError):
    """A results directory cannot be written or read."""


# --- stability ----------------------------------------------------------------------


class ProofError(TandemError):
    """A step of the symbolic Lyapunov derivation (eq 14 → eq 20) does not reduce to zero.

    Attributes:
        report: the :class:`tandem.stability.ProofReport` with each step's residual.
    """

    def __init__(self, message: str, *, report: ProofReport | None = None):
        super().__init__(message)
        self.report = report


__all__ = [
    "GainError",
    "InfeasibleDistribution",
    "InputError",
    "ModelError",
    "ModelNotFoundError",
    "NonFiniteError",
    "NotPositiveDefiniteError",
    "OutOfTimeError",
    "ProofError",
    "ResultsError",
    "ScenarioError",
    "ShapeError",
    "SimulationError",
    "SingularityError",
    "TandemError",
    "UnidentifiableLoadError",
    "UnknownFrameError",
]
