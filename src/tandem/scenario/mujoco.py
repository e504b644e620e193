"""Scenario files for the ``mujoco`` engine: two real arms carry a real object.

The schema only (validated data, no engine objects; each value's shape and range is
declared on its field, :mod:`tandem.scenario.base`); :mod:`tandem.sim.mujoco.setup`
builds the run from it and checks what needs more than one value or a built model.
Every key, with its unit::

    engine = "mujoco"
    duration = 12.0             # [s]
    control_dt = 0.001          # [s] the controller's period (and the log's)
    physics_dt = 0.001          # [s] MuJoCo's step; control_dt must be a multiple of it
    video = true                # render an MP4 (GIF without an encoder) of the run
    wall_budget = 600.0         # [s] stop (results marked incomplete) after this long

    [object]
    shape = "box"               # "box" (a beam is a long box), "cylinder" (axis x) or
                                # "triangle" (an equilateral plate, x–y plane, a vertex on +x)
    size = [0.6, 0.05, 0.05]    # box: full extents [m]; cylinder: [radius, length] [m];
                                # triangle: [side, thickness] [m]
    mass = 2.0                  # [kg], grippers included
    inertia = [...]             # optional: principal moments about the COM [kg m²]
                                # (default: a uniform solid of the shape)
    position = [0.6, 0.0, 0.45] # [m] the COM at the start, object axes world-aligned
    mesh = "beam.stl"           # optional: a mesh file drawn instead of the shape

    [[arms]]                    # two entries: the leader first, then the follower
    model = "panda"             # "panda", "ur5" or a URDF path (then ee_frame = "...")
    base = [0.0, 0.0, 0.0]      # [m] in the world
    yaw = 0.0                   # [rad] about world z
    grasp = [-0.3, 0.0, 0.0]    # [m] the grasp point in the object frame
    grasp_rpy = [π, 0, 0]       # optional [rad]: the end-effector's orientation in the
                                # object frame (default: its orientation at the model's
                                # ready pose, turned by yaw)
    armature = 0.1              # [kg m²] per joint, in the scene and in the model
    damping = 0.5               # [N m s/rad] joint damping of the plant

    [sensor]                    # every wrist's compliance (its force/torque sensor)
    stiffness = 5000.0          # k_s [N/m]
    torsional_stiffness = 100.0 # k_r [N m/rad]
    damping = 20.0              # [N s/m]
    torsional_damping = 0.5     # [N m s/rad]
                                # the sensor as it is (tandem.sim.mujoco.sensors; all off
                                # by default, the reading MuJoCo's own, one step old):
    noise_force = 0.0           # [N rms] white noise per force axis
    noise_moment = 0.0          # [N m rms] per moment axis
    bias = [0, 0, 0, 0, 0, 0]   # [N, N m] a constant offset, sensor frame
    drift_force = 0.0           # [N/√s] the bias's random walk per force axis
    drift_moment = 0.0          # [N m/√s] per moment axis
    latency = 1                 # [physics steps] the reading's age, whole, 1 to 1000
                                # (1: MuJoCo's own, the state before the last step)
    saturation_force = 1e3      # optional [N] the range per force axis (default: none)
    saturation_moment = 1e2     # optional [N m] per moment axis (default: none)
    seed = 0                    # the noise's and drift's draw
                                # the controller's side (tandem.control.wrist_filter):
    filter_cutoff = 50.0        # optional [Hz] a first-order low-pass (default: none)
    bias_estimate_time = 0.0    # [s] average this long before path.close_time, subtract
                                # after (less the gripper's own weight); 0: no estimate

    [actuators]                 # optional: the motors as a real arm's
    torque_rate_limit = 1000.0  # optional [N m/s] per joint (the Panda's; default: none)

    [calibration]               # optional: what the controller measures before the grasp
    torque_offset_time = 0.0    # [s] average each arm's τ − G(q) this long before
                                # path.close_time, add it after (tandem.control.
                                # torque_offset); 0: off

    [leader]                    # eq 3 (also the PD of both arms while positioning)
    kp = 2000.0                 # [N/m]
    kp_rot = 100.0              # [N m/rad]
    kv = 200.0                  # [N s/m]
    kv_rot = 10.0               # [N m s/rad]

    [follower]
    kf = 0.5                    # eq 4's force gain, > −1
    damping = 200.0             # [N s/m] on each follower's twist less the reference's
    torsional_damping = 4.0     # [N m s/rad] (not in the paper: it damps the swing)

    [feedforward]               # optional: what the carry adds to eqs 3, 4 in motion
    enabled = true              # false: the laws are eqs 3 and 4 exactly
    blend_force_rate = 30.0     # [N/s] F_d's blend from the hold's reading to the split
    blend_moment_rate = 4.0     # [N m/s] (both capped by [tracking]'s per-step jumps)
    blend_pose_time = 0.2       # [s] the leader's target joins the path from its hold

    [tracking]                  # optional: the verdict's tolerances in motion
    settle_time = 0.5           # [s] not counted after the carry's start and the hold's
    follower_force = 1.0        # [N] and follower_force_fraction = 0.05 of its share
    follower_moment = 0.1       # [N m]
    internal_force = 1.0        # [N] true internal wrench against the plan, per grasp
    internal_moment = 0.1       # [N m]
    path = 0.002                # [m] the object's centre of mass against its path
    jump_force = 0.05           # [N] the held wrench's change in one control step
    jump_moment = 0.005         # [N m]

    [load]
    internal_wrench = [0, 0, 0, 0, 0, 0]  # F_i [N, N m], arm 1's, at its grasp (eq 31)
    distribution = "paper"      # "paper": eq 31/37 with the fixed F_i; "constrained":
                                # the energy-optimal split inside the friction cones and
                                # the torque limits (two arms, friction grasps only)
    friction_margin = 0.2       # [-] 0 to 0.9: the least margin the constrained split keeps

    [grasp]                     # optional: how the grippers hold (tandem.sim.mujoco.pads)
    kind = "weld"               # "weld" (rigid once closed) or "friction" (two pads per
                                # gripper squeeze the box's y faces; box objects only)
    friction = 0.5              # μ, 0.01 to 10 (friction grasps)
    grip = 20.0                 # [N] 0.1 to 1e4: the force on each pad (sum 2 grip)
    pad_size = 0.02             # [m] 1e-3 to 0.2: each square pad's side
    torsional_friction = 0.001  # [m] 0 to 0.1: MuJoCo's torsional coefficient
    condim = 4                  # MuJoCo's contact dimension: 3, 4 or 6
    cone = "elliptic"           # MuJoCo's friction cone: "elliptic" or "pyramidal"

    [path]                      # the object's COM, after the grasp
    displacements = [[0, 0, 0.2], [0, 0.3, 0.2]]  # cumulative from the start [m]
    durations = [2.0, 4.0]      # [s], one per displacement (minimum jerk)
    approach_time = 1.5         # [s] the arms move into the grasp
    close_time = 2.0            # [s] the grippers close, the fixture lets go
    identify_time = 1.0         # [s] both arms hold still: the load is identified
    approach_height = 0.15      # [m] the arms start this far above their grasps

    [model_error]               # optional: the controller's model is not the plant
    seed = 0                    # the draw of the errors below (logged in the summary)
    link_mass = 0.0             # each link's mass (and inertia) × (1 ± this), sign drawn
    link_com = 0.0              # each link's centre of mass moved by this × its distance
                                # from the link's origin, in a drawn direction
    armature = 0.0              # each joint's armature × (1 ± this), sign drawn
    joint_viscous = 0.0         # [N m s/rad] viscous friction of the plant's joints only
    joint_coulomb = 0.0         # [N m] Coulomb friction of the plant's joints only
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from tandem.scenario.base import (
    Angle,
    Finite,
    NonNegative,
    Positive,
    Positive3,
    ScenarioFile,
    Section,
    Vector3,
    Vector6,
    field,
)

__all__ = ["MujocoArm", "MujocoScenario"]

Size = Annotated[list[Positive], Field(min_length=2, max_length=3)]
"""An object's extents: 3 for a box, 2 for a cylinder or a triangle (the engine matches
them to the shape)."""

Reading = Annotated[float, Field(ge=0.0, le=1e6, allow_inf_nan=False)]
"""A sensor's noise or drift intensity, from 0 (off) to 1e6 (far beyond any sensor)."""
Range = Annotated[float, Field(ge=1e-6, le=1e6, allow_inf_nan=False)]
"""A sensor's saturation range or a motor's rate limit, from 1e-6 to 1e6."""
Bias = Annotated[
    list[Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]],
    Field(min_length=6, max_length=6),
]
"""A sensor's constant offset, 6 numbers from −1e6 to 1e6 [N, N m]."""


