"""The two-link planar arm: the textbook case for the paper's analysis.

The arm moves in the world x–z plane (a vertical plane, so gravity acts on it). Both
joints turn about the world −y axis, so a positive joint angle lifts the arm: with
``q = (q1, q2)`` the tip is at

    x = l1 cos q1 + l2 cos(q1 + q2),    z = l1 sin q1 + l2 sin(q1 + q2)

relative to the base. Each link is a uniform solid cylinder.

======================  =========================  ======
parameter               value                      unit
======================  =========================  ======
link lengths l1, l2     0.5, 0.5                   m
link masses m1, m2      1.0, 1.0                   kg
link radius             0.02                       m
centre of mass          mid-link (0.25 m)          m
inertia about y and z   m l² / 12 + m r² / 4       kg m²
inertia about the link  m r² / 2                   kg m²
joint limits            ±π                         rad
velocity limits         10                         rad/s
effort limits           50                         N m
end-effector frame      ``"ee"`` at the tip        –
======================  =========================  ======
"""

from __future__ import annotations

import tempfile
from pathlib import Path

LINK_LENGTH = (0.5, 0.5)  # [m]
LINK_MASS = (1.0, 1.0)  # [kg]
LINK_RADIUS = 0.02  # [m]
JOINT_LIMIT = 3.141592653589793  # [rad]
VELOCITY_LIMIT = 10.0  # [rad/s]
EFFORT_LIMIT = 50.0  # [N m]
EE_FRAME = "ee"
TASK_ROWS = (0, 2)  # the x and z rows of the 6×2 Jacobian


def _link(name: str, length: float, mass: float) -> str:
    r = LINK_RADIUS
    i_perp = mass * length**2 / 12.0 + mass * r**2 / 4.0
    i_axis = mass * r**2 / 2.0
    return f"""
  <link name="{name}">
    <inertial>
      <origin xyz="{length / 2} 0 0" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{i_axis}" ixy="0" ixz="0" iyy="{i_perp}" iyz="0" izz="{i_perp}"/>
    </inertial>
    <collision>
      <origin xyz="{length / 2} 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="{r}" length="{length}"/></geometry>
    </collision>
  </link>"""


def _joint(name: str, parent: str, child: str, x: float) -> str:
    return f"""
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{x} 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="{-JOINT_LIMIT}" upper="{JOINT_LIMIT}"
           velocity="{VELOCITY_LIMIT}" effort="{EFFORT_LIMIT}"/>
  </joint>"""


def urdf_text() -> str:
    """The planar arm's URDF."""
    l1, l2 = LINK_LENGTH
    m1, m2 = LINK_MASS
    return (
        '<?xml version="1.0"?>\n<robot name="planar2">\n  <link name="base"/>'
        + _joint("joint1", "base", "link1", 0.0)
        + _link("link1", l1, m1)
        + _joint("joint2", "link1", "link2", l1)
        + _link("link2", l2, m2)
        + f"""
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="{EE_FRAME}"/>
    <origin xyz="{l2} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="{EE_FRAME}"/>
</robot>
"""
    )


def urdf_path() -> Path:
    """A file holding :func:`urdf_text` (written once into the temp folder)."""
    folder = Path(tempfile.gettempdir()) / "tandem"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "planar2.urdf"
    text = urdf_text()
    if not path.exists() or path.read_text() != text:
        tmp = path.with_suffix(f".{id(text)}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
