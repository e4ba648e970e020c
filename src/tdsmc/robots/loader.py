"""Load a robot by name (``fara_at2``, ``panda``, ``ur5``) or from a URDF / MJCF file.

    robot = tdsmc.load_robot("panda")                 # bundled, finger joints locked
    robot = tdsmc.load_robot("my_arm.urdf", locked_joints=("wrist_3",))
    robot = tdsmc.load_robot("my_arm.xml")            # MJCF, through Pinocchio's MJCF parser

Every robot is a :class:`Robot`: joint names, limits, the Pinocchio model (the reference for its
dynamics), the plain-array :class:`~tdsmc.robots.rbd.RBDModel` the compiled loop uses, and the
dynamics and kinematics as Python methods. The FARA AT2 keeps its closed form
(:mod:`tdsmc.robots.fara_at2`) for dynamics and kinematics; its Pinocchio and RBD models are
built from its exported URDF (:func:`tdsmc.robots.export.to_urdf`).

Supported files: URDF (``.urdf``) and MJCF (``.xml``, ``.mjcf``) describing a fixed-base tree of
revolute, continuous and prismatic joints (fixed joints are merged into their parent body).
Everything is read from local files; nothing is downloaded.

Joint coordinates are the joint angles (rad) / displacements (m), one per joint, also for a
continuous joint (which Pinocchio itself represents by ``(cos q, sin q)``; the conversion is done
here). Gravity is ``(0, 0, -9.81)`` m/s^2 for URDFs (URDF has no gravity element); an MJCF's own
``<option gravity>`` is used.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import rbd as _rbd

#: Folder of the bundled mesh-free URDFs and their licences.
DATA_DIR = Path(__file__).resolve().parent / "data"

URDF_SUFFIXES = (".urdf",)
MJCF_SUFFIXES = (".xml", ".mjcf")


class RobotError(ValueError):
    """A robot description that cannot be loaded; the message names every problem found."""


@dataclass(frozen=True)
class BundledRobot:
    """Registry entry of a robot shipped with tdsmc (a file in :data:`DATA_DIR`)."""

    file: str | None  # file in DATA_DIR (None: closed form)
    locked_joints: tuple[str, ...] = ()
    ee_frame: str | None = None
    description: str = ""
    upstream: str | None = None  # path under example-robot-data's robots/ folder
    upstream_version: str = "6.0.0"
    origin: str = ""
    licence: str = ""
    #: documented home posture, joint name -> rad: the centre of the default task
    #: (:func:`tdsmc.reference.default_joint_task`); None: the middle of each joint's range
    home: tuple[tuple[str, float], ...] | None = None


#: The robots known by name. Adding a robot: put its URDF in ``data/`` and add an entry here.
BUNDLED: dict[str, BundledRobot] = {
    "fara_at2": BundledRobot(
        file=None,
        ee_frame="tool",
        description="SAMSUNG FARA AT2, 3 DOF, the paper's robot (closed form)",
    ),
    "panda": BundledRobot(
        file="panda.urdf",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
        ee_frame="panda_hand_tcp",
        description="Franka Emika Panda, 7 arm joints (finger joints locked closed)",
        upstream="panda_description/urdf/panda.urdf",
        origin="https://github.com/frankaemika/franka_ros (franka_description)",
        licence="Apache-2.0",
        # the "ready" posture: group_state "default" of example-robot-data's panda.srdf (and
        # franka_ros's ready pose); away from the q2 = 0 alignment of joints 1 and 3
        home=(("panda_joint1", 0.0), ("panda_joint2", -0.785398), ("panda_joint3", 0.0),
              ("panda_joint4", -2.35619), ("panda_joint5", 0.0), ("panda_joint6", 1.5707),
              ("panda_joint7", 0.785398)),  # fmt: skip
    ),
    "ur5": BundledRobot(
        file="ur5.urdf",
        ee_frame="tool0",
        description="Universal Robots UR5, 6 DOF",
        upstream="ur_description/urdf/ur5_robot.urdf",
        origin="https://github.com/ros-industrial/universal_robot (ur_description)",
        licence="BSD",
    ),
}


def example_robot_data_dir() -> Path | None:
    """The ``robots`` folder of an installed example-robot-data package, or None."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    d = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return d if d.is_dir() else None


def example_robot_data_urdfs() -> dict[str, Path]:
    """``{stem: path}`` of every URDF in an installed example-robot-data (empty if none).

    These names (e.g. ``"ur10_robot"``, ``"kinova"``) are accepted by :func:`load_robot`;
    the files are read locally (their meshes are never opened).
    """
    d = example_robot_data_dir()
    if d is None:
        return {}
    out: dict[str, Path] = {}
    for p in sorted(d.glob("*/*/*.urdf")):
        out.setdefault(p.stem, p)
    return out


# ------------------------------------------------------------------------------ URDF handling

