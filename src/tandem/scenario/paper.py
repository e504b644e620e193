"""The ``paper`` engine's scenario schema: one run of the leader/follower loop, in TOML.

The validated data only: each value's shape and range is declared on its field
(:mod:`tandem.scenario.base`), :mod:`tandem.scenario` reads the file, and
:mod:`tandem.sim.paper.setup` checks it for consistency (dimensions, definiteness, the
follower gain's rules, the time grid) while building the run. Every problem is a
:class:`~tandem.errors.ScenarioError` whose ``key`` is the dotted name of the bad key,
e.g. ``leader.kp``. The format::

    engine = "paper"          # "paper" ("mujoco" files: tandem.scenario.mujoco)
    duration = 10.0           # [s]
    control_dt = 0.001        # [s] control period, and the log's sample period
    discrete = false          # optional: zero-order-hold control at control_dt
    sensor_delay = 0.0        # optional [s]: delay of the force reading (discrete only)
    wall_budget = 600.0       # optional [s]: the run stops (results marked incomplete)
                              # after this much wall-clock time; a run estimated at more
                              # than twice it is refused before it starts
    [arms]
    model = "point"           # "point", "planar2", "panda", "ur5" or a URDF path
    dof = 1                   # task dimensions ("point": 1..6; arms: their task rows)
    leader_mass = 2.0         # "point" only: D1 [kg], a scalar or a dof×dof SPD matrix
    follower_mass = 3.0       # "point" only: D2 [kg]
    # arms only: leader_base, follower_base ([m], the follower faces the leader),
    # axes (the task's world axes, e.g. ["x", "z"]; default: the model's translational
    # task rows), ee_frame and locked_joints (URDF), null_damping [N·m·s/rad]
    [leader]
    kp = 100.0                # [N/m], scalar or SPD matrix
    kv = 20.0                 # [N·s/m]
    target = [0.2]            # x1d [m]
    [follower]
    kf = 0.5                  # scalar > -1 (a matrix only with a constant point mass)
    desired_force = [10.0]    # F_d [N], tension positive
    # damping = 0.0           # optional [N·s/m], not in the paper
    # unproven = false        # accept gains outside the proof (k_f <= -1)
    [sensor]
    stiffness = 1000.0        # k_s [N/m]
    length = 0.5              # L [m]: x2 - x1 at zero force (a scalar lies on axis 0)
    [initial]
    leader = [0.0]            # x1(0) [m]; velocities start at 0 unless given
    follower = [0.5]          # x2(0) [m]
    # arms only: q_leader, q_follower [rad] instead of (or with) the positions
    # leader_velocity, follower_velocity [m/s]
    # optional tables: [disturbance] leader, follower [N] (forces the controllers do
    # not know: a wrong payload model); [solver] method, rtol, atol;
    # [certificate] rtol, atol, position_tol, force_tol, settle_fraction

For joint-space arms the positions are end-effector positions in the task rows of the
world frame (x and z for ``planar2``; x, y and z otherwise).

A file whose ``arms`` is a list of tables (``[[arms]]``) is an N-arm run with an object:
:class:`TeamScenario`, whose docstring lists its keys.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from tandem._bounds import CERTIFICATE_BOUNDS
from tandem.scenario.base import (
    Angle,
    Finite,
    FiniteMatrix,
    FiniteVector,
    NonNegative,
    Positive,
    Positive3,
    ScenarioFile,
    Section,
    Vector3,
    field,
)

__all__ = ["MODELS", "Scenario", "TeamScenario", "paper_schema"]

MODELS = ("point", "planar2", "panda", "ur5")
"""The built-in arm models (or give a path to a URDF file)."""

_NUMBER = "a number"
_VECTOR = "a list of numbers"
_GAIN = "a number or a matrix (a list of rows of numbers)"
_LENGTH = "a number or a list of numbers"

Vector = FiniteVector
Matrix = FiniteMatrix
Dof = Annotated[int, Field(ge=1, le=6)]
"""Task dimensions: 1..6 (point models; an arm's task has 2 or 3)."""

_CERTIFICATE_WHY = (
    "a looser tolerance lets a run whose V rose or whose errors did not converge pass"
)
_SOLVER_WHY = "a looser integration makes V's monotonicity meaningless"


def _bounded(name: str, *, zero: bool) -> Any:
    """The range of a ``[certificate]`` tolerance: > 0 (≥ 0 when ``zero``), at most its
    bound (:data:`~tandem.stability.certificate.CERTIFICATE_BOUNDS`)."""
    bound = CERTIFICATE_BOUNDS[name]
    if zero:
        return Field(ge=0.0, le=bound, allow_inf_nan=False)
    return Field(gt=0.0, le=bound, allow_inf_nan=False)


class ArmsSection(Section):
    """``[arms]``: which arms, and their masses or bases."""

    model: Annotated[str, field('"point", "planar2", "panda", "ur5" or a URDF path')] = "point"
    dof: Annotated[Dof | None, field("an integer")] = None
    leader_mass: Annotated[Positive | Matrix | None, field(_GAIN)] = None
    follower_mass: Annotated[Positive | Matrix | None, field(_GAIN)] = None
    leader_base: Annotated[Vector3 | None, field("a list of 3 numbers [m]")] = None
    follower_base: Annotated[Vector3 | None, field("a list of 3 numbers [m]")] = None
    axes: Annotated[
        list[Literal["x", "y", "z"]] | None, field('a list of world axes, e.g. ["x", "z"]')
    ] = None
    ee_frame: Annotated[str | None, field("a frame name")] = None
    locked_joints: Annotated[list[str] | None, field("a list of joint names")] = None
    null_damping: Annotated[NonNegative, field("a number [N m s/rad]")] = 1.0


class LeaderSection(Section):
    """``[leader]``: eq 3's gains and set point."""

    kp: Annotated[Positive | Matrix, field(_GAIN)]
    kv: Annotated[Positive | Matrix, field(_GAIN)]
    target: Annotated[Vector, field(_VECTOR)]


class FollowerSection(Section):
    """``[follower]``: eq 4's gain and the desired internal force."""

    kf: Annotated[Finite | Matrix, field(_GAIN)]
    desired_force: Annotated[Vector, field(_VECTOR)]
    damping: Annotated[NonNegative | Matrix | None, field(_GAIN)] = None
    unproven: Annotated[bool, field("true or false")] = False


class SensorSection(Section):
    """``[sensor]``: the spring between the end-effectors."""

    stiffness: Annotated[Positive | Matrix, field(_GAIN)]
    length: Annotated[Finite | Vector, field(_LENGTH)]


class InitialSection(Section):
    """``[initial]``: where the arms start (at rest unless velocities are given)."""

    leader: Annotated[Vector | None, field(_VECTOR)] = None
    follower: Annotated[Vector | None, field(_VECTOR)] = None
    q_leader: Annotated[Vector | None, field(_VECTOR)] = None
    q_follower: Annotated[Vector | None, field(_VECTOR)] = None
    leader_velocity: Annotated[Vector | None, field(_VECTOR)] = None
    follower_velocity: Annotated[Vector | None, field(_VECTOR)] = None


class DisturbanceSection(Section):
    """``[disturbance]``: constant end-effector forces the controllers do not know [N]."""

    leader: Annotated[Vector | None, field(_VECTOR)] = None
    follower: Annotated[Vector | None, field(_VECTOR)] = None


class SolverSection(Section):
    """``[solver]``: scipy ``solve_ivp`` settings."""

    method: Annotated[
        Literal["DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA"],
        field('one of "DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA"'),
    ] = "DOP853"
    rtol: Annotated[
        Annotated[float, Field(ge=1e-13, le=1e-3, allow_inf_nan=False)],
        field("a number in [1e-13, 1e-3]", why=_SOLVER_WHY + " (1e-13: the integrator's limit)"),
    ] = 1e-9
    atol: Annotated[
        Annotated[float, Field(gt=0.0, le=1e-3, allow_inf_nan=False)],
        field("a number in (0, 1e-3]", why=_SOLVER_WHY),
    ] = 1e-11


class CertificateSection(Section):
    """``[certificate]``: the tolerances of :func:`tandem.stability.certify`."""

    rtol: Annotated[float, _bounded("rtol", zero=True), field(_NUMBER, why=_CERTIFICATE_WHY)] = 1e-6
    atol: Annotated[float, _bounded("atol", zero=True), field(_NUMBER, why=_CERTIFICATE_WHY)] = 1e-9
    position_tol: Annotated[
        float, _bounded("position_tol", zero=False), field("a number [m]", why=_CERTIFICATE_WHY)
    ] = 1e-3
    force_tol: Annotated[
        float, _bounded("force_tol", zero=False), field("a number [N]", why=_CERTIFICATE_WHY)
    ] = 1e-2
    settle_fraction: Annotated[
        float, _bounded("settle_fraction", zero=False), field(_NUMBER, why=_CERTIFICATE_WHY)
    ] = 0.05


class Scenario(ScenarioFile):
    """A parsed scenario file (see the module docstring for the format).

    Build it with :func:`load_scenario` or :func:`parse_scenario`, which also check it;
    :meth:`build` turns it into controllers, arms and initial states.
    """

    engine: Annotated[Literal["paper", "mujoco"], field('"paper" or "mujoco"')]
    duration: Annotated[Positive, field("a number [s]")]
    control_dt: Annotated[Positive, field("a number [s]")]
    discrete: Annotated[bool, field("true or false")] = False
    sensor_delay: Annotated[NonNegative, field("a number [s]")] = 0.0
    wall_budget: Annotated[Positive, field("a number [s]")] = 600.0
    name: Annotated[str | None, field("a string")] = None
    description: Annotated[str | None, field("a string")] = None
    arms: ArmsSection
    leader: LeaderSection
    follower: FollowerSection
    sensor: SensorSection
    initial: InitialSection
    disturbance: DisturbanceSection = DisturbanceSection()
    solver: SolverSection = SolverSection()
    certificate: CertificateSection = CertificateSection()

    @property
    def is_point(self) -> bool:
        """The reduced model of the paper (operational-space point masses)."""
        return self.arms.model == "point"


# --- N arms and an object ---------------------------------------------------------


class ObjectSection(Section):
    """``[object]``: the carried body of an N-arm run (a box)."""

    mass: Annotated[Positive, field("a number [kg]")]
    inertia: Annotated[Vector3 | Matrix | None, field("3 numbers or a 3×3 matrix [kg m²]")] = None
    size: Annotated[Positive3, field("a list of 3 numbers [m]")]
    position: Annotated[Vector | None, field(_VECTOR)] = None
    velocity: Annotated[Vector | None, field(_VECTOR)] = None
    gravity: Annotated[Vector3, field("a list of 3 numbers [m/s²]")] = (0.0, 0.0, -9.81)  # type: ignore[assignment]


class LoadModelSection(Section):
    """``[load]``: what the team believes it carries, and how it shares it."""

    mass: Annotated[Positive | None, field("a number [kg]")] = None
    desired_wrenches: Annotated[Matrix | None, field("one list of numbers per arm [N]")] = None


class TeamArmSection(Section):
    """One ``[[arms]]`` entry of an N-arm run."""

    role: Annotated[Literal["leader", "follower"], field('"leader" or "follower"')]
    model: Annotated[str, field('"point", "planar2", "panda", "ur5" or a URDF path')] = "point"
    mass: Annotated[Positive | Matrix | None, field(_GAIN)] = None
    base: Annotated[Vector3 | None, field("a list of 3 numbers [m]")] = None
    yaw: Annotated[Angle, field("a number [rad]")] = 0.0
    grasp: Annotated[Vector3, field("a list of 3 numbers [m]")]
    stiffness: Annotated[Positive | Matrix, field(_GAIN)]
    kp: Annotated[Positive | Matrix | None, field(_GAIN)] = None
    kv: Annotated[Positive | Matrix | None, field(_GAIN)] = None
    target: Annotated[Vector | None, field(_VECTOR)] = None
    kf: Annotated[Finite | None, field("a number > -1")] = None
    damping: Annotated[NonNegative | Matrix | None, field(_GAIN)] = None
    initial: Annotated[Vector | None, field(_VECTOR)] = None
    q: Annotated[Vector | None, field(_VECTOR)] = None
    ee_frame: Annotated[str | None, field("a frame name")] = None
    locked_joints: Annotated[list[str] | None, field("a list of joint names")] = None
    null_damping: Annotated[NonNegative, field("a number [N m s/rad]")] = 1.0


class TeamScenario(ScenarioFile):
    """An N-arm ``paper`` scenario: ``[[arms]]`` is a list, with an ``[object]``.

    Every key, with its unit::

        engine = "paper"
        duration = 4.0            # [s]
        control_dt = 0.001        # [s] the log's sample period (the loop is continuous)
        dof = 3                   # point models: task dimensions 1..6
        axes = ["x", "y", "z"]    # optional: the task axes, in the order x y z rx ry rz
                                  # (default: the first dof of them; arms: x y z, or
                                  # x z for planar2)
        unproven = false          # accept a follower kf ≤ −1 (a study of the claim's limits)
        wall_budget = 600.0       # optional [s]: the run stops (results marked incomplete)
                                  # after this much wall-clock time; a run estimated at
                                  # more than twice it is refused before it starts
        [object]
        mass = 2.0                # m [kg]
        inertia = [0.01, 0.02, 0.02]  # principal moments [kg m²] (or a 3×3 matrix),
                                  # used on rotational axes; default a uniform box
        size = [0.6, 0.1, 0.1]    # the box's full extents [m]: every grasp lies in it
        position = [0.5, 0, 0]    # y(0) [m (, rad)], task axes; default 0
        velocity = [0, 0, 0]      # ẏ(0) [m/s (, rad/s)]; default 0
        gravity = [0, 0, -9.81]   # [m/s²], world; the load w = m g on the task axes
        [load]
        mass = 2.0                # m̂ [kg], the load the team believes it carries
                                  # (default: object.mass; another value is the
                                  # wrong-payload study)
        desired_wrenches = [[...], ...]  # optional [N (, N m)], one per arm: F_d,k by
                                  # hand, constant (instead of θ* / the shares)
        [[arms]]                  # N ≥ 2 entries, exactly one with role = "leader"
        role = "leader"           # "leader" (eq 3) or "follower" (eq 4)
        model = "point"           # "point", "planar2", "panda", "ur5" or a URDF path
        mass = 2.0                # point only: D_k [kg], scalar or SPD matrix
        base = [0, 0, 0]          # arms only: the base position [m]
        yaw = 0.0                 # arms only: the base's turn about world z [rad]
        grasp = [-0.3, 0, 0]      # the grasp point from the object's reference point
                                  # (its centre of mass) [m], object frame
        stiffness = 1000.0        # K_s,k [N/m (, N m/rad)], scalar or SPD matrix
        kp = 100.0                # leader: [N/m]
        kv = 20.0                 # leader: [N s/m]
        target = [0.2, 0, 0]      # leader: x1d [m]
        kf = 0.5                  # follower: eq 4's gain, > −1
        damping = 0.0             # follower, optional: k_d [N s/m]
        initial = [...]           # optional: x_k(0) [m]; default: at its grasp point
        q = [...]                 # arms, optional: q_k(0) [rad]
        ee_frame = "..."          # URDF only; locked_joints likewise
        null_damping = 1.0        # [N m s/rad] for a redundant arm's self-motion
        # [solver] and [certificate] as for two arms
    """

    engine: Annotated[Literal["paper"], field('"paper"')]
    duration: Annotated[Positive, field("a number [s]")]
    control_dt: Annotated[Positive, field("a number [s]")]
    name: Annotated[str | None, field("a string")] = None
    description: Annotated[str | None, field("a string")] = None
    dof: Annotated[Dof | None, field("an integer")] = None
    axes: Annotated[
        list[Literal["x", "y", "z", "rx", "ry", "rz"]] | None,
        field('a list of axes, e.g. ["x", "z"]'),
    ] = None
    unproven: Annotated[bool, field("true or false")] = False
    wall_budget: Annotated[Positive, field("a number [s]")] = 600.0
    object: ObjectSection
    load: LoadModelSection = LoadModelSection()
    arms: Annotated[list[TeamArmSection], field("a list of [[arms]] tables")]
    solver: SolverSection = SolverSection()
    certificate: CertificateSection = CertificateSection()

    @property
    def is_point(self) -> bool:
        """Every arm is a point of eq 2."""
        return all(arm.model == "point" for arm in self.arms)


def paper_schema(data: dict[str, Any]) -> type[Scenario] | type[TeamScenario]:
    """The schema of a ``paper`` file: :class:`TeamScenario` when ``arms`` is a list of
    tables (``[[arms]]``), else the two-arm :class:`Scenario` of today."""
    return TeamScenario if isinstance(data.get("arms"), list) else Scenario
