"""The MuJoCo plant: what a real cell gives its controller, and what only a monitor sees.

:class:`Plant` owns one ``MjData`` over a :class:`~tandem.sim.mujoco.scene.Scene`. The
controller's side reads joint positions and velocities (:meth:`Plant.joint_state`) and the
wrist sensors (:meth:`Plant.sensor_reading`, in each sensor's own frame, as a real
force/torque sensor reports it). Everything else is privileged and named so:
``true_object_pose``, ``true_object_twist``, and the grasps' true wrenches
(:meth:`Plant.true_grasps`).

One control period is ``substeps`` physics steps with the torques held (zero-order hold).

Timing: MuJoCo computes a step's sensor values and constraint forces from the state at
the *start* of that step, before it integrates. So after :meth:`Plant.step` the wrist
readings, like the welds' constraint forces, belong to the state the controller last
saw: a reading taken at control step k describes step k − 1 (one physics step of sensor
latency, as a real sensor's filter has). :meth:`Plant.true_grasps`, called right after
the step of period k, gives the wrenches *during* period k (its last physics step), the
ones that the torques of period k produced.

Imperfect sensors and motors (off by default): with a
:class:`~tandem.sim.mujoco.sensors.WristSensors` the readings carry noise, bias, drift,
a latency beyond MuJoCo's one physics step and saturation; with a torque-rate limit the
applied torques follow :class:`~tandem.sim.mujoco.actuators.TorqueLimits`.
:attr:`Plant.imperfect` says whether either is on.
"""

from __future__ import annotations

import itertools

import numpy as np

from tandem._checks import FloatArray
from tandem.sim.mujoco.actuators import TorqueLimits
from tandem.sim.mujoco.pads import grasp_corners, pad_truth
from tandem.sim.mujoco.scene import Scene
from tandem.sim.mujoco.sensors import WristSensors

__all__ = ["RAW_WIDTH", "Plant", "grasp_truth", "wrist_rates"]

RAW_WIDTH = 30
"""Numbers per grasp of :meth:`Plant.true_grasps_raw`: the handle's ``cfrc_ext`` (6),
``cfrc_int`` (6), ``xpos`` (3), its tree's ``subtree_com`` (3), and the ``cvel`` (6) of the
handle and of the flange it hangs from (6)."""


def grasp_truth(raw: FloatArray) -> FloatArray:
    """:meth:`Plant.true_grasps`' (…, N, 15) from :meth:`Plant.true_grasps_raw`'s rows
    (…, N, 30): the true grasp wrench (``−cfrc_int`` of the handle, which has no child
    body: the weld's wrench less the handle's own inertial and gravity wrench), the true
    weld wrench (``cfrc_ext``), each moved from the tree's centre of mass to the grasp
    point and turned into ``[force, torque]``, and the grasp point. MuJoCo's ``cfrc_*``
    are ``[torque, force]`` about ``subtree_com[root]``."""
    ext, internal = raw[..., 0:6], raw[..., 6:12]
    points, com = raw[..., 12:15], raw[..., 15:18]
    arm = com - points  # from the grasp point to the centre the torques are about
    out = np.empty((*raw.shape[:-1], 15))
    for source, at, sign in ((internal, 0, -1.0), (ext, 6, 1.0)):
        force = sign * source[..., 3:]
        out[..., at : at + 3] = force
        out[..., at + 3 : at + 6] = sign * source[..., :3] + np.cross(arm, force)
    out[..., 12:15] = points
    return out