class ObjectSection(Section):
    """``[object]``: the carried body."""

    shape: Annotated[
        Literal["box", "cylinder", "triangle"], field('"box", "cylinder" or "triangle"')
    ] = "box"
    size: Annotated[Size, field("a list of 2 or 3 numbers [m]")]
    mass: Annotated[Positive, field("a number [kg]")]
    inertia: Annotated[Positive3 | None, field("a list of 3 numbers [kg m²]")] = None
    position: Annotated[Vector3, field("a list of 3 numbers [m]")]
    mesh: Annotated[str | None, field("a mesh file path")] = None


class MujocoArm(Section):
    """One ``[[arms]]`` entry."""

    model: Annotated[str, field('"panda", "ur5" or a URDF path')] = "panda"
    ee_frame: Annotated[str | None, field("a frame name")] = None
    base: Annotated[Vector3, field("a list of 3 numbers [m]")]
    yaw: Annotated[Angle, field("a number [rad]")] = 0.0
    grasp: Annotated[Vector3, field("a list of 3 numbers [m]")]
    grasp_rpy: Annotated[
        Annotated[list[Angle], Field(min_length=3, max_length=3)] | None,
        field("a list of 3 numbers [rad]"),
    ] = None
    armature: Annotated[NonNegative, field("a number [kg m²]")] = 0.1
    damping: Annotated[NonNegative, field("a number [N m s/rad]")] = 0.5


