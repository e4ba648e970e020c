"""The scenario's robot: loaded once (cached per robot section and file modification time),
the fields a scenario leaves to it (:func:`robot_defaults`: its limits, a joint task inside
them, friction and disturbance scaled to its inertia) and the check of a joint task against its
limits (:func:`check_joint_task`).

This is the one place where the scenario layer meets :mod:`tdsmc.robots` (which knows no
scenario): the schema fills and checks a robot's per-joint fields when a scenario is built.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from .. import section4 as s4
from ..robots.loader import BUNDLED, RobotError, load_robot

__all__ = [
    "PAPER_OFFSET",
    "missing_limits",
    "robot_section_of",
    "TASK_MAX_AMPLITUDE",
    "TASK_RANGE_FRACTION",
    "TASK_SPEED_FRACTION",
    "check_joint_task",
    "default_joint_task",
    "load_robot_cached",
    "robot_defaults",
]


def _file_stamp(path: str | None) -> int:
    if path is None:
        return 0
    try:
        return Path(path).expanduser().stat().st_mtime_ns
    except OSError:
        return -1


def load_robot_cached(section):
    """The robot of a ``[robot]`` section (:class:`~tdsmc.scenario.RobotSection`) as
    :func:`tdsmc.load_robot` returns it, loaded once per (section, file modification time): every
    stage that needs a scenario's robot (its defaults and checks here, the reference's IK,
    :func:`tdsmc.resolve.resolve`) gets the same object. A file that cannot be loaded raises
    ``ValueError`` with the loader's message."""
    return _load_robot_cached(section, _file_stamp(section.urdf or section.mjcf))


@functools.lru_cache(maxsize=16)  # equivalent: a cache size  # pragma: no mutate
def _load_robot_cached(section, stamp: int):
    try:
        return load_robot(section.source, locked_joints=section.locked_joints,
                          ee_frame=section.end_effector)  # fmt: skip
    except RobotError as exc:
        raise ValueError(str(exc)) from None



#: Default joint task: frequency of joint i (rad/s), different for every joint.
def _task_omega(i: int) -> float:
    return 0.6 + 0.2 * i


#: Fractions of the default task: amplitude <= TASK_RANGE_FRACTION of half the joint's range,
#: <= TASK_MAX_AMPLITUDE rad, and peak speed amplitude * omega <= TASK_SPEED_FRACTION of the
#: joint's velocity limit.
TASK_RANGE_FRACTION = 0.25
TASK_MAX_AMPLITUDE = 0.5
TASK_SPEED_FRACTION = 0.5
#: The paper's initial offset q(0) - q_d(0) (section 4), repeated over the joints.
PAPER_OFFSET = s4.Q_OFFSET_RAD


def _finite_range(robot):
    lo = np.asarray(robot.position_lower, dtype=np.float64)
    hi = np.asarray(robot.position_upper, dtype=np.float64)
    bounded = np.isfinite(lo) & np.isfinite(hi)
    lo = np.where(bounded, lo, -math.pi)
    hi = np.where(bounded, hi, math.pi)
    return lo, hi


def default_joint_task(robot, home=None) -> dict:
    """The default task of ``robot`` (a :class:`~tdsmc.robots.loader.Robot`): joint ``i`` follows
    ``center_i + amplitude_i sin(omega_i t)`` with ``center_i`` the joint's value in ``home``
    (joint name -> rad: a bundled robot's documented home posture, ``BundledRobot.home``), else
    the middle of its range (an unbounded joint: 0), ``omega_i = 0.6 + 0.2 i`` rad/s and
    ``amplitude_i`` the smallest of a quarter of half its range, 0.5 rad, half its velocity
    limit over ``omega_i`` and the distance from ``center_i`` to its nearer limit."""
    lo, hi = _finite_range(robot)
    vmax = np.asarray(robot.velocity_limit, dtype=np.float64)
    n = robot.n_dof
    omega = np.array([round(_task_omega(i), 6) for i in range(n)])
    home = dict(home or ())
    center = np.array([home.get(j, 0.5 * (lo[i] + hi[i])) for i, j in enumerate(robot.joint_names)])
    amp = np.minimum(TASK_RANGE_FRACTION * 0.5 * (hi - lo), TASK_MAX_AMPLITUDE)
    amp = np.where(np.isfinite(vmax) & (vmax > 0), np.minimum(amp, TASK_SPEED_FRACTION * vmax / omega),
                   amp)  # fmt: skip
    amp = np.minimum(amp, np.minimum(center - lo, hi - center))
    return {
        "center_rad": [round(float(x), 6) for x in center],
        "amplitude_rad": [round(float(x), 6) for x in amp],
        "omega_rad_s": [float(x) for x in omega],
        "phase_rad": [0.0] * n,
    }