def wrist_rates(raw: FloatArray) -> FloatArray:
    """Each wrist's deflection rate δ̇_k (…, N, 6) from :meth:`Plant.true_grasps_raw`'s
    rows (…, N, 30): the handle's twist less its flange's, both at the grasp point (the
    handle's origin), world-aligned ``[v, ω]`` [m/s, rad/s], the rate the wrist's slide and
    ball joints move at, which their dampers act on: privileged. MuJoCo's ``cvel`` is
    ``[ω, v]`` about ``subtree_com[root]``, one point for the handle and its flange."""
    points, com = raw[..., 12:15], raw[..., 15:18]
    relative = raw[..., 18:24] - raw[..., 24:30]
    out = np.empty((*raw.shape[:-1], 6))
    out[..., 3:] = relative[..., :3]
    out[..., :3] = relative[..., 3:] + np.cross(relative[..., :3], points - com)
    return out


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive addresses (a cheaper copy), else the index array."""
    start = int(index[0])
    if np.array_equal(index, np.arange(start, start + index.size)):
        return slice(start, start + index.size)
    return index


class Plant:
    """One run's physics state over a compiled scene.

    Args:
        scene: the compiled scene; the run starts from its keyframe ``initial``.
        sensors: the wrist sensors as they are (None: MuJoCo's ideal values, one physics
            step old).
        torque_rate_limit: the motors' torque-rate limit [N m/s] (None: none), over
            control periods of ``control_dt`` [s].
    """

    def __init__(
        self,
        scene: Scene,
        sensors: WristSensors | None = None,
        torque_rate_limit: float | None = None,
        control_dt: float = 0.0,
    ) -> None:
        import mujoco

        if not isinstance(scene, Scene):  # checked once here, trusted in step()
            from tandem._checks import shown
            from tandem.errors import InputError

            raise InputError(f"scene must be a Scene (build_scene's), got {shown(scene, 60)}")
        self._mj = mujoco
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("initial").id)
        mujoco.mj_forward(self.model, self.data)
        self._ctrl = self.data.ctrl
        self._warnings = self.data.warning.number  # a live view of MuJoCo's counters
        self._bad_state = tuple(
            int(w)
            for w in (
                mujoco.mjtWarning.mjWARN_BADQPOS,
                mujoco.mjtWarning.mjWARN_BADQVEL,
                mujoco.mjtWarning.mjWARN_BADQACC,
            )
        )
        self._qpos_arm = [_as_slice(a) for a in scene.qpos_arm]
        self._dof_arm = [_as_slice(a) for a in scene.dof_arm]
        self._sensor_arm = [_as_slice(a) for a in scene.sensor_arm]
        limits = np.where(
            self.model.jnt_actfrclimited[:, None] > 0,
            self.model.jnt_actfrcrange,
            np.array([-np.inf, np.inf]),
        )
        joint_ids = [self.model.dof_jntid[dofs] for dofs in scene.dof_arm]
        self._effort_low = np.concatenate([limits[ids, 0] for ids in joint_ids])
        self._effort_high = np.concatenate([limits[ids, 1] for ids in joint_ids])
        ends = np.cumsum([0] + [len(ids) for ids in joint_ids]).tolist()
        self._arm_parts = [slice(a, b) for a, b in itertools.pairwise(ends)]
        self.effort_limits = (self._effort_low, self._effort_high)
        """Every joint's effort range, all arms in order [N m] (±inf: none)."""
        self._limits = None
        if torque_rate_limit is not None:
            self._limits = TorqueLimits(
                self._effort_low, self._effort_high, torque_rate_limit, control_dt
            )
        self.sensors = sensors
        self._control_steps = 0  # control periods stepped (the sensors' draw index)
        self._read_at = -1  # the control step of the readings in self._measured
        self._measured = np.zeros((len(scene.sensor_arm), 6))
        self._actuators = _as_slice(np.concatenate(scene.actuator_arm))  # in the arms' order
        self._flat_ctrl = np.empty(ends[-1])
        self._sensordata = self.data.sensordata
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._handles = np.array(scene.handle_body, dtype=np.intp)
        self._handle_roots = np.asarray(self.model.body_rootid[self._handles], dtype=np.intp)
        d = self.data
        self._closed = False  # friction grasps (no weld to read it from)
        self._grip = np.array(scene.grip_actuator, dtype=np.intp)
        self.friction = bool(scene.friction)
        """Whether the grasps are friction pads (:mod:`~tandem.sim.mujoco.pads`)."""
        self._corners = grasp_corners(scene.grasps) if self.friction else np.zeros(0)
        obj = scene.object_body
        self._pad_rows = [  # views of MuJoCo's rows, in true_pads_raw's order
            row
            for pads in scene.pad_bodies
            for row in (*(d.cfrc_ext[b] for b in pads), *(d.xpos[b] for b in pads),
                        *(d.xmat[b] for b in pads), d.xpos[obj], d.xmat[obj])
        ]  # fmt: skip
        flanges = self.model.body_parentid[self._handles].tolist()
        self._raw_rows = [  # views of MuJoCo's own rows, in true_grasps_raw's order
            row
            for h, root, flange in zip(
                self._handles.tolist(), self._handle_roots.tolist(), flanges, strict=True
            )
            for row in (
                d.cfrc_ext[h],
                d.cfrc_int[h],
                d.xpos[h],
                d.subtree_com[root],
                d.cvel[h],
                d.cvel[flange],
            )
        ]
        if sensors is not None and sensors.latency > 1:  # the history before t = 0
            sensors.record(self.true_readings())

    @property
    def imperfect(self) -> bool:
        """Whether the sensors or the motors are not ideal (a stage of
        :mod:`~tandem.sim.mujoco.sensors` or :mod:`~tandem.sim.mujoco.actuators` is on)."""
        return self.sensors is not None or self._limits is not None

    @property
    def time(self) -> float:
        """The physics time [s]."""
        return float(self.data.time)

    def joint_state(self, k: int) -> tuple[FloatArray, FloatArray]:
        """Arm k's ``(q, q̇)`` [rad, rad/s]: what its encoders read."""
        return self._qpos[self._qpos_arm[k]].copy(), self._qvel[self._dof_arm[k]].copy()

    def sensor_reading(self, k: int) -> FloatArray:
        """Arm k's wrist sensor, ``[force, torque]`` in the sensor frame [N, N m].

        MuJoCo's force/torque sensor reports what the flange applies to the handle (the
        gripper side); the wrench the object exerts on the end-effector is its negative.
        With :attr:`sensors`, the reading as that sensor gives it
        (:mod:`tandem.sim.mujoco.sensors`), the same for every call within a period.
        """
        if self.sensors is None:
            return self._sensordata[self._sensor_arm[k]].copy()
        if self._read_at != self._control_steps:
            self._measured = self.sensors.measured(
                self._control_steps, self.sensors.delayed(self.true_readings())
            )
            self._read_at = self._control_steps
        return self._measured[k].copy()

    def true_readings(self) -> FloatArray:
        """Every wrist's ideal reading now (N, 6), MuJoCo's own values (one physics step
        old): privileged when the sensors are not ideal."""
        return np.stack([self._sensordata[index] for index in self._sensor_arm])

    def close_grasp(self) -> None:
        """The grippers close (the grasp welds turn on; friction grasps: the pads squeeze
        with the commanded grip, :meth:`set_grip`) and the fixture lets go."""
        eq_active = self.data.eq_active
        for index in self.scene.grasp_eq:
            eq_active[index] = 1
        eq_active[self.scene.fixture_eq] = 0
        self._closed = True

    @property
    def grasp_closed(self) -> bool:
        if self.friction:
            return self._closed
        return bool(self.data.eq_active[self.scene.grasp_eq[0]])

    def set_grip(self, grip: FloatArray) -> None:
        """Friction grasps: each gripper's grip command [N] (``ctrl`` of its motor
        ``arm{k}/tandem_grip``; negative holds the pads open), held until changed."""
        self._ctrl[self._grip] = grip

    def applied(self, torques: list[FloatArray]) -> list[FloatArray]:
        """The torques [N m] the arms' motors apply for a command (one array per arm):
        clipped to the joints' effort limits (the URDF's, which MuJoCo enforces as
        actuator force ranges) and, with a torque-rate limit, to it
        (:class:`~tandem.sim.mujoco.actuators.TorqueLimits`)."""
        flat = np.concatenate(torques)
        if self._limits is not None:
            self._limits.apply(flat)
            return [flat[part] for part in self._arm_parts]
        np.maximum(flat, self._effort_low, out=flat)
        np.minimum(flat, self._effort_high, out=flat)
        return [flat[part] for part in self._arm_parts]

    def step(self, torques: list[FloatArray], substeps: int) -> None:
        """Hold the joint torques [N m] (within the effort limits, see :meth:`applied`)
        for ``substeps`` physics steps."""
        np.concatenate(torques, out=self._flat_ctrl)
        self._ctrl[self._actuators] = self._flat_ctrl
        self._control_steps += 1
        sensors = self.sensors
        if sensors is None or sensors.latency == 1:
            self._mj.mj_step(self.model, self.data, nstep=substeps)
            return
        for _ in range(substeps):  # the latency's ring holds every physics step's values
            self._mj.mj_step(self.model, self.data)
            sensors.record(self.true_readings())

    def fast_path_supported(self) -> bool:
        """Whether the loop's C path (:mod:`tandem.sim.mujoco.fastloop`) may stand in for
        this plant's stages: it implements the ideal plant only (the encoders and wrist
        sensors read as MuJoCo has them, the torques clipped to the effort limits and held
        for the substeps, the grip motors held at their command, welds or friction
        grasps). A stage that changes :meth:`joint_state`, :meth:`sensor_reading`,
        :meth:`applied`, :meth:`step`, :meth:`close_grasp`, :meth:`set_grip` or
        :attr:`grasp_closed` must make this False: the loop then runs its reference
        step in Python. Today: not :attr:`imperfect`."""
        return not self.imperfect

    @property
    def bad_state_warnings(self) -> tuple[int, ...]:
        """MuJoCo's warning indices that :meth:`unstable` reads."""
        return self._bad_state

    def unstable(self) -> bool:
        """MuJoCo's own verdict: a non-finite or huge position, velocity or acceleration
        was met (MuJoCo then resets the state and counts a warning)."""
        warnings = self._warnings
        return any(warnings[w] > 0 for w in self._bad_state)

    # --- privileged (monitors and results only) --------------------------------------

    def true_object_position(self) -> FloatArray:
        """The object's true centre-of-mass position in the world [m], at the state the
        plant is in (its free joint's position: the body's origin is the centre of mass of
        the object and its grippers; MuJoCo's ``xpos`` is a physics step older after a
        step): privileged."""
        q = self.scene.qpos_object
        return self._qpos[q : q + 3]

    def true_object_pose(self) -> FloatArray:
        """The object's true pose in the world (4×4): privileged."""
        b = self.scene.object_body
        pose = np.eye(4)
        pose[:3, :3] = self.data.xmat[b].reshape(3, 3)
        pose[:3, 3] = self.data.xpos[b]
        return pose

    def true_object_twist(self) -> FloatArray:
        """The object's true ``[v, ω]`` at its centre of mass, world frame, at the state the
        plant is in (``ω`` turned by ``xmat``, a physics step older: the integrator turned
        the body by ``h ω`` about ``ω`` itself since, which leaves ``ω`` where it was):
        privileged. The sums run in the loop's C path's order, so both log the same bits."""
        dof = self.scene.dof_object
        v = self._qvel[dof : dof + 6]
        turn = self.data.xmat[self.scene.object_body].reshape(3, 3)
        return np.r_[v[:3], turn[:, 0] * v[3] + turn[:, 1] * v[4] + turn[:, 2] * v[5]]

    def true_grasps(self, out: FloatArray) -> None:
        """The grasps' true wrenches and points, from MuJoCo's constraint forces: privileged.

        Writes ``out`` (N, 15), per arm k (:func:`grasp_truth` of :meth:`true_grasps_raw`):

        * ``[0:6]`` the *true grasp wrench*: what the object, its gripper included, exerts
          on end-effector k, world-aligned at the grasp point [N, N m] (the convention's ``F_k``:
          what an ideal sensor without latency would read). It is the weld's wrench below
          plus the gripper's own weight and inertia, ``m_h (g − a_h)`` and
          ``−(I_h ω̇_h + ω_h × I_h ω_h)``: the gripper (the handle, and a friction grasp's
          pads, whose contact wrench takes the weld's place) belongs to the object once
          the grasp is closed, as the scene's masses say;
        * ``[6:12]`` the *true weld wrench*: what the object's body exerts on gripper k
          through the grasp weld ``arm{k}/grasp``, world-aligned at the grasp point [N, N m]
          (MuJoCo's ``cfrc_ext`` of the handle, which holds the weld rows' ``efc_force``
          turned into a body wrench; zero while the weld is off);
        * ``[12:15]`` the grasp point, the handle's origin in the world [m].

        Call it after :meth:`step`: the values are those of the last physics step's start
        (see the module docstring).
        """
        raw = np.empty((len(self._handles), RAW_WIDTH))
        self.true_grasps_raw(raw)
        out[...] = grasp_truth(raw)

    def true_grasps_raw(self, out: FloatArray) -> None:
        """MuJoCo's own rows behind :meth:`true_grasps`, copied into ``out`` (N, 30) for
        :func:`grasp_truth` and :func:`wrist_rates` (a few copies: the loop calls it every
        control period).

        Welds and friction grasps alike: the true grasp wrench is ``−cfrc_int`` of the
        handle, the wrench the gripper (the handle and what hangs from it: a friction
        grasp's pads, their contacts with the object, their weight and inertia) exerts on
        the flange, which is what the wrist sensor on the handle reads. A friction grasp's
        ``cfrc_ext`` of the handle is 0 (there is no weld); its pads' rows are
        :meth:`true_pads_raw`'s."""
        np.concatenate(self._raw_rows, out=out.reshape(-1))

    def true_pads_raw(self, out: FloatArray) -> None:
        """Friction grasps: MuJoCo's rows behind the pads' figures, copied into ``out``
        (N, :data:`~tandem.sim.mujoco.pads.PAD_RAW_WIDTH`) for :meth:`pad_truth`: each
        pad's ``cfrc_ext`` (the object's contacts on it), both pads' and the object's poses.
        Call it after :meth:`step`, as :meth:`true_grasps_raw`: privileged."""
        np.concatenate(self._pad_rows, out=out.reshape(-1))

    def pad_truth(self, raw: FloatArray, truth: FloatArray, closed: FloatArray) -> FloatArray:
        """A run's pads' figures (T, N, :data:`~tandem.sim.mujoco.pads.PAD_WIDTH`) from its
        :meth:`true_pads_raw` rows ``raw`` (T, N, 48), :meth:`true_grasps_raw` rows
        ``truth`` (T, N, 30) and grasp states ``closed`` (T,)
        (:func:`~tandem.sim.mujoco.pads.pad_truth`): per arm the wrench the object exerts
        on end-effector k through its pads' contacts, world-aligned at the grasp point
        [N, N m], the pads' slip on the object since the grasp closed [m], and their total
        normal force [N]: privileged."""
        return pad_truth(raw, truth[..., 12:15], truth[..., 15:18], closed, self._corners)

    def forward(self) -> None:
        """Recompute the derived quantities (sensors, constraint forces) at the current
        state without stepping (``mj_forward``), e.g. for the last row of a run."""
        self._mj.mj_forward(self.model, self.data)

    def state(self) -> FloatArray:
        """The full physics state (``mj_getState``, ``mjSTATE_INTEGRATION``)."""
        spec = self._mj.mjtState.mjSTATE_INTEGRATION
        out = np.empty(self._mj.mj_stateSize(self.model, spec))
        self._mj.mj_getState(self.model, self.data, out, spec)
        return out
