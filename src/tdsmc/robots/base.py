"""The robot-model protocol every plant and model-based controller relies on.

Conventions: joint-space arrays are 1-D of length ``n_dof``; SI units; gravity along -z.
Dynamics follow the paper's eq. (25) without the friction and disturbance terms, which belong to
the scenario: ``M(q) qdd + C(q, qd) qd + G(q) = tau``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class RobotModel(Protocol):
    """A rigid serial manipulator (the paper's J(alpha), V(alpha, alpha'), tau_G of eq. 25)."""

    name: str
    n_dof: int

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) = J(alpha) of eq. (25), shape (n, n)."""

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Christoffel-form C(q, qd) = V(alpha, alpha') of eq. (25): dM/dt - 2C is skew."""

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q) = tau_G(alpha) of eq. (25)."""

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + G(q)."""

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))."""

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool-point position in the world frame, shape (3,)."""

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the tool point, shape (6, n): rows 0-2 linear, 3-5 angular."""

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Time derivative of :meth:`jacobian` along (q, qd), shape (6, n)."""

    def ik(self, x: np.ndarray) -> np.ndarray:
        """Joint angles placing the tool point at ``x`` (the branch documented by the model)."""


@runtime_checkable
class Arm(Protocol):
    """What :func:`tdsmc.load_robot` returns for every robot (:class:`tdsmc.robots.loader.Robot`).

    Joint-space arrays have length ``n_dof``, in the order of ``joint_names``; limits are
    float64 arrays (``position_lower <= q <= position_upper``, ``|qd| <= velocity_limit``,
    ``|tau| <= effort_limit``; rad, rad/s, N·m for revolute joints, m, m/s, N for prismatic).
    """

    name: str
    n_dof: int
    joint_names: tuple[str, ...]
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), shape (n, n), symmetric positive definite."""

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + G(q)."""

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q)."""

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))."""

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Position of the end-effector frame in the base frame, shape (3,)."""

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the end-effector frame origin, shape (6, n): rows 0-2 linear,
        rows 3-5 angular velocity, in base-frame axes."""