class SensorSection(Section):
    """``[sensor]``: each wrist's compliance, the sensor as it is (noise, bias, drift,
    latency, saturation: :mod:`tandem.sim.mujoco.sensors`; all off by default) and what
    the controller does about it (:mod:`tandem.control.wrist_filter`)."""

    stiffness: Annotated[Positive, field("a number [N/m]")] = 5000.0
    torsional_stiffness: Annotated[Positive, field("a number [N m/rad]")] = 100.0
    damping: Annotated[NonNegative, field("a number [N s/m]")] = 20.0
    torsional_damping: Annotated[NonNegative, field("a number [N m s/rad]")] = 0.5
    noise_force: Annotated[Reading, field("a number from 0 to 1e6 [N rms]")] = 0.0
    noise_moment: Annotated[Reading, field("a number from 0 to 1e6 [N m rms]")] = 0.0
    bias: Annotated[Bias, field("a list of 6 numbers from -1e6 to 1e6 [N, N m]")] = [0.0] * 6
    drift_force: Annotated[Reading, field("a number from 0 to 1e6 [N/√s]")] = 0.0
    drift_moment: Annotated[Reading, field("a number from 0 to 1e6 [N m/√s]")] = 0.0
    latency: Annotated[
        int, Field(ge=1, le=1000), field("a whole number of physics steps from 1 to 1000")
    ] = 1
    saturation_force: Annotated[Range | None, field("a number from 1e-6 to 1e6 [N]")] = None
    saturation_moment: Annotated[Range | None, field("a number from 1e-6 to 1e6 [N m]")] = None
    seed: Annotated[int, Field(ge=0, le=2**63 - 1), field("a whole number ≥ 0")] = 0
    filter_cutoff: Annotated[Positive | None, field("a number > 0 [Hz]")] = None
    bias_estimate_time: Annotated[NonNegative, field("a number ≥ 0 [s]")] = 0.0

    @property
    def ideal(self) -> bool:
        """Whether the reading is MuJoCo's own (no noise, bias, drift, extra latency nor
        saturation)."""
        return not (
            self.noise_force or self.noise_moment or any(self.bias) or self.drift_force
            or self.drift_moment or self.latency != 1 or self.saturation_force is not None
            or self.saturation_moment is not None
        )  # fmt: skip


