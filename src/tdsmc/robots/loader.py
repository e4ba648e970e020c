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

import contextlib
import importlib.metadata
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import checks as _checks
from . import rbd as _rbd
from .robot import Robot, RobotError, _did_you_mean, _ro  # noqa: F401  (re-exported)
from .urdf import (  # noqa: F401  (re-exported)
    _check_urdf_tree,
    _err,
    _lock_urdf_joints,
    _matrix_to_rpy,
    _parse_xml,
    _rpy_to_matrix,
    strip_urdf,
)

#: Folder of the bundled mesh-free URDFs and their licences.
DATA_DIR = Path(__file__).resolve().parent / "data"

URDF_SUFFIXES = (".urdf",)
MJCF_SUFFIXES = (".xml", ".mjcf")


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
    # a locked joint named like another frame (the SO-100's joint and link "gripper"): Pinocchio's
    # reduction cannot tell its frames apart; the joint and its frame carry a unique name through
    # it and get theirs back after
    clash = {n for n in locked if sum(f.name == n for f in pin_full.frames) > 1}
    if clash:
        pin_full = pin_full.copy()
        for n in clash:
            pin_full.names[pin_full.getJointId(n)] = n + _LOCK_TAG
        for i, f in enumerate(pin_full.frames):
            if f.name in clash and f.type == pin.FrameType.JOINT:
                f.name += _LOCK_TAG
                pin_full.frames[i] = f
    q = _pin_config(pin_full, {n + _LOCK_TAG if n in clash else n: v for n, v in locked.items()})
    ids = [pin_full.getJointId(n + _LOCK_TAG if n in clash else n) for n in locked]
    red = pin.buildReducedModel(pin_full, ids, q)
    for i, f in enumerate(red.frames):
        if f.name.endswith(_LOCK_TAG):
            f.name = f.name.removesuffix(_LOCK_TAG)
            red.frames[i] = f
    return red


_LOCK_TAG = "#locked"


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
    where = f"URDF {str(path)!r}"
    _checks.check_problems(_checks.urdf_element_problems(root, where))
    text = path.read_text(encoding="utf-8")
    with _checks.captured_stderr() as err:  # urdfdom prints its own errors: ours name them
        try:
            full, exc = pin.buildModelFromUrdf(str(path)), None
        except Exception as e:  # Pinocchio raises RuntimeError / ValueError with its own text
            full, exc = None, e
    if full is None:
        reason = _checks.stderr_reason(err["text"]) or str(exc)
        raise RobotError(f"{where}: Pinocchio could not read it ({reason})") from None
    _check_pin_joints(full, source)

    def inertia_check(locked):
        moving = _checks.urdf_moving_links(root, locked)
        return _checks.urdf_inertia_problems(root, where, moving)

    return _robot_from_model(full, name or root.get("name") or path.stem, locked_joints,
                             ee_frame, source, inertia_check, fmt="urdf", urdf_text=text,
                             effort_notes=_checks.urdf_effort_notes(root))  # fmt: skip


def _load_mjcf(path: Path, name: str | None, locked_joints, ee_frame, source) -> Robot:
    import pinocchio as pin

    root = _parse_xml(path, "MJCF")
    where = f"MJCF {str(path)!r}"
    if root.tag != "mujoco":
        raise RobotError(f"{where}: root element <{root.tag}>, expected <mujoco>")
    free = [j.get("name") or "(unnamed)" for j in root.iter("freejoint")]
    free += [
        j.get("name") or "(unnamed)"
        for j in root.iter("joint")
        if j.get("type") in ("free", "ball")
    ]
    if free:
        raise RobotError(
            f"{where}: joints {free} are free or ball joints: expected hinge or slide "
            "joints of a fixed-base arm (a floating base is not supported)"
        )
    _checks.check_problems(_checks.mjcf_inertia_problems(root, where))
    mj = _compile_mjcf(path, where)
    with _checks.captured_stderr() as err:
        try:
            full, exc = pin.buildModelFromMJCF(str(path)), None
        except Exception as e:
            full, exc = None, e
    if full is None:
        reason = _checks.stderr_reason(err["text"]) or str(exc)
        raise RobotError(f"{where}: Pinocchio's MJCF parser could not read it ({reason})") from None
    _check_pin_joints(full, source)
    # gravity: MuJoCo's default (0, 0, -9.81) unless <option gravity> says otherwise
    opt = root.find("option")
    if opt is not None and opt.get("gravity"):
        full.gravity.linear = np.array([float(x) for x in opt.get("gravity").split()])
    flag = None if opt is None else opt.find("flag")
    if flag is not None and flag.get("gravity") == "disable":  # the file models no gravity
        full.gravity.linear = np.zeros(3)
    names = [full.names[i] for i in range(1, full.njoints)]
    effort, notes = _checks.mjcf_effort_limits(mj, names)
    return _robot_from_model(full, name or root.get("model") or path.stem, locked_joints,
                             ee_frame, source, None, fmt="mjcf", mjcf_path=path,
                             effort_notes=notes, effort_by_name=dict(zip(names, effort, strict=False)))  # fmt: skip


