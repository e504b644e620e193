"""What a loop may call on one arm's controller: the :class:`Controller` protocol.

An engine (the paper engine, a MuJoCo loop) or a team of N arms calls a controller only
through these four members, once per control step, as :class:`~tandem.sim.paper.Body`
is the engine's view of a plant:

* ``dof`` — the task dimensions of its force (3 for a position task, 6 for a wrench);
* ``feedforward(desired_force)`` — the desired-force feed-forward it adds (the leader
  ``−F_d``, a follower ``+F_d``: eqs 5–8);
* ``task_force(feedback, *, sensor_force, desired_force)`` — the bracket of its law in
  task space (eq 3 or eq 4 without the gravity term) [N or N, N·m];
* ``torque(feedback, *, sensor_force, desired_force)`` — the joint torques
  ``τ = Jᵀ f + G + τ_null`` [N·m].

``sensor_force`` is the reading of the arm's own force sensor and ``desired_force`` its
desired wrench at this step (for N arms, from the load distribution); a controller whose
law does not read one of them ignores it. The inputs are trusted: the feedback type is
checked when it is built (:meth:`~tandem.control.ArmFeedback.point`,
:meth:`~tandem.control.ArmFeedback.from_dynamics`), and the team or engine passes its
own checked float vectors of length ``dof``. The feedback type is a parameter, so a
6-D pose controller can read a richer state than :class:`~tandem.control.ArmFeedback`.
"""

from __future__ import annotations

from typing import Protocol, TypeVar, runtime_checkable

from tandem._checks import FloatArray

__all__ = ["Controller", "FeedbackT"]

FeedbackT = TypeVar("FeedbackT", contravariant=True)


@runtime_checkable
class Controller(Protocol[FeedbackT]):
    """One arm's controller, as a loop or a team calls it (see the module docstring)."""

    @property
    def dof(self) -> int:
        """Task dimensions of the controller's force."""
        ...

    def feedforward(self, desired_force: FloatArray) -> FloatArray:
        """The desired-force feed-forward the law adds for ``desired_force`` [N]."""
        ...

    def task_force(
        self, feedback: FeedbackT, *, sensor_force: FloatArray, desired_force: FloatArray
    ) -> FloatArray:
        """The law's operational-space force (its bracket, without gravity) [N]."""
        ...

    def torque(
        self, feedback: FeedbackT, *, sensor_force: FloatArray, desired_force: FloatArray
    ) -> FloatArray:
        """The joint torques of the law [N·m]."""
        ...