class CalibrationSection(Section):
    """``[calibration]``: the joint-torque offset the controller measures at rest before
    the grasp closes (:mod:`tandem.control.torque_offset`; 0: off)."""

    torque_offset_time: Annotated[NonNegative, field("a number ≥ 0 [s]")] = 0.0


class ActuatorSection(Section):
    """``[actuators]``: the motors' torque-rate limit (:mod:`tandem.sim.mujoco.actuators`;
    the effort limits are always the arm model's)."""

    torque_rate_limit: Annotated[Range | None, field("a number from 1e-6 to 1e6 [N m/s]")] = None


class LeaderSection(Section):
    """``[leader]``: eq 3's gains in 6-D."""

    kp: Annotated[Positive, field("a number [N/m]")] = 2000.0
    kp_rot: Annotated[Positive, field("a number [N m/rad]")] = 100.0
    kv: Annotated[Positive, field("a number [N s/m]")] = 200.0
    kv_rot: Annotated[Positive, field("a number [N m s/rad]")] = 10.0


class FollowerSection(Section):
    """``[follower]``: eq 4's gain, and the followers' damping on their twist relative to
    the reference (not in the paper: it damps the object's swing while it moves). A key
    left out takes the carry controller's own default (:class:`~tandem.control.CarryGains`)."""

    kf: Annotated[Finite, field("a number > -1")] = 0.5
    damping: Annotated[NonNegative | None, field("a number [N s/m]")] = None
    torsional_damping: Annotated[NonNegative | None, field("a number [N m s/rad]")] = None


class FeedforwardSection(Section):
    """``[feedforward]``: what the carry adds to eqs 3 and 4 while the object moves (off:
    the laws are eqs 3 and 4 exactly). A key left out takes the carry controller's own
    default (:class:`~tandem.control.CarryGains`)."""

    enabled: Annotated[bool | None, field("true or false")] = None
    blend_force_rate: Annotated[Positive | None, field("a number [N/s]")] = None
    blend_moment_rate: Annotated[Positive | None, field("a number [N m/s]")] = None
    blend_pose_time: Annotated[NonNegative | None, field("a number [s]")] = None


class TrackingSection(Section):
    """``[tracking]``: the carry's tolerances in motion, which its verdict requires at
    every control step of the carry after ``settle_time`` at each phase switch."""

    settle_time: Annotated[NonNegative, field("a number [s]")] = 0.5
    follower_force: Annotated[NonNegative, field("a number [N]")] = 1.0
    follower_force_fraction: Annotated[NonNegative, field("a number [-]")] = 0.05
    follower_moment: Annotated[NonNegative, field("a number [N m]")] = 0.1
    internal_force: Annotated[NonNegative, field("a number [N]")] = 1.0
    internal_moment: Annotated[NonNegative, field("a number [N m]")] = 0.1
    path: Annotated[NonNegative, field("a number [m]")] = 2e-3
    jump_force: Annotated[NonNegative, field("a number [N]")] = 0.05
    jump_moment: Annotated[NonNegative, field("a number [N m]")] = 0.005


class LoadSection(Section):
    """``[load]``: the internal wrench of eq 31, and which split the carry takes."""

    internal_wrench: Annotated[Vector6, field("a list of 6 numbers [N, N m]")] = [0.0] * 6
    distribution: Annotated[Literal["paper", "constrained"], field('"paper" or "constrained"')] = (
        "paper"
    )
    friction_margin: Annotated[
        float, Field(ge=0.0, le=0.9, allow_inf_nan=False), field("a number from 0 to 0.9")
    ] = 0.2