@contextlib.contextmanager
def _mujoco_quiet():
    """MuJoCo's warnings during the block go to Python's ``warnings`` (once each), not to
    MuJoCo's default handler, which prints them and appends them to ``MUJOCO_LOG.TXT`` in the
    working directory (nothing outside what the user named is touched)."""
    import warnings

    import mujoco

    old = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: warnings.warn(f"MuJoCo: {msg}", stacklevel=2))
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(old)


def _compile_mjcf(path: Path, where: str):
    """MuJoCo's compiled model of an MJCF file (its actuators' and joints' limits), or a
    RobotError with MuJoCo's reason."""
    import mujoco

    with _checks.captured_stderr(), _mujoco_quiet():
        try:
            return mujoco.MjModel.from_xml_path(str(path))
        except Exception as e:  # MuJoCo's ValueError names the element and the line
            raise RobotError(f"{where}: MuJoCo could not compile it ({e})") from None


def _robot_from_model(full, name: str, locked_joints, ee_frame, source, inertia_check,
                      effort_by_name=None, **file_fields) -> Robot:  # fmt: skip
    """The :class:`Robot` of a full Pinocchio model read from a file: joints locked and removed,
    the inertia of every body the free joints move checked (``inertia_check(locked)``: a
    list of problems), the end-effector frame (default: the model's last frame)."""
    locked = _resolve_locked(full, locked_joints, source)
    if inertia_check is not None:
        _checks.check_problems(inertia_check(locked))
    pm = _reduce(full, locked)
    if ee_frame is None:
        ee_frame = pm.frames[len(pm.frames) - 1].name
    if effort_by_name is not None:
        file_fields["effort_limit"] = [effort_by_name[pm.names[i]] for i in range(1, pm.njoints)]
    robot = Robot(name=name, pin_model=pm, source=source, ee_frame=ee_frame,
                  locked_joints=locked, **file_fields)  # fmt: skip
    stuck = [
        f"{j!r} [{lo:g}, {hi:g}]"
        for j, lo, hi in zip(robot.joint_names, robot.position_lower, robot.position_upper,
                             strict=True)  # fmt: skip
        if lo == hi
    ]
    if stuck:
        raise RobotError(
            f"{source!r}: joints {', '.join(stuck)} have an empty position range (lower = "
            "upper): they cannot move; expected lower < upper (an unbounded revolute joint is "
            "type=\"continuous\" in a URDF), or lock them (locked_joints)"
        )
    return robot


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
    kind, where = lookup_robot(name_or_path)
    if kind == "urdf":
        return _load_urdf(where, name, locked_joints, ee_frame, str(where))
    if kind == "mjcf":
        return _load_mjcf(where, name, locked_joints, ee_frame, str(where))
    if kind == "example-robot-data":
        return _load_urdf(where, name or name_or_path, locked_joints, ee_frame, name_or_path)
    entry = BUNDLED[name_or_path]
    if entry.file is None:
        return _load_fara(locked_joints, ee_frame)
    locks = _with_default_locks(locked_joints, entry.locked_joints if default_locks else ())
    key = name_or_path
    return _load_urdf(DATA_DIR / entry.file, name or key, locks, ee_frame or entry.ee_frame, key)


def is_robot_path(name_or_path) -> bool:
    """Whether ``name_or_path`` is meant as a file (a Path, or a string with an extension or a
    ``/``) rather than a robot's name."""
    return isinstance(name_or_path, Path) or (
        isinstance(name_or_path, str) and bool(Path(name_or_path).suffix or "/" in name_or_path)
    )


def robot_names() -> list[str]:
    """Every name :func:`load_robot` knows: the bundled robots, then the URDFs of an installed
    example-robot-data."""
    return list(BUNDLED) + [k for k in example_robot_data_urdfs() if k not in BUNDLED]