def robot_defaults(section) -> dict[str, dict]:
    """Every robot-dependent field of a scenario for the robot of ``section`` (a
    :class:`~tdsmc.scenario.RobotSection`), as scenario sections:

    * ``limits.tau_max``: the robot's effort limits;
    * ``joint_reference``: :func:`default_joint_task`, around the bundled robot's home posture
      if it has one (``BundledRobot.home``);
    * ``initial``: the paper's offset (0.15, -0.08, 0.10) rad repeated over the joints, at rest;
    * ``friction`` and ``disturbance`` as accelerations of each joint's effective inertia
      ``m_i = 1 / (M^-1)_ii`` at the task's centre (the inertia the joint feels with the others
      free), of the paper's size on the FARA AT2 (whose friction and disturbance are 1-7 rad/s^2
      of its inertia): viscous ``1.0 m_i`` N·m·s/rad, Coulomb
      ``0.05 m_i`` N·m, and ``tau_d,i = +-m_i (2 sin 0.5t + 1 sin w_i t)`` N·m with
      ``w_i = 0.25 (1 + i mod 4)`` rad/s, the sign alternating over the joints;
    * ``uncertainty``: no damping or armature;
    * ``time.substeps``: 1 RK4 substep per 1 ms sample (docs/robots.md: on the Panda and the UR5
      the computed-torque run moves by 1.5e-6 rad or less between 1 and 8 substeps, far below
      every tracking error);
    * ``divergence``: |q| beyond the largest joint limit + pi rad, |qd| beyond 10 times the
      largest velocity limit (a run that leaves the robot's range is reported as diverged).
    """
    robot = load_robot_cached(section)
    n = robot.n_dof
    eff = np.asarray(robot.effort_limit, dtype=np.float64)
    entry = BUNDLED.get(section.model) if section.model else None
    task = default_joint_task(robot, entry.home if entry else None)
    around = "its home posture" if entry and entry.home else "the middle of each joint's range"
    m_ii = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(np.asarray(task["center_rad"]))))
    out: dict = {
        "name": f"{section.display_name}_task",
        "description": (
            f"Default task of {section.display_name}: joint-space sinusoids around {around} "
            "for 20 s at 1 ms, the paper's kind of initial offset, "
            "friction and disturbance scaled to each joint's inertia (tdsmc.reference."
            "robot_defaults)."
        ),
        "joint_reference": task,
        "initial": {
            "q_offset_rad": [PAPER_OFFSET[i % 3] for i in range(n)],
            "qd_rad_s": [0.0] * n,
        },
        "uncertainty": {"damping": [0.0] * n, "armature": [0.0] * n},
        "time": {"substeps": 1},
        "divergence": _divergence_bounds(robot),
        "friction": {
            "viscous": [_round(1.0 * m) for m in m_ii],
            "coulomb": [_round(0.05 * m) for m in m_ii],
        },
    }
    if np.all(np.isfinite(eff) & (eff > 0)):
        out["limits"] = {"tau_max": [float(x) for x in eff]}
    terms = []
    for i in range(n):
        sign = 1.0 if i % 2 == 0 else -1.0
        for acc, w in ((2.0, 0.5), (1.0, 0.25 * (1 + i % 4))):
            terms.append({"joint": i, "amplitude": _round(sign * acc * m_ii[i]), "omega_rad_s": w})
    out["disturbance"] = {"terms": terms}
    return out


def _divergence_bounds(robot) -> dict:
    lo, hi = _finite_range(robot)
    vmax = np.asarray(robot.velocity_limit, dtype=np.float64)
    out = {"max_abs_q_rad": _round(float(np.max(np.maximum(np.abs(lo), np.abs(hi)))) + math.pi)}
    if np.all(np.isfinite(vmax) & (vmax > 0)):
        out["max_abs_qd_rad_s"] = _round(10.0 * float(vmax.max()))
    return out


def _round(x: float) -> float:
    """6 significant digits (defaults that read well in a scenario file)."""
    return float(f"{float(x):.6g}")