class GraspSection(Section):
    """``[grasp]``: a weld, or friction pads with a commanded grip
    (:class:`~tandem.sim.mujoco.parts.Pads`; the keys but ``kind`` apply to friction)."""

    kind: Annotated[Literal["weld", "friction"], field('"weld" or "friction"')] = "weld"
    friction: Annotated[
        float, Field(ge=0.01, le=10.0, allow_inf_nan=False), field("a number from 0.01 to 10")
    ] = 0.5
    grip: Annotated[
        float, Field(ge=0.1, le=1e4, allow_inf_nan=False), field("a number from 0.1 to 1e4 [N]")
    ] = 20.0
    pad_size: Annotated[
        float, Field(ge=1e-3, le=0.2, allow_inf_nan=False), field("a number from 1e-3 to 0.2 [m]")
    ] = 0.02
    torsional_friction: Annotated[
        float, Field(ge=0.0, le=0.1, allow_inf_nan=False), field("a number from 0 to 0.1 [m]")
    ] = 0.001
    condim: Annotated[Literal[3, 4, 6], field("3, 4 or 6")] = 4
    cone: Annotated[Literal["elliptic", "pyramidal"], field('"elliptic" or "pyramidal"')] = (
        "elliptic"
    )


class PathSection(Section):
    """``[path]``: the task's timing and the object's path."""

    displacements: Annotated[
        Annotated[list[Vector3], Field(min_length=1)],
        field("a list of [x, y, z] displacements [m]"),
    ]
    durations: Annotated[
        Annotated[list[Positive], Field(min_length=1)], field("a list of numbers [s]")
    ]
    approach_time: Annotated[Positive, field("a number [s]")] = 1.5
    close_time: Annotated[Positive, field("a number [s]")] = 2.0
    identify_time: Annotated[Positive, field("a number [s]")] = 1.0
    approach_height: Annotated[NonNegative, field("a number [m]")] = 0.15


Fraction = Annotated[float, Field(ge=0.0, le=0.9, allow_inf_nan=False)]
"""A relative error of a model parameter, from 0 to 0.9 (90 %)."""


class ModelErrorSection(Section):
    """``[model_error]``: how the controller's model differs from the plant (all 0: the
    controller's model is the plant's, as it is without the table)."""

    seed: Annotated[int, Field(ge=0, le=2**63 - 1), field("a whole number ≥ 0")] = 0
    link_mass: Annotated[Fraction, field("a fraction from 0 to 0.9")] = 0.0
    link_com: Annotated[Fraction, field("a fraction from 0 to 0.9")] = 0.0
    armature: Annotated[Fraction, field("a fraction from 0 to 0.9")] = 0.0
    joint_viscous: Annotated[NonNegative, field("a number [N m s/rad]")] = 0.0
    joint_coulomb: Annotated[NonNegative, field("a number [N m]")] = 0.0

    @property
    def in_model(self) -> bool:
        """Whether the controller's model is off (mass, centre of mass or armature)."""
        return bool(self.link_mass or self.link_com or self.armature)


class MujocoScenario(ScenarioFile):
    """A parsed ``engine = "mujoco"`` scenario (see the module docstring for the keys)."""

    engine: Annotated[Literal["mujoco"], field('"mujoco"')]
    name: Annotated[str | None, field("a string")] = None
    description: Annotated[str | None, field("a string")] = None
    duration: Annotated[Positive, field("a number [s]")]
    control_dt: Annotated[Positive, field("a number [s]")] = 0.001
    physics_dt: Annotated[Positive, field("a number [s]")] = 0.001
    video: Annotated[bool, field("true or false")] = True
    wall_budget: Annotated[Positive, field("a number [s]")] = 600.0
    object: ObjectSection
    arms: Annotated[list[MujocoArm], field("two [[arms]] tables")]
    sensor: SensorSection = SensorSection()
    leader: LeaderSection = LeaderSection()
    follower: FollowerSection = FollowerSection()
    load: LoadSection = LoadSection()
    path: PathSection
    model_error: ModelErrorSection = ModelErrorSection()
    feedforward: FeedforwardSection = FeedforwardSection()
    tracking: TrackingSection = TrackingSection()
    grasp: GraspSection = GraspSection()
    actuators: ActuatorSection = ActuatorSection()
    calibration: CalibrationSection = CalibrationSection()

    @property
    def is_point(self) -> bool:
        return False