def lookup_robot(name_or_path) -> tuple[str, Path | str]:
    """The one name lookup of every entry point (``load_robot``, ``[robot] model``,
    ``Scenario.for_robot``, ``simulate(robot=...)``, ``tdsmc simulate --robot``):
    ``("bundled", name)``, ``("example-robot-data", path)``, ``("urdf", path)`` or
    ``("mjcf", path)``; a :class:`RobotError` for an unknown name (with "did you mean") or a
    path that is not a URDF / MJCF file."""
    if is_robot_path(name_or_path):
        path = Path(name_or_path).expanduser()
        suffix = path.suffix.lower()
        if suffix not in URDF_SUFFIXES + MJCF_SUFFIXES:
            raise RobotError(
                f"robot file {str(path)!r}: unknown extension {path.suffix!r}, expected one of "
                f"{list(URDF_SUFFIXES + MJCF_SUFFIXES)} (URDF or MJCF)"
            )
        if not path.is_file():
            raise RobotError(f"robot file {str(path)!r}: no such file")
        return ("urdf" if suffix in URDF_SUFFIXES else "mjcf"), path
    if not isinstance(name_or_path, str):
        raise RobotError(
            f"robot = {name_or_path!r}: expected a bundled robot name {sorted(BUNDLED)} or a "
            "URDF / MJCF path"
        )
    key = name_or_path
    if key in BUNDLED:
        return "bundled", key
    extra = example_robot_data_urdfs()
    if key in extra:
        return "example-robot-data", extra[key]
    raise RobotError(unknown_robot_message(key, extra))