def check_joint_task(spec, robot) -> list:
    """Problems of a joint task ``spec`` (a ``[joint_reference]`` section) for ``robot``, in the scenario's ``(loc, value, expected)`` form:
    one entry per joint in each field, the path inside the position limits, its speed inside
    the velocity limits."""
    n = robot.n_dof
    problems = []
    fields = ("center_rad", "amplitude_rad", "omega_rad_s", "phase_rad")
    for f in fields:
        v = getattr(spec, f)
        if len(v) != n:
            problems.append((("joint_reference", f), v,
                             f"a list of {n} numbers (one per joint of {robot.name})"))  # fmt: skip
    if problems:
        return problems
    lo = np.asarray(robot.position_lower, dtype=np.float64)
    hi = np.asarray(robot.position_upper, dtype=np.float64)
    vmax = np.asarray(robot.velocity_limit, dtype=np.float64)
    for i, name in enumerate(robot.joint_names):
        c, a, w = spec.center_rad[i], spec.amplitude_rad[i], spec.omega_rad_s[i]
        limits = f"the limits [{lo[i]:.6g}, {hi[i]:.6g}] rad of joint {name!r}"
        if not lo[i] <= c <= hi[i]:  # the centre itself is outside: no amplitude would do
            problems.append((("joint_reference", "center_rad", i), c,
                             f"a centre inside {limits}"))  # fmt: skip
        elif c - a < lo[i] or c + a > hi[i]:
            problems.append((("joint_reference", "amplitude_rad", i), a,
                             f"an amplitude <= {min(c - lo[i], hi[i] - c):.6g} (center +- "
                             f"amplitude inside {limits}, center {c:.6g})"))  # fmt: skip
        if a * w > vmax[i]:
            problems.append((("joint_reference", "omega_rad_s", i), w,
                             f"omega <= {vmax[i] / a:.6g} rad/s at amplitude {a:.6g} (the peak "
                             f"speed amplitude * omega = {a * w:.6g} rad/s is above the velocity "
                             f"limit {vmax[i]:.6g} rad/s of joint {name!r})"))  # fmt: skip
    return problems



def robot_section_of(robot, locked_joints=()) -> dict:
    """The ``[robot]`` section of :meth:`~tdsmc.scenario.Scenario.for_robot`'s argument, by the
    one lookup of every entry point (:func:`tdsmc.robots.loader.lookup_robot`): a file's
    absolute path as ``urdf`` / ``mjcf``, a name (bundled or example-robot-data's) as
    ``model``."""
    from ..robots.loader import is_robot_path

    robot = str(robot)
    suffix = Path(robot).suffix.lower()
    if is_robot_path(robot) and suffix == ".urdf":
        sec: dict = {"urdf": str(Path(robot).expanduser().resolve())}
    elif is_robot_path(robot) and suffix in (".xml", ".mjcf"):
        sec = {"mjcf": str(Path(robot).expanduser().resolve())}
    elif is_robot_path(robot):  # another file: the loader names what it expects
        sec = {"urdf": robot}
    else:
        sec = {"model": robot}
    if locked_joints:
        sec["locked_joints"] = list(locked_joints)
    return sec


class _NotGiven:
    """The value of a field that was not given and that the robot cannot fill, as shown in the
    error message."""

    def __repr__(self) -> str:
        return "nothing"


def missing_limits(display_name: str, limits, robot) -> list:
    """``limits.tau_max`` not given (``limits``: the scenario's ``[limits]`` section) for a
    robot whose file leaves some torque limits unknown (``effort="0"``, no ``<limit>``, an MJCF
    actuator without ``forcerange``): the joints, why, and the line to add, in the scenario's
    ``(loc, value, expected)`` form. Never the paper's limits for another robot."""
    if "tau_max" in limits.model_fields_set or not robot.effort_notes:
        return []
    from ..robots.checks import limits_line

    why = ", ".join(f"{j} ({note})" for j, note in robot.effort_notes.items())
    line = limits_line(robot.joint_names, robot.effort_limit, robot.effort_notes)
    return [(("limits", "tau_max"), _NotGiven(),
             f"the limits in the scenario, since {display_name} gives none for "
             f"{len(robot.effort_notes)} of its {robot.n_dof} joints: {why}; add  [limits] "
             f"{line}  (N·m or N per joint, each T_<joint> the joint's limit) to the "
             "scenario file, or pass limits__tau_max=[...] to Scenario.for_robot")]  # fmt: skip
