"""Write the MJCF arms of the test corpus (tests/data/mjcf/*.xml).

    python scripts/make_mjcf_arms.py          # rewrites tests/data/mjcf/
    python scripts/make_mjcf_arms.py --check  # exits 1 if a file differs from what it writes

Six serial arms written for tdsmc in the style of the MuJoCo Menagerie's arm models (not copied
from any of them): default classes with ``childclass``, joint ``armature`` / ``damping`` /
``frictionloss`` in the classes, ``<inertial>`` with ``fullinertia`` (or ``diaginertia`` and a
``quat``), servo actuators (``position`` with ``kp``/``kv``, ``general`` with an affine bias),
``motor`` actuators with ``gear``, ``velocity`` actuators, joint ``actuatorfrcrange``, a fixed
tendon with stiffness, an equality constraint, gravity compensation, sensors and a ``home``
keyframe with ``ctrl``; capsule and box geoms only (no meshes). The geometry and inertial
parameters are made up, of the size of real arms of each kind: each body's inertia is that of a
solid box of its mass about its centre of mass, its principal axes turned by a fixed rotation,
so every inertia is physically possible. The numbers are rounded to 6 significant digits as
written.

Everything the MuJoCo plant removes (actuators, tendons, equality constraints, sensors,
keyframes, gravity compensation) is in some file, so that the tests see each removal.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "mjcf"


def _g(x: float) -> str:
    return f"{float(x):.6g}"


def _v(xs) -> str:
    return " ".join(_g(x) for x in xs)


def _rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def box_inertia(mass: float, dims, turn=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """Inertia about the centre of a solid box ``dims`` (m) of ``mass`` (kg), its axes turned
    by ``turn = (axis x, y, z, angle rad)``."""
    a, b, c = dims
    d = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = _rot(turn[:3], turn[3])
    return R @ np.diag(d) @ R.T


def fullinertia(I) -> str:
    return _v([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


@dataclass
class Link:
    name: str
    pos: tuple  # body position in the parent body (m)
    quat: tuple | None  # body orientation in the parent (w x y z), None: identity
    joint: str
    mass: float
    com: tuple
    dims: tuple  # box whose inertia the body has (m)
    turn: tuple = (1.0, 0.0, 0.0, 0.0)
    axis: str | None = None  # None: the class default
    jtype: str | None = None  # None: hinge (or the class default)
    range: tuple | None = None  # None: the class default
    cls: str | None = None
    extra: str = ""  # more joint attributes
    diag: bool = False  # diaginertia + quat instead of fullinertia
    gravcomp: bool = False
    geom: str = ""


@dataclass
class Arm:
    name: str
    comment: str
    compiler: str
    option: str
    defaults: str
    links: list
    actuators: str
    extra: str = ""  # tendon, equality, sensor, keyframe sections
    base_mass: float = 4.0
    childclass: str = "arm"
    sites: list = field(default_factory=list)


def _inertial(ln: Link, degrees: bool) -> str:
    I = box_inertia(ln.mass, ln.dims, ln.turn)
    if ln.diag:
        w, V = np.linalg.eigh(I)
        if np.linalg.det(V) < 0:
            V[:, 0] = -V[:, 0]
        q = _mat2quat(V)
        return (f'<inertial mass="{_g(ln.mass)}" pos="{_v(ln.com)}" quat="{_v(q)}" '
                f'diaginertia="{_v(w)}"/>')  # fmt: skip
    return f'<inertial mass="{_g(ln.mass)}" pos="{_v(ln.com)}" fullinertia="{fullinertia(I)}"/>'


def _mat2quat(R) -> np.ndarray:
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return np.array([w, x, y, z])


def render(arm: Arm) -> str:
    degrees = 'angle="degree"' in arm.compiler
    out = [f'<mujoco model="{arm.name}">', f"  <!-- {arm.comment} -->", f"  {arm.compiler}",
           f"  {arm.option}", "", "  <default>", arm.defaults.rstrip(), "  </default>", "",
           "  <worldbody>",
           f'    <body name="base" childclass="{arm.childclass}">',
           f'      <inertial mass="{_g(arm.base_mass)}" pos="0 0 0.05" diaginertia="0.01 0.01 0.008"/>',
           '      <geom class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>']  # fmt: skip
    indent = "      "
    for ln in arm.links:
        attrs = f'name="{ln.name}" pos="{_v(ln.pos)}"'
        if ln.quat is not None:
            attrs += f' quat="{_v(ln.quat)}"'
        if ln.gravcomp:
            attrs += ' gravcomp="1"'
        if ln.cls:
            attrs += f' childclass="{ln.cls}"'
        out.append(f"{indent}<body {attrs}>")
        indent += "  "
        out.append(indent + _inertial(ln, degrees))
        j = f'name="{ln.joint}"'
        if ln.jtype:
            j += f' type="{ln.jtype}"'
        if ln.axis:
            j += f' axis="{ln.axis}"'
        if ln.range:
            j += f' range="{_v(ln.range)}"'
        if ln.extra:
            j += " " + ln.extra
        out.append(f"{indent}<joint {j}/>")
        if ln.geom:
            out.append(indent + ln.geom)
        elif np.linalg.norm(ln.com) > 0.02:
            out.append(f'{indent}<geom class="visual" type="capsule" size="0.04" '
                       f'fromto="0 0 0 {_v(ln.com)}"/>')  # fmt: skip
        else:
            out.append(f'{indent}<geom class="visual" type="sphere" size="0.05"/>')
    for s in arm.sites:
        out.append(f"{indent}{s}")
    for _ in arm.links:
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    # actuators take no childclass: each names its class, as in the Menagerie files
    acts = [a if "class=" in a else a.replace(" name=", f' class="{arm.childclass}" name=', 1)
            for a in arm.actuators.rstrip().splitlines()]  # fmt: skip
    out += ["    </body>", "  </worldbody>", "", "  <actuator>", *acts, "  </actuator>"]
    if arm.extra:
        out += ["", arm.extra.rstrip()]
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


HEADER = ("Written for tdsmc's test corpus in the style of the MuJoCo Menagerie arms; made-up "
          "parameters (scripts/make_mjcf_arms.py). BSD-3-Clause, tdsmc developers.")  # fmt: skip
Z = "0 0 1"


def arms() -> list[Arm]:
    r2 = math.sqrt(0.5)
    out = []
    # 1. a 6-joint arm of the UR kind: general affine servos (Menagerie's "size3"/"size1" classes)
    out.append(Arm(
        name="servo6", comment="6-joint shoulder-elbow-wrist arm, affine servo actuators. " + HEADER,
        compiler='<compiler angle="radian" autolimits="true"/>',
        option='<option integrator="implicitfast"/>',
        defaults="""    <default class="arm">
      <joint axis="0 1 0" range="-6.28319 6.28319" armature="0.1" damping="1"/>
      <general gaintype="fixed" biastype="affine" ctrlrange="-6.2831 6.2831" gainprm="2000" biasprm="0 -2000 -400" forcerange="-150 150"/>
      <default class="size3">
        <default class="size3_limited">
          <joint range="-3.1415 3.1415"/>
          <general ctrlrange="-3.1415 3.1415"/>
        </default>
      </default>
      <default class="size1">
        <joint armature="0.02" damping="0.2"/>
        <general gainprm="500" biasprm="0 -500 -100" forcerange="-28 28"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("shoulder_link", (0, 0, 0.163), None, "shoulder_pan", 3.7, (0, 0, 0), (0.12, 0.12, 0.15), axis=Z, cls="size3"),
            Link("upper_arm_link", (0, 0.138, 0), (r2, 0, r2, 0), "shoulder_lift", 8.39, (0, 0, 0.2125), (0.11, 0.11, 0.45), (0, 0, 1, 0.3), cls="size3", range=(-3.1415, 0.0)),
            Link("forearm_link", (0, -0.131, 0.425), None, "elbow", 2.28, (0, 0, 0.196), (0.09, 0.09, 0.4), (1, 1, 0, 0.2), cls="size3_limited"),
            Link("wrist_1_link", (0, 0, 0.392), (r2, 0, r2, 0), "wrist_1", 1.22, (0, 0.127, 0), (0.07, 0.09, 0.07), cls="size1"),
            Link("wrist_2_link", (0, 0.127, 0), None, "wrist_2", 1.22, (0, 0, 0.1), (0.07, 0.07, 0.09), axis=Z, cls="size1"),
            Link("wrist_3_link", (0, 0, 0.1), None, "wrist_3", 0.19, (0, 0.077, 0), (0.06, 0.03, 0.06), (0, 1, 0, 0.4), cls="size1"),
        ],
        actuators="""    <general class="size3" name="shoulder_pan" joint="shoulder_pan"/>
    <general class="size3" name="shoulder_lift" joint="shoulder_lift"/>
    <general class="size3_limited" name="elbow" joint="elbow"/>
    <general class="size1" name="wrist_1" joint="wrist_1"/>
    <general class="size1" name="wrist_2" joint="wrist_2"/>
    <general class="size1" name="wrist_3" joint="wrist_3"/>""",
        extra="""  <sensor>
    <jointpos name="elbow_pos" joint="elbow"/>
    <actuatorfrc name="elbow_torque" actuator="elbow"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 -1.5708 1.5708 -1.5708 -1.5708 0" ctrl="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>""",
        sites=['<site name="attachment_site" pos="0 0.1 0" quat="-1 1 0 0"/>'],
    ))
    # 2. a 7-joint arm of the Panda kind: position servos with kp/kv, joint actuatorfrcrange
    out.append(Arm(
        name="position7", comment="7-joint redundant arm, position actuators (kp, kv). " + HEADER,
        compiler='<compiler angle="radian" autolimits="true"/>',
        option='<option integrator="implicit" timestep="0.002"/>',
        defaults="""    <default class="arm">
      <joint armature="0.1" damping="1" frictionloss="0.1" axis="0 0 1" range="-2.8973 2.8973"/>
      <position kp="4500" kv="450" forcerange="-87 87"/>
      <default class="wrist">
        <joint armature="0.05" actuatorfrcrange="-12 12"/>
        <position kp="2000" kv="200"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("link1", (0, 0, 0.333), None, "joint1", 4.97, (0.004, 0.002, -0.048), (0.12, 0.12, 0.25), (1, 0, 0, 0.1)),
            Link("link2", (0, 0, 0), (r2, -r2, 0, 0), "joint2", 0.65, (-0.003, -0.029, 0.003), (0.1, 0.2, 0.1), (0, 0, 1, 0.5), range=(-1.7628, 1.7628)),
            Link("link3", (0, -0.316, 0), (r2, r2, 0, 0), "joint3", 3.23, (0.027, 0.039, -0.067), (0.1, 0.1, 0.22), (1, 1, 1, 0.4)),
            Link("link4", (0.0825, 0, 0), (r2, r2, 0, 0), "joint4", 3.59, (-0.053, 0.104, 0.027), (0.1, 0.22, 0.1), (1, 0, 1, 0.6), range=(-3.0718, -0.0698)),
            Link("link5", (-0.0825, 0.384, 0), (r2, -r2, 0, 0), "joint5", 1.23, (-0.012, 0.041, -0.038), (0.08, 0.08, 0.2), (0, 1, 1, 0.3), cls="wrist"),
            Link("link6", (0, 0, 0), (r2, r2, 0, 0), "joint6", 1.67, (0.06, -0.014, -0.011), (0.12, 0.07, 0.07), (1, 0, 0, 0.8), cls="wrist", range=(-0.0175, 3.7525)),
            Link("link7", (0.088, 0, 0), (r2, r2, 0, 0), "joint7", 0.74, (0.011, -0.004, 0.062), (0.08, 0.08, 0.12), cls="wrist"),
        ],
        actuators="""    <position name="actuator1" joint="joint1" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator2" joint="joint2" ctrlrange="-1.7628 1.7628"/>
    <position name="actuator3" joint="joint3" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator4" joint="joint4" ctrlrange="-3.0718 -0.0698"/>
    <position class="wrist" name="actuator5" joint="joint5" ctrlrange="-2.8973 2.8973"/>
    <position class="wrist" name="actuator6" joint="joint6" ctrlrange="-0.0175 3.7525"/>
    <position class="wrist" name="actuator7" joint="joint7" ctrlrange="-2.8973 2.8973"/>""",
        extra="""  <keyframe>
    <key name="home" qpos="0 -0.785 0 -2.356 0 1.571 0.785" ctrl="0 -0.785 0 -2.356 0 1.571 0.785"/>
  </keyframe>""",
        sites=['<site name="attachment_site" pos="0 0 0.107"/>'],
    ))
    # 3. a 6-joint industrial arm: motors with gear (torque = gear x ctrl), angles in degrees
    out.append(Arm(
        name="motor6_degrees", comment="6-joint industrial arm, geared motor actuators, angles in degrees, diaginertia + quat. " + HEADER,
        compiler='<compiler angle="degree" autolimits="true"/>',
        option='<option integrator="RK4" timestep="0.001" gravity="0 0 -9.80665"/>',
        defaults="""    <default class="arm">
      <joint axis="0 0 1" armature="0.3" damping="5" range="-170 170"/>
      <motor ctrlrange="-1 1" gear="200"/>
      <default class="wrist">
        <joint armature="0.05" damping="0.5" range="-270 270"/>
        <motor gear="40"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("link1", (0, 0, 0.2), None, "a1", 12.0, (0.02, 0, 0.1), (0.25, 0.2, 0.25), (0, 0, 1, 0.2), diag=True),
            Link("link2", (0.05, 0, 0.15), (r2, r2, 0, 0), "a2", 9.0, (0.25, 0, 0.05), (0.55, 0.14, 0.14), (0, 1, 0, 0.15), diag=True, range=(-10, 170)),
            Link("link3", (0.5, 0, 0), None, "a3", 5.0, (0.08, 0.05, 0), (0.2, 0.2, 0.12), (1, 0, 0, 0.3), diag=True, range=(-150, 50)),
            Link("link4", (0.1, 0.35, 0), (r2, -r2, 0, 0), "a4", 2.5, (0, 0, -0.08), (0.09, 0.09, 0.25), cls="wrist", diag=True),
            Link("link5", (0, 0, 0), (r2, r2, 0, 0), "a5", 1.2, (0, 0.01, 0), (0.08, 0.1, 0.08), cls="wrist", diag=True, range=(-120, 120)),
            Link("link6", (0, 0.09, 0), (r2, -r2, 0, 0), "a6", 0.3, (0, 0, 0.01), (0.07, 0.07, 0.03), cls="wrist", diag=True),
        ],
        actuators="""    <motor name="a1" joint="a1"/>
    <motor name="a2" joint="a2" ctrlrange="-1.2 1.2"/>
    <motor name="a3" joint="a3" ctrlrange="-0.8 0.8"/>
    <motor class="wrist" name="a4" joint="a4"/>
    <motor class="wrist" name="a5" joint="a5"/>
    <motor class="wrist" name="a6" joint="a6" ctrlrange="-0.5 0.5"/>""",
        base_mass=20.0,
        sites=['<site name="flange" pos="0 0 0.03"/>'],
    ))
    # 4. a 5-joint arm with a tendon, an equality constraint and gravity compensation
    out.append(Arm(
        name="tendon5", comment="5-joint arm with a coupling tendon, an equality constraint, joint springs and gravity compensation. " + HEADER,
        compiler='<compiler angle="radian" autolimits="true"/>',
        option='<option integrator="implicitfast"/>',
        defaults="""    <default class="arm">
      <joint axis="0 1 0" armature="0.02" damping="0.5" range="-2.6 2.6"/>
      <position kp="300" kv="30" forcerange="-40 40"/>
      <default class="small">
        <joint armature="0.005" damping="0.1"/>
        <position kp="50" kv="5" forcerange="-8 8"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("waist", (0, 0, 0.08), None, "waist", 1.1, (0, 0, 0.03), (0.1, 0.1, 0.08), (1, 0, 0, 0.3), axis=Z, gravcomp=True),
            Link("upper_arm", (0, 0, 0.04), None, "shoulder", 1.5, (0.01, 0, 0.15), (0.07, 0.07, 0.32), (0, 0, 1, 0.7), gravcomp=True, range=(-1.9, 1.9), extra='stiffness="2" springref="0.2"'),
            Link("forearm", (0.05, 0, 0.3), None, "elbow", 0.9, (0.13, 0, 0), (0.28, 0.06, 0.06), (1, 0, 0, 0.2), range=(-2.2, 1.6)),
            Link("wrist", (0.28, 0, 0), None, "wrist_angle", 0.4, (0.04, 0, 0), (0.08, 0.05, 0.05), cls="small", range=(-1.8, 2.1)),
            Link("gripper_link", (0.07, 0, 0), None, "wrist_rotate", 0.3, (0.03, 0, 0), (0.06, 0.08, 0.04), (0, 1, 0, 0.5), axis="1 0 0", cls="small"),
        ],
        actuators="""    <position name="waist" joint="waist" ctrlrange="-2.6 2.6"/>
    <position name="shoulder" joint="shoulder" ctrlrange="-1.9 1.9"/>
    <position name="elbow" joint="elbow" ctrlrange="-2.2 1.6"/>
    <position class="small" name="wrist_angle" joint="wrist_angle" ctrlrange="-1.8 2.1"/>
    <position class="small" name="wrist_rotate" joint="wrist_rotate" ctrlrange="-2.6 2.6"/>""",
        extra="""  <tendon>
    <fixed name="elbow_wrist" stiffness="5" damping="0.2">
      <joint joint="elbow" coef="1"/>
      <joint joint="wrist_angle" coef="-0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="wrist_follows_elbow" joint1="wrist_rotate" joint2="waist" polycoef="0 0.3 0 0 0"/>
  </equality>

  <sensor>
    <tendonpos name="coupling" tendon="elbow_wrist"/>
  </sensor>""",
        base_mass=1.5,
    ))
    # 5. a SCARA: two hinges, a vertical slide (N, m), a hinge; general actuators
    out.append(Arm(
        name="scara4", comment="4-joint SCARA with a prismatic (slide) joint, general actuators with gain and forcerange. " + HEADER,
        compiler='<compiler angle="radian" autolimits="true"/>',
        option='<option integrator="implicitfast"/>',
        defaults="""    <default class="arm">
      <joint axis="0 0 1" armature="0.05" damping="2"/>
      <general gaintype="fixed" biastype="affine" gainprm="800" biasprm="0 -800 -80"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("arm1", (0, 0, 0.35), None, "j1", 6.0, (0.2, 0, 0), (0.45, 0.12, 0.1), (0, 0, 1, 0.1), range=(-2.5, 2.5), extra='actuatorfrcrange="-80 80"'),
            Link("arm2", (0.4, 0, 0), None, "j2", 3.5, (0.15, 0, 0), (0.35, 0.1, 0.08), (1, 0, 0, 0.2), range=(-2.6, 2.6), extra='actuatorfrcrange="-40 40"'),
            Link("quill", (0.35, 0, 0), None, "j3", 1.2, (0, 0, -0.1), (0.04, 0.04, 0.3), jtype="slide", range=(-0.2, 0.0), extra='actuatorfrcrange="-150 150" armature="0.5"'),
            Link("tool", (0, 0, -0.25), None, "j4", 0.4, (0, 0.01, -0.02), (0.06, 0.06, 0.05), (0, 1, 0, 0.3), range=(-3.1, 3.1), extra='actuatorfrcrange="-6 6" armature="0.01"'),
        ],
        actuators="""    <general name="j1" joint="j1" ctrlrange="-2.5 2.5"/>
    <general name="j2" joint="j2" ctrlrange="-2.6 2.6"/>
    <general name="j3" joint="j3" ctrlrange="-0.2 0" gainprm="5000" biasprm="0 -5000 -500"/>
    <general name="j4" joint="j4" ctrlrange="-3.1 3.1" gainprm="50" biasprm="0 -50 -5"/>""",
        base_mass=15.0,
    ))
    # 6. a 3-joint vertical arm: velocity actuators (kv) and joint actuatorfrcrange
    out.append(Arm(
        name="velocity3", comment="3-joint vertical arm, velocity actuators with forcerange, own gravity and timestep. " + HEADER,
        compiler='<compiler angle="radian" autolimits="true"/>',
        option='<option timestep="0.002" gravity="0 0 -9.80665"/>',
        defaults="""    <default class="arm">
      <joint axis="0 1 0" armature="0.08" damping="0.3" range="-2.8 2.8"/>
      <velocity kv="40" forcerange="-60 60" ctrlrange="-3 3"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>""",
        links=[
            Link("yaw", (0, 0, 0.1), None, "base_yaw", 2.5, (0, 0, 0.05), (0.14, 0.14, 0.12), (1, 0, 0, 0.2), axis=Z, extra='actuatorfrcrange="-30 30"'),
            Link("boom", (0, 0, 0.12), None, "boom_pitch", 3.0, (0.0, 0, 0.22), (0.08, 0.08, 0.46), (0, 0, 1, 0.4), range=(-1.6, 1.6)),
            Link("stick", (0, 0, 0.45), None, "stick_pitch", 1.4, (0.0, 0, 0.18), (0.06, 0.06, 0.38), (1, 0, 0, 0.3), range=(-0.5, 2.6)),
        ],
        actuators="""    <velocity name="base_yaw" joint="base_yaw"/>
    <velocity name="boom_pitch" joint="boom_pitch"/>
    <velocity name="stick_pitch" joint="stick_pitch" forcerange="-35 35"/>""",
        base_mass=6.0,
        sites=['<site name="tip" pos="0 0 0.4"/>'],
    ))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare instead of writing")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    bad = 0
    for arm in arms():
        text = render(arm)
        path = OUT / f"{arm.name}.xml"
        if args.check:
            if not path.is_file() or path.read_text() != text:
                print(f"{path}: differs from what scripts/make_mjcf_arms.py writes")
                bad += 1
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