_STRIP_TAGS = ("visual", "collision", "gazebo", "transmission")


def strip_urdf(text: str, header: str | None = None) -> str:
    """The URDF ``text`` without geometry, Gazebo/transmission elements and comments.

    Links, joints, inertials, limits and dynamics are kept verbatim (attribute strings are not
    reformatted). ``header`` becomes a leading comment.
    """
    root = ET.fromstring(text)
    for tag in _STRIP_TAGS:
        for parent in list(root.iter()):
            for child in list(parent):
                if child.tag == tag:
                    parent.remove(child)
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    head = '<?xml version="1.0"?>\n'
    if header:
        head += f"<!-- {header} -->\n"
    return head + body + "\n"


def _err(problems: list[str]) -> RobotError:
    return RobotError("; ".join(problems))


def _parse_xml(path: Path, what: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        raise RobotError(f"{what} {str(path)!r}: not well-formed XML ({e})") from None


def _check_urdf_tree(root: ET.Element, path: Path) -> None:
    """All structural problems of a URDF at once: joint types, tree shape, missing inertia."""
    where = f"URDF {str(path)!r}"
    problems = []
    if root.tag != "robot":
        raise RobotError(f"{where}: root element <{root.tag}>, expected <robot>")
    links = {}
    for ln in root.findall("link"):
        links[ln.get("name")] = ln
    joints = root.findall("joint")
    child_of = {}  # child link -> joint
    kids: dict[str, list[tuple[str, ET.Element]]] = {}
    for j in joints:
        name = j.get("name")
        jt = j.get("type")
        par = j.find("parent")
        chi = j.find("child")
        if par is None or chi is None:
            problems.append(f"{where}: joint {name!r} lacks <parent> or <child>")
            continue
        p, c = par.get("link"), chi.get("link")
        if jt in ("floating", "planar"):
            problems.append(
                f"{where}: joint {name!r} type = {jt!r}: expected revolute, continuous, prismatic "
                "or fixed (a floating base or planar joint is not supported; tdsmc simulates "
                "fixed-base arms)"
            )
        elif jt not in ("revolute", "continuous", "prismatic", "fixed"):
            problems.append(
                f"{where}: joint {name!r} type = {jt!r}: expected revolute, continuous, prismatic "
                "or fixed"
            )
        for lk in (p, c):
            if lk not in links:
                problems.append(
                    f"{where}: joint {name!r} refers to link {lk!r}, which is not defined"
                )
        if c in child_of:
            problems.append(
                f"{where}: link {c!r} is the child of joints {child_of[c].get('name')!r} and "
                f"{name!r}: a kinematic loop (expected a tree, each link with one parent joint)"
            )
        else:
            child_of[c] = j
        kids.setdefault(p, []).append((c, j))
    roots = [ln for ln in links if ln not in child_of]
    if len(links) and len(roots) != 1:
        if not roots:
            problems.append(
                f"{where}: every link has a parent joint: a kinematic loop, expected a tree"
            )
        else:
            problems.append(
                f"{where}: {len(roots)} root links {roots}: expected one connected tree"
            )
    # cycle detection: walk up from each link
    for ln in links:
        seen = set()
        cur = ln
        while cur in child_of and cur not in seen:
            seen.add(cur)
            cur = child_of[cur].find("parent").get("link")
        if cur in seen:
            problems.append(f"{where}: link {ln!r} is on a kinematic loop (expected a tree)")
            break
    if problems:
        raise _err(problems)

    def group_mass(link: str) -> float:
        """Mass of ``link`` and everything attached to it by fixed joints."""
        m = 0.0
        el = links[link].find("inertial")
        if el is not None and el.find("mass") is not None:
            try:
                m += float(el.find("mass").get("value", "0"))
            except ValueError:
                problems.append(f"{where}: link {link!r} <mass value> is not a number")
        for c, j in kids.get(link, []):
            if j.get("type") == "fixed":
                m += group_mass(c)
        return m

    for j in joints:
        if j.get("type") == "fixed":
            continue
        c = j.find("child").get("link")
        if links[c].find("inertial") is None and not group_mass(c) > 0.0:
            problems.append(
                f"{where}: link {c!r} (moved by joint {j.get('name')!r}) has no <inertial>: "
                "expected a mass and an inertia on every moving link"
            )
        elif not group_mass(c) > 0.0:
            problems.append(
                f"{where}: link {c!r} (moved by joint {j.get('name')!r}) has mass "
                f"{group_mass(c)!r}: expected > 0"
            )
    if problems:
        raise _err(problems)


def _lock_urdf_joints(root: ET.Element, locked: Mapping[str, float]) -> None:
    """Turn each locked joint of a URDF tree into a fixed joint at its locked value (in place).

    The joint's origin is composed with its motion at the locked value, so that the fixed joint
    places the child exactly where the moving joint would.
    """
    for j in root.findall("joint"):
        name = j.get("name")
        if name not in locked:
            continue
        v = float(locked[name])
        org = j.find("origin")
        xyz = np.array([0.0, 0.0, 0.0])
        rpy = np.array([0.0, 0.0, 0.0])
        if org is not None:
            xyz = np.array([float(x) for x in org.get("xyz", "0 0 0").split()])
            rpy = np.array([float(x) for x in org.get("rpy", "0 0 0").split()])
        ax_el = j.find("axis")
        axis = np.array([1.0, 0.0, 0.0])
        if ax_el is not None:
            axis = np.array([float(x) for x in ax_el.get("xyz", "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        R = _rpy_to_matrix(rpy)
        if j.get("type") == "prismatic":
            xyz = xyz + R @ (axis * v)
        else:
            R = R @ _axis_angle(axis, v)
            rpy = _matrix_to_rpy(R)
        j.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for el in j.findall(tag):
                j.remove(el)
        if org is None:
            org = ET.SubElement(j, "origin")
        org.set("xyz", " ".join(repr(float(x)) for x in xyz))
        org.set("rpy", " ".join(repr(float(x)) for x in rpy))


def _rpy_to_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _matrix_to_rpy(R) -> np.ndarray:
    p = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(p)) < 1e-12:  # gimbal lock: put everything in yaw
        return np.array([0.0, p, math.atan2(-R[0, 1], R[1, 1])])
    return np.array([math.atan2(R[2, 1], R[2, 2]), p, math.atan2(R[1, 0], R[0, 0])])


def _axis_angle(a, t) -> np.ndarray:
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(t) * K + (1.0 - math.cos(t)) * (K @ K)


# ---------------------------------------------------------------------------------- the robot


class Robot:
    """A fixed-base serial (tree) arm: limits, dynamics, kinematics.

    Attributes: ``name``, ``n_dof``, ``joint_names``, ``position_lower`` / ``position_upper``
    (rad or m), ``velocity_limit`` (rad/s or m/s), ``effort_limit`` (N·m or N), ``gravity_vector``
    (m/s^2, base frame). A limit the description does not give is ``inf`` (a continuous joint,
    an MJCF joint without ``range``, the FARA AT2's position and velocity limits, which the
    paper does not state). ``ee_frame`` (the frame of :meth:`fk` and :meth:`jacobian`),
    ``locked_joints`` (name -> value of each joint removed from the model), ``source`` (the file
    or the bundled name), ``format`` (``"urdf"``, ``"mjcf"`` or ``"closed_form"``),
    ``pin_model`` (the reduced Pinocchio model), ``rbd`` (its
    :class:`~tdsmc.robots.rbd.RBDModel`, for the compiled loop), ``closed_form`` (the
    :class:`~tdsmc.robots.fara_at2.FaraAT2` for that robot, else None).

    The dynamics methods evaluate Pinocchio (or the FARA AT2's closed form): the reference the
    compiled :mod:`~tdsmc.robots.rbd` functions are tested against. Arguments are checked:
    wrong shapes or non-finite values raise ValueError.
    """

    def __init__(
        self,
        *,
        name: str,
        pin_model,
        source: str,
        fmt: str,
        ee_frame: str,
        locked_joints: Mapping[str, float],
        urdf_text: str | None = None,
        mjcf_path: Path | None = None,
        closed_form=None,
    ) -> None:
        self.name = name
        self.pin_model = pin_model
        self._pin_data = pin_model.createData()
        self.source = source
        self.format = fmt
        self.locked_joints = dict(locked_joints)
        self.closed_form = closed_form
        self._urdf_text = urdf_text
        self._mjcf_path = mjcf_path
        self.rbd = _rbd.from_pinocchio(pin_model, name=name)
        self.n_dof = self.rbd.n_dof
        self.joint_names = self.rbd.joint_names
        self._continuous = []
        lo, hi, vel, eff = [], [], [], []
        for i in range(1, pin_model.njoints):
            j = pin_model.joints[i]
            _, cont = _rbd.joint_kind(j)
            iq, iv = j.idx_q, j.idx_v
            if cont:
                self._continuous.append((i - 1, iq))
                lo.append(-math.inf)
                hi.append(math.inf)
            else:
                lo.append(float(pin_model.lowerPositionLimit[iq]))
                hi.append(float(pin_model.upperPositionLimit[iq]))
            vel.append(float(pin_model.velocityLimit[iv]))
            eff.append(float(pin_model.effortLimit[iv]))
        self._iq = np.array([pin_model.joints[i].idx_q for i in range(1, pin_model.njoints)])
        self.position_lower = _ro(lo)
        self.position_upper = _ro(hi)
        self.velocity_limit = _ro(vel)
        self.effort_limit = _ro(eff)
        self.gravity_vector = _ro(pin_model.gravity.linear)
        if not pin_model.existFrame(ee_frame):
            names = [f.name for f in pin_model.frames]
            raise RobotError(
                f"ee_frame = {ee_frame!r}: no such frame in {source!r}; expected one of "
                f"{names}{_did_you_mean(ee_frame, names)}"
            )
        self.ee_frame = ee_frame
        self._ee_id = pin_model.getFrameId(ee_frame)
        self._check_rank()

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n_dof={self.n_dof}, source={self.source!r})"

    # ------------------------------------------------------------------------- argument checks

    def _vec(self, x, what: str) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != (self.n_dof,):
            raise ValueError(f"{what}: shape {a.shape}, expected ({self.n_dof},) for {self.name}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{what} = {a.tolist()}: expected finite numbers")
        return a

    def pin_q(self, q) -> np.ndarray:
        """Pinocchio's configuration vector for the joint coordinates ``q`` (continuous joints
        become ``(cos q, sin q)``)."""
        q = self._vec(q, "q")
        out = np.zeros(self.pin_model.nq)
        out[self._iq] = q
        for i, iq in self._continuous:
            out[iq] = math.cos(q[i])
            out[iq + 1] = math.sin(q[i])
        return out

    def _check_rank(self) -> None:
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(self.position_lower), self.position_lower, -math.pi)
        hi = np.where(np.isfinite(self.position_upper), self.position_upper, math.pi)
        for q in (np.clip(np.zeros(self.n_dof), lo, hi), rng.uniform(lo, hi)):
            M = self.mass_matrix(q)
            ev = np.linalg.eigvalsh(M)
            tol = 1e-12 * max(1.0, float(np.max(np.abs(ev))))
            if not ev[0] > tol:
                rank = int(np.sum(ev > tol))
                raise RobotError(
                    f"{self.source!r}: mass matrix rank {rank} at q = {q.tolist()}, expected "
                    f"{self.n_dof} (every joint must move some mass or inertia; smallest "
                    f"eigenvalue {ev[0]!r})"
                )

    # -------------------------------------------------------------------------------- dynamics

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia M(q), shape (n, n), symmetric (armature included)."""
        if self.closed_form is not None:
            return self.closed_form.mass_matrix(self._vec(q, "q"))
        import pinocchio as pin

        M = pin.crba(self.pin_model, self._pin_data, self.pin_q(q))
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q, qd) -> np.ndarray:
        """C(q, qd) qd + G(q), shape (n,)."""
        if self.closed_form is not None:
            return self.closed_form.bias(self._vec(q, "q"), self._vec(qd, "qd"))
        import pinocchio as pin

        return pin.nonLinearEffects(
            self.pin_model, self._pin_data, self.pin_q(q), self._vec(qd, "qd")
        ).copy()

    def gravity(self, q) -> np.ndarray:
        """G(q), shape (n,)."""
        if self.closed_form is not None:
            return self.closed_form.gravity(self._vec(q, "q"))
        import pinocchio as pin

        return pin.computeGeneralizedGravity(self.pin_model, self._pin_data, self.pin_q(q)).copy()

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """C(q, qd) with dM/dt - 2C skew-symmetric (Pinocchio's computeCoriolisMatrix)."""
        if self.closed_form is not None:
            return self.closed_form.coriolis_matrix(self._vec(q, "q"), self._vec(qd, "qd"))
        import pinocchio as pin

        return pin.computeCoriolisMatrix(
            self.pin_model, self._pin_data, self.pin_q(q), self._vec(qd, "qd")
        ).copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = M(q) qdd + C(q, qd) qd + G(q)."""
        if self.closed_form is not None:
            q, qd, qdd = self._vec(q, "q"), self._vec(qd, "qd"), self._vec(qdd, "qdd")
            return self.mass_matrix(q) @ qdd + self.bias(q, qd)
        import pinocchio as pin

        return pin.rnea(
            self.pin_model, self._pin_data, self.pin_q(q), self._vec(qd, "qd"),
            self._vec(qdd, "qdd"),
        ).copy()  # fmt: skip

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))."""
        if self.closed_form is not None:
            return self.closed_form.forward_dynamics(
                self._vec(q, "q"), self._vec(qd, "qd"), self._vec(tau, "tau")
            )
        import pinocchio as pin

        return pin.aba(
            self.pin_model, self._pin_data, self.pin_q(q), self._vec(qd, "qd"),
            self._vec(tau, "tau"),
        ).copy()  # fmt: skip

    def with_payload(self, mass: float, com=(0.0, 0.0, 0.0), inertia=None, frame=None):
        """The :class:`~tdsmc.robots.rbd.RBDModel` of this robot carrying a rigid payload.

        ``mass`` (kg) with its centre of mass at ``com`` (m, in ``frame``'s axes and origin;
        default :attr:`ee_frame`) and rotational inertia ``inertia`` (3x3, kg m^2, about the
        centre of mass, in ``frame``'s axes; default zero: a point mass). The payload is added to
        the body that carries the frame; the robot itself is unchanged.
        """
        import pinocchio as pin

        problems = []
        try:
            mass = float(mass)
        except (TypeError, ValueError):
            mass = math.nan
        if not (math.isfinite(mass) and mass >= 0.0):
            problems.append(f"payload mass = {mass!r}: expected a finite number >= 0 (kg)")
        c = np.asarray(com, dtype=np.float64)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            problems.append(
                f"payload com = {np.asarray(com).tolist()}: expected 3 finite numbers (m)"
            )
        Ic = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=np.float64)
        if Ic.shape != (3, 3) or not np.all(np.isfinite(Ic)):
            problems.append("payload inertia: expected a finite 3x3 matrix (kg m^2)")
        elif not np.allclose(Ic, Ic.T, rtol=0, atol=1e-12 * max(1.0, np.abs(Ic).max())) or (
            np.linalg.eigvalsh(0.5 * (Ic + Ic.T))[0] < -1e-12 * max(1.0, np.abs(Ic).max())
        ):
            problems.append(
                f"payload inertia = {Ic.tolist()}: expected a symmetric positive semi-definite "
                "matrix"
            )
        if problems:
            raise ValueError("; ".join(problems))
        fid = self._frame_id(frame)
        pm = self.pin_model.copy()
        f = pm.frames[fid]
        j = f.parentJoint
        if j == 0:
            raise ValueError(
                f"frame = {pm.frames[fid].name!r}: fixed to the base, carries no payload"
            )
        Y = pin.Inertia(mass, c, 0.5 * (Ic + Ic.T))
        pm.inertias[j] = pm.inertias[j] + f.placement.act(Y)
        return _rbd.from_pinocchio(pm, name=f"{self.name}+payload")

    # ------------------------------------------------------------------------------ kinematics

    def _frame_id(self, frame: str | None) -> int:
        if frame is None:
            return self._ee_id
        if not self.pin_model.existFrame(frame):
            names = [f.name for f in self.pin_model.frames]
            raise ValueError(
                f"frame = {frame!r}: no such frame in {self.name}; expected one of {names}"
                f"{_did_you_mean(frame, names)}"
            )
        return self.pin_model.getFrameId(frame)

    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """Position (m) of ``frame`` (default :attr:`ee_frame`) in the base frame, shape (3,)."""
        if self.closed_form is not None and frame is None:
            return self.closed_form.fk(self._vec(q, "q"))
        import pinocchio as pin

        fid = self._frame_id(frame)
        pin.framesForwardKinematics(self.pin_model, self._pin_data, self.pin_q(q))
        return self._pin_data.oMf[fid].translation.copy()

    def fk_pose(self, q, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(R, p)``: orientation (3x3) and position of ``frame`` in the base frame."""
        import pinocchio as pin

        fid = self._frame_id(frame)
        pin.framesForwardKinematics(self.pin_model, self._pin_data, self.pin_q(q))
        M = self._pin_data.oMf[fid]
        return M.rotation.copy(), M.translation.copy()

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Geometric Jacobian of ``frame``'s origin, shape (6, n): rows 0-2 the linear velocity
        (m/s) of the frame origin, rows 3-5 the angular velocity (rad/s), both in base-frame
        axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``): ``[v; w] = J(q) qd``."""
        if self.closed_form is not None and frame is None:
            return self.closed_form.jacobian(self._vec(q, "q"))
        import pinocchio as pin

        fid = self._frame_id(frame)
        J = pin.computeFrameJacobian(
            self.pin_model, self._pin_data, self.pin_q(q), fid, pin.LOCAL_WORLD_ALIGNED
        )
        return np.array(J)


def _ro(x) -> np.ndarray:
    a = np.array(x, dtype=np.float64)
    a.flags.writeable = False
    return a


def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(str(word), list(dict.fromkeys(options)), n=3)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


# ------------------------------------------------------------------------------------ loading


def _resolve_locked(pin_full, locked_joints, source: str) -> dict[str, float]:
    """``{name: value}`` for ``locked_joints`` (names, or a mapping name -> value)."""
    moving = [pin_full.names[i] for i in range(1, pin_full.njoints)]
    if isinstance(locked_joints, str):
        locked_joints = (locked_joints,)
    if isinstance(locked_joints, Mapping):
        items = list(locked_joints.items())
    elif isinstance(locked_joints, Sequence | set | frozenset):
        items = [(n, None) for n in locked_joints]
    else:
        raise RobotError(
            f"locked_joints = {locked_joints!r}: expected a list of joint names or a mapping "
            "name -> value"
        )
    problems, out = [], {}
    for name, value in items:
        if name not in moving:
            problems.append(
                f"locked_joints: {name!r} is not a moving joint of {source!r}; expected one of "
                f"{moving}{_did_you_mean(name, moving)}"
            )
            continue
        j = pin_full.joints[pin_full.getJointId(name)]
        lo = float(pin_full.lowerPositionLimit[j.idx_q])
        hi = float(pin_full.upperPositionLimit[j.idx_q])
        if value is None:
            value = min(max(0.0, lo), hi) if lo <= hi else 0.0
        try:
            value = float(value)
        except (TypeError, ValueError):
            problems.append(f"locked_joints[{name!r}] = {value!r}: expected a number")
            continue
        if not math.isfinite(value):
            problems.append(f"locked_joints[{name!r}] = {value!r}: expected a finite number")
            continue
        out[name] = value
    if problems:
        raise _err(problems)
    if len(out) == len(moving):
        raise RobotError(
            f"locked_joints: all {len(moving)} joints locked, expected at least one free"
        )
    return out


def _with_default_locks(locked_joints, defaults: tuple[str, ...]):
    """The user's ``locked_joints`` plus a bundled robot's default locks (names; a user value
    for one of them wins). Anything but a list or a mapping is passed on for
    :func:`_resolve_locked` to report."""
    if not defaults:
        return locked_joints
    if isinstance(locked_joints, str):
        locked_joints = (locked_joints,)
    if isinstance(locked_joints, Mapping):
        return {**{n: None for n in defaults if n not in locked_joints}, **locked_joints}
    if isinstance(locked_joints, Sequence | set | frozenset):
        given = list(locked_joints)
        return tuple(n for n in defaults if n not in given) + tuple(given)
    return locked_joints


def _pin_config(pin_full, locked: Mapping[str, float]) -> np.ndarray:
    import pinocchio as pin

    q = pin.neutral(pin_full)
    for name, v in locked.items():
        j = pin_full.joints[pin_full.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = math.cos(v), math.sin(v)
        else:
            q[j.idx_q] = v
    return q


def _reduce(pin_full, locked: Mapping[str, float]):
    import pinocchio as pin

    if not locked:
        return pin_full
    ids = [pin_full.getJointId(n) for n in locked]
    return pin.buildReducedModel(pin_full, ids, _pin_config(pin_full, locked))


def _check_pin_joints(pm, source: str) -> None:
    bad = []
    for i in range(1, pm.njoints):
        if _rbd.joint_kind(pm.joints[i]) is None:
            bad.append(f"{pm.names[i]!r} ({pm.joints[i].shortname()})")
    if bad:
        raise RobotError(
            f"{source!r}: joints {', '.join(bad)}: unsupported joint type, expected revolute, "
            "continuous or prismatic (a floating base, ball or free joint is not supported)"
        )


def _load_urdf(path: Path, name: str | None, locked_joints, ee_frame, source) -> Robot:
    import pinocchio as pin

    root = _parse_xml(path, "URDF")
    _check_urdf_tree(root, path)
    text = path.read_text(encoding="utf-8")
    try:
        full = pin.buildModelFromUrdf(str(path))
    except Exception as e:  # Pinocchio raises RuntimeError / ValueError with its own text
        raise RobotError(f"URDF {str(path)!r}: Pinocchio could not read it ({e})") from None
    _check_pin_joints(full, source)
    return _robot_from_model(full, name or root.get("name") or path.stem, locked_joints,
                             ee_frame, source, fmt="urdf", urdf_text=text)  # fmt: skip


def _load_mjcf(path: Path, name: str | None, locked_joints, ee_frame, source) -> Robot:
    import pinocchio as pin

    root = _parse_xml(path, "MJCF")
    if root.tag != "mujoco":
        raise RobotError(f"MJCF {str(path)!r}: root element <{root.tag}>, expected <mujoco>")
    free = [j.get("name") or "(unnamed)" for j in root.iter("freejoint")]
    free += [
        j.get("name") or "(unnamed)"
        for j in root.iter("joint")
        if j.get("type") in ("free", "ball")
    ]
    if free:
        raise RobotError(
            f"MJCF {str(path)!r}: joints {free} are free or ball joints: expected hinge or slide "
            "joints of a fixed-base arm (a floating base is not supported)"
        )
    try:
        full = pin.buildModelFromMJCF(str(path))
    except Exception as e:
        raise RobotError(
            f"MJCF {str(path)!r}: Pinocchio's MJCF parser could not read it ({e})"
        ) from None
    _check_pin_joints(full, source)
    # gravity: MuJoCo's default (0, 0, -9.81) unless <option gravity> says otherwise
    opt = root.find("option")
    if opt is not None and opt.get("gravity"):
        full.gravity.linear = np.array([float(x) for x in opt.get("gravity").split()])
    return _robot_from_model(full, name or root.get("model") or path.stem, locked_joints,
                             ee_frame, source, fmt="mjcf", mjcf_path=path)  # fmt: skip


def _robot_from_model(full, name: str, locked_joints, ee_frame, source, **file_fields) -> Robot:
    """The :class:`Robot` of a full Pinocchio model read from a file: joints locked and removed,
    the end-effector frame (default: the model's last frame)."""
    locked = _resolve_locked(full, locked_joints, source)
    pm = _reduce(full, locked)
    if ee_frame is None:
        ee_frame = pm.frames[len(pm.frames) - 1].name
    return Robot(name=name, pin_model=pm, source=source, ee_frame=ee_frame,
                 locked_joints=locked, **file_fields)  # fmt: skip


def _load_fara(locked_joints, ee_frame) -> Robot:
    import pinocchio as pin

    from .export import to_urdf
    from .fara_at2 import FaraAT2, FaraAT2Params

    if locked_joints:
        raise RobotError(
            f"locked_joints = {locked_joints!r}: the FARA AT2's closed form has all 3 joints; "
            "expected none locked (load its URDF, tdsmc.robots.export.write_urdf, to lock joints)"
        )
    params = FaraAT2Params()
    text = to_urdf(params)
    pm = pin.buildModelFromXML(text)
    pm.gravity.linear = np.array([0.0, 0.0, -params.g])
    robot = Robot(
        name="fara_at2",
        pin_model=pm,
        source="fara_at2",
        fmt="closed_form",
        ee_frame=ee_frame or "tool",
        locked_joints={},
        urdf_text=text,
        closed_form=FaraAT2(params),
    )
    # limits of the paper's experiment (section 4): torque +-[35, 55, 30] N·m; the paper gives
    # no position or velocity limits.
    robot.position_lower = _ro([-math.inf] * 3)
    robot.position_upper = _ro([math.inf] * 3)
    robot.velocity_limit = _ro([math.inf] * 3)
    robot.effort_limit = _ro([35.0, 55.0, 30.0])
    return robot


def load_robot(
    name_or_path: str | Path,
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    *,
    ee_frame: str | None = None,
    name: str | None = None,
    default_locks: bool = True,
) -> Robot:
    """A :class:`Robot` by bundled name (:data:`BUNDLED`) or from a URDF / MJCF file.

    ``locked_joints``: joint names to remove (each locked at 0, clipped into its limits), or a
    mapping name -> locked value. A bundled robot's own locks (the Panda's fingers, closed)
    always apply in addition, unless ``default_locks=False`` unlocks them explicitly; a value
    given in ``locked_joints`` for one of them replaces its default. ``ee_frame``: the frame of :meth:`Robot.fk` / :meth:`Robot.jacobian`
    (default: the bundled robot's tool frame, else the last frame of the file). Raises
    :class:`RobotError` (a ValueError) naming every problem.
    """
    if isinstance(name_or_path, Path) or (
        isinstance(name_or_path, str) and (Path(name_or_path).suffix or "/" in name_or_path)
    ):
        path = Path(name_or_path).expanduser()
        suffix = path.suffix.lower()
        if suffix not in URDF_SUFFIXES + MJCF_SUFFIXES:
            raise RobotError(
                f"robot file {str(path)!r}: unknown extension {path.suffix!r}, expected one of "
                f"{list(URDF_SUFFIXES + MJCF_SUFFIXES)} (URDF or MJCF)"
            )
        if not path.is_file():
            raise RobotError(f"robot file {str(path)!r}: no such file")
        if suffix in URDF_SUFFIXES:
            return _load_urdf(path, name, locked_joints, ee_frame, str(path))
        return _load_mjcf(path, name, locked_joints, ee_frame, str(path))
    if not isinstance(name_or_path, str):
        raise RobotError(
            f"robot = {name_or_path!r}: expected a bundled robot name {sorted(BUNDLED)} or a "
            "URDF / MJCF path"
        )
    key = name_or_path
    if key not in BUNDLED:
        extra = example_robot_data_urdfs()
        if key in extra:
            return _load_urdf(extra[key], name or key, locked_joints, ee_frame, key)
        hint = (
            f", or a URDF of example-robot-data ({len(extra)} names, e.g. {sorted(extra)[:4]})"
            if extra
            else " (pip install 'tdsmc[robots]' opens every arm of example-robot-data by name)"
        )
        raise RobotError(
            f"robot = {key!r}: unknown robot, expected one of {sorted(BUNDLED)} or a .urdf / .xml "
            f"path{hint}{_did_you_mean(key, list(BUNDLED) + list(extra))}"
        )
    entry = BUNDLED[key]
    if entry.file is None:
        return _load_fara(locked_joints, ee_frame)
    locks = _with_default_locks(locked_joints, entry.locked_joints if default_locks else ())
    return _load_urdf(DATA_DIR / entry.file, name or key, locks, ee_frame or entry.ee_frame, key)


# ------------------------------------------------------------------------------------- MuJoCo

_MUJOCO_URDF_COMPILER = (
    '<mujoco><compiler discardvisual="true" balanceinertia="false" fusestatic="false" '
    'strippath="true" angle="radian"/></mujoco>'
)


def mujoco_urdf(robot: Robot) -> str:
    """The URDF text MuJoCo reads for ``robot``: geometry stripped, locked joints made fixed at
    their locked values, joint dynamics elements removed, and a ``<mujoco><compiler>`` element
    that keeps the inertias as written (``balanceinertia="false"``, ``fusestatic="false"``)."""
    if robot._urdf_text is None:
        raise RobotError(f"robot {robot.name!r} ({robot.format}) has no URDF")
    root = ET.fromstring(strip_urdf(robot._urdf_text))
    _lock_urdf_joints(root, robot.locked_joints)
    for j in root.findall("joint"):
        for el in j.findall("dynamics"):
            j.remove(el)
    for el in root.findall("mujoco"):
        root.remove(el)
    root.insert(0, ET.fromstring(_MUJOCO_URDF_COMPILER))
    return ET.tostring(root, encoding="unicode")


def mujoco_model(robot: Robot, timestep: float = 0.0005, integrator: str = "RK4"):
    """A ``mujoco.MjModel`` of ``robot`` that integrates ``M qdd + C qd + G = qfrc_applied``.

    * FARA AT2: :func:`tdsmc.robots.export.to_mjcf`.
    * URDF robots: :func:`mujoco_urdf` read by MuJoCo's URDF importer.
    * MJCF robots: the file as given (locked joints are not supported there).

    Then contacts are disabled, joint limits, damping, friction loss and stiffness are zeroed,
    the armature is set to the robot's (``robot.rbd.armature``), gravity to
    ``robot.gravity_vector``; ``timestep`` (s) and ``integrator`` ("Euler", "RK4", "implicit",
    "implicitfast") as given. The model's dofs are in the order of ``robot.joint_names``
    (checked: a RobotError if MuJoCo orders them differently).
    """
    import mujoco

    timestep = float(timestep)
    if not (math.isfinite(timestep) and timestep > 0.0):
        raise ValueError(f"timestep = {timestep!r}: expected a finite number > 0")
    integrators = {
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }
    if integrator not in integrators:
        raise ValueError(f"integrator = {integrator!r}: expected one of {list(integrators)}")
    if robot.closed_form is not None:
        from .export import to_mjcf

        m = mujoco.MjModel.from_xml_string(
            to_mjcf(robot.closed_form.params, timestep=timestep, integrator=integrator)
        )
    elif robot.format == "urdf":
        try:
            m = mujoco.MjModel.from_xml_string(mujoco_urdf(robot))
        except ValueError as e:
            raise RobotError(f"{robot.source!r}: MuJoCo could not read the URDF ({e})") from None
    else:
        if robot.locked_joints:
            raise RobotError(
                f"locked_joints = {sorted(robot.locked_joints)}: not supported for the MuJoCo "
                "plant of an MJCF robot; expected none (edit the MJCF instead)"
            )
        m = mujoco.MjModel.from_xml_path(str(robot._mjcf_path))
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, k) for k in range(m.njnt))
    if m.nv != robot.n_dof or names != tuple(robot.joint_names):
        raise RobotError(
            f"{robot.source!r}: MuJoCo's joints {list(names)} differ from "
            f"{list(robot.joint_names)}, expected the same joints in the same order"
        )
    m.opt.timestep = timestep
    m.opt.integrator = integrators[integrator]
    m.opt.gravity[:] = robot.gravity_vector
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    m.jnt_limited[:] = 0
    m.dof_damping[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    m.jnt_stiffness[:] = 0.0
    m.dof_armature[:] = robot.rbd.armature
    return m


def sample_states(robot, n: int, seed: int):
    """``n`` seeded ``(q, qd, qdd, tau)`` inside the robot's position, velocity and effort limits
    (where a limit is infinite: +-pi rad, +-3 rad/s, +-10 N·m; qdd in +-5 rad/s^2), for checking
    dynamics against a reference (tests, ``scripts/validate_dynamics.py``)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.position_lower), robot.position_lower, -math.pi)
    hi = np.where(np.isfinite(robot.position_upper), robot.position_upper, math.pi)
    vmax = np.where(np.isfinite(robot.velocity_limit), robot.velocity_limit, 3.0)
    emax = np.where(np.isfinite(robot.effort_limit), robot.effort_limit, 10.0)
    for _ in range(n):
        yield (
            rng.uniform(lo, hi),
            rng.uniform(-vmax, vmax),
            rng.uniform(-5.0, 5.0, robot.n_dof),
            rng.uniform(-emax, emax),
        )