def unknown_robot_message(key: str, extra=None) -> str:
    """The error of an unknown robot name: the bundled names, example-robot-data's (or how to
    get them), "did you mean"."""
    extra = example_robot_data_urdfs() if extra is None else extra
    hint = (
        f", or a URDF of example-robot-data ({len(extra)} names, e.g. {sorted(extra)[:4]})"
        if extra
        else " (pip install 'tdsmc[robots]' opens every arm of example-robot-data by name)"
    )
    return (
        f"robot = {key!r}: unknown robot, expected one of {sorted(BUNDLED)} or a .urdf / .xml "
        f"path{hint}{_did_you_mean(key, list(BUNDLED) + list(extra))}"
    )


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
    # a link no free joint moves (fixed to the base) enters no dynamics: an impossible inertial
    # of one goes, so that MuJoCo's importer does not refuse the arm for it (TIAGo's antennas)
    moving = set(_checks.urdf_moving_links(root, robot.locked_joints))
    still = [ln.get("name") for ln in root.findall("link") if ln.get("name") not in moving]
    bad = _checks.urdf_bad_inertia_links(root, still)
    for ln in root.findall("link"):
        if ln.get("name") in bad:
            for el in ln.findall("inertial"):
                ln.remove(el)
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
    * MJCF robots: the file without its actuators, tendons, equality constraints, sensors,
      keyframes and gravity compensation (:func:`mujoco_removed` counts them); a locked joint
      removed, its motion at the locked value folded into its body's placement.

    Then contacts, constraints, actuation, springs and dampers are disabled (fluid forces too),
    joint limits, damping, friction loss and stiffness are zeroed,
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
            with _mujoco_quiet():
                m = mujoco.MjModel.from_xml_string(mujoco_urdf(robot))
        except ValueError as e:
            raise RobotError(
                f"{robot.source!r}: MuJoCo's URDF importer refused it ({_one_line(e)})"
            ) from None
    else:
        m = _mujoco_mjcf(robot)
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, k) for k in range(m.njnt))
    if m.nv != robot.n_dof or names != tuple(robot.joint_names):
        ours = tuple(robot.joint_names)
        k = next((i for i, (a, b) in enumerate(zip(names, ours, strict=False)) if a != b), min(len(names), len(ours)))
        what = (f"at position {k}: {names[k]!r} against {ours[k]!r}"
                if k < min(len(names), len(ours)) else f"{len(names)} against {len(ours)} joints")  # fmt: skip
        raise RobotError(
            f"{robot.source!r}: MuJoCo's joints differ from the compiled model's ({what}); "
            "expected the same joints in the same order (lock the joints the arm does not use, "
            "so that one serial chain remains)"
        )
    m.opt.timestep = timestep
    m.opt.integrator = integrators[integrator]
    m.opt.gravity[:] = robot.gravity_vector
    # contacts, joint limits, equality constraints, actuators, springs and dampers off: the
    # plant is M qdd + C qd + G = qfrc_applied (the rest is zeroed too, below)
    for bit in ("CONTACT", "CONSTRAINT", "EQUALITY", "LIMIT", "FRICTIONLOSS", "ACTUATION",
                "SPRING", "DAMPER"):  # fmt: skip
        m.opt.disableflags |= int(getattr(mujoco.mjtDisableBit, f"mjDSBL_{bit}"))
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)
    m.opt.density = m.opt.viscosity = 0.0
    m.opt.wind[:] = 0.0
    m.body_gravcomp[:] = 0.0
    m.jnt_limited[:] = 0
    m.dof_damping[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    m.jnt_stiffness[:] = 0.0
    m.dof_armature[:] = robot.rbd.armature
    return m


def _one_line(e) -> str:
    return " ".join(str(e).split())


def mujoco_removed(robot: Robot) -> dict[str, int]:
    """What :func:`mujoco_model` removes from an MJCF robot's file: ``{element: count}`` of its
    actuators, tendons, equality constraints, sensors, keyframes and bodies with gravity
    compensation (empty for a URDF or the FARA AT2, which have none)."""
    if robot.format != "mjcf":
        return {}
    import mujoco

    with _mujoco_quiet():
        spec = mujoco.MjSpec.from_file(str(robot._mjcf_path))
    counts = {
        "actuators": len(spec.actuators), "tendons": len(spec.tendons),
        "equality constraints": len(spec.equalities), "sensors": len(spec.sensors),
        "keyframes": len(spec.keys),
        "bodies with gravity compensation": sum(1 for b in spec.bodies if b.gravcomp),
    }  # fmt: skip
    return {k: v for k, v in counts.items() if v}


def _mujoco_mjcf(robot: Robot):
    """An MJCF robot's file compiled by MuJoCo without its actuators (the loop's torque is
    applied as generalised force), tendons, equality constraints, sensors (which may name
    them), keyframes (whose ``ctrl`` would name them) and gravity compensation: the rigid-body
    tree Pinocchio reads from the same file."""
    import mujoco

    where = f"MJCF {str(robot._mjcf_path)!r}"
    with _checks.captured_stderr(), _mujoco_quiet():
        try:
            spec = mujoco.MjSpec.from_file(str(robot._mjcf_path))
            for group in (spec.sensors, spec.keys, spec.actuators, spec.equalities, spec.tendons):
                for el in list(group):
                    spec.delete(el)
            for body in spec.bodies:
                body.gravcomp = 0.0
            if robot.locked_joints:
                _lock_mjcf_joints(spec, spec.compile(), robot.locked_joints, where)
            return spec.compile()
        except RobotError:
            raise
        except Exception as e:
            raise RobotError(f"{where}: MuJoCo could not compile it ({e})") from None


def _lock_mjcf_joints(spec, full, locked: Mapping[str, float], where: str) -> None:
    """Remove each locked joint from an MJCF's ``spec``, its motion at the locked value folded
    into its body's placement (from the compiled ``full`` model: positions, orientations, axes
    and ``ref`` as MuJoCo resolved them). A joint must be its body's only one."""
    import mujoco

    for name, v in locked.items():
        j = mujoco.mj_name2id(full, mujoco.mjtObj.mjOBJ_JOINT, name)
        b = int(full.jnt_bodyid[j])
        bname = mujoco.mj_id2name(full, mujoco.mjtObj.mjOBJ_BODY, b)
        if int(full.body_jntnum[b]) != 1 or not bname:
            raise RobotError(
                f"{where}: locked joint {name!r} shares its body with other joints (or the body "
                "has no name): not supported for the MuJoCo plant; expected one joint per body"
            )
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, full.body_quat[b])
        R = R.reshape(3, 3)
        axis, p = np.array(full.jnt_axis[j]), np.array(full.jnt_pos[j])
        angle = float(v) - float(full.qpos0[full.jnt_qposadr[j]])  # MuJoCo's qpos - ref
        body = spec.body(bname)
        if full.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            body.pos = full.body_pos[b] + R @ (axis * angle)
            body.quat = full.body_quat[b]
        else:
            q_rot, R_rot = np.empty(4), np.empty(9)
            mujoco.mju_axisAngle2Quat(q_rot, axis, angle)
            mujoco.mju_quat2Mat(R_rot, q_rot)
            body.pos = full.body_pos[b] + R @ (p - R_rot.reshape(3, 3) @ p)
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, full.body_quat[b], q_rot)
            body.quat = quat
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        spec.delete(spec.joint(name))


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
