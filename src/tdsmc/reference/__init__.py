"""The desired trajectory: the scenario's Cartesian path and its joint-space image, or a
joint-space task (any robot).

**Cartesian path of any other robot** (``[reference]`` with ``[robot] model = "panda"``, a URDF
...): the same ellipse ``x(t)`` of the end-effector frame's origin (``[robot] end_effector``,
default the robot's tool frame), in the robot's base frame, mapped to joint space by the
numerical IK of :mod:`tdsmc.robots.ik` (the posture nearest the rest posture, exact ``qd`` and
``qdd``), then checked before anything runs: reachable at every sample, inside the joint
position and velocity limits, away from singularities (:func:`path_checks`, every problem at
once). :func:`default_cartesian_task` places the paper's ellipse for a robot.

**Joint-space task** (``[joint_reference]``, the default of every robot but the FARA AT2):
``q_i = center_i + amplitude_i sin(omega_i t + phase_i)``, ``qd``, ``qdd`` its analytic
derivatives (:func:`joint_path`); :func:`default_joint_task` chooses one inside a robot's limits
and :func:`robot_defaults` the rest of a robot's default scenario.

**Cartesian path** (``[reference]``, the FARA AT2):

Section 4 of the paper defines the tool-point path ``X_d = 0.43 + 0.02 sin t``,
``Y_d = 0.1 sin t``, ``Z_d = 0.26 + 0.1 cos 0.5t`` and states that "using inverse kinematics,
the desired joint trajectories are calculated and provided as input to the controllers". Here,
at every sample ``t_k = k K`` of the scenario:

* ``x, xd, xdd`` are the analytic path and its derivatives (:func:`cartesian_path`);
* ``q = IK(x)`` on the scenario's elbow branch;
* ``qd = Jv^-1 xd`` and ``qdd = Jv^-1 (xdd - Jvdot qd)``, with ``Jv`` the linear rows of the
  geometric Jacobian at ``q`` and ``Jvdot`` its analytic time derivative along ``(q, qd)``.

Nothing is differentiated numerically, so ``q, qd, qdd`` are consistent to rounding error at
every sample, whatever the sampling time. Joint angles are unwrapped along the path (no 2 pi
jumps from ``atan2``).
"""

from ..scenario.robot import (
    PAPER_OFFSET,
    TASK_MAX_AMPLITUDE,
    TASK_RANGE_FRACTION,
    TASK_SPEED_FRACTION,
    check_joint_task,
    default_joint_task,
    robot_defaults,
)
from .build import default_cartesian_task, initial_state, make_reference, path_checks
from .ik_checks import PathChecks
from .paths import (
    SINGULAR_DET_TOL,
    Reference,
    ReferencePathError,
    cartesian_path,
    joint_path,
)

__all__ = [
    "PAPER_OFFSET",
    "SINGULAR_DET_TOL",
    "TASK_MAX_AMPLITUDE",
    "TASK_RANGE_FRACTION",
    "TASK_SPEED_FRACTION",
    "PathChecks",
    "Reference",
    "ReferencePathError",
    "cartesian_path",
    "check_joint_task",
    "default_cartesian_task",
    "default_joint_task",
    "initial_state",
    "joint_path",
    "make_reference",
    "path_checks",
    "robot_defaults",
]
