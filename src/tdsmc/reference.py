"""The desired trajectory: the scenario's Cartesian path and its joint-space image.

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

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .robots import fara_at2 as _fara
from .scenario import ReferenceSection, Scenario

__all__ = [
    "SINGULAR_DET_TOL",
    "Reference",
    "cartesian_path",
    "initial_state",
    "make_reference",
]

#: |det Jv| (m^3) below which a reference point is treated as singular. For the FARA AT2
#: ``det Jv = -r * a2 * L3 * sin(elbow angle)`` (``r`` the reach from the joint-1 axis); along
#: the paper's path it stays between 0.031 and 0.037 m^3.
SINGULAR_DET_TOL = 1e-9

_OK, _OUT_OF_REACH, _SINGULAR, _JUMP = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class Reference:
    """Desired trajectory sampled on the scenario's time grid (read-only float64 arrays).

    ``t`` has shape (n,); ``x, xd, xdd`` (Cartesian tool point, m) and ``q, qd, qdd`` (joints,
    rad) have shape (n, 3), row k at time ``t[k]``.
    """

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for name in ("t", "x", "xd", "xdd", "q", "qd", "qdd"):
            a = getattr(self, name)
            if a.dtype != np.float64 or a.shape[0] != n:
                raise ValueError(f"Reference.{name}: expected float64 with {n} rows")
            a.flags.writeable = False

    @property
    def n_samples(self) -> int:
        return self.t.shape[0]

    def __len__(self) -> int:
        return self.t.shape[0]


def cartesian_path(
    t: np.ndarray | float, spec: ReferenceSection
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x_i = offset_i + amplitude_i sin(omega_i t + phase_i)`` and its first two derivatives.

    ``t`` of shape (n,) gives arrays of shape (n, 3); a scalar ``t`` gives shape (3,).
    """
    tt = np.asarray(t, dtype=np.float64)
    off = np.asarray(spec.offset_m, dtype=np.float64)
    amp = np.asarray(spec.amplitude_m, dtype=np.float64)
    w = np.asarray(spec.omega_rad_s, dtype=np.float64)
    ph = np.asarray(spec.phase_rad, dtype=np.float64)
    arg = tt[..., None] * w + ph
    s, c = np.sin(arg), np.cos(arg)
    x = off + amp * s
    xd = amp * w * c
    xdd = -amp * w * w * s
    return x, xd, xdd


@njit
def _solve3(A, b, out):
    """Cramer's rule for a 3x3 system; returns det(A)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        return det
    inv = 1.0 / det
    out[0] = (
        c00 * b[0] + (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * b[1]
        + (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * b[2]
    ) * inv  # fmt: skip
    out[1] = (
        c01 * b[0] + (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * b[1]
        + (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * b[2]
    ) * inv  # fmt: skip
    out[2] = (
        c02 * b[0] + (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * b[1]
        + (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * b[2]
    ) * inv  # fmt: skip
    return det


@njit
def _joint_reference(t, x, xd, xdd, rp, elbow, det_tol, q, qd, qdd):
    """Fill q, qd, qdd (n, 3); return (status, sample index, value) of the first failure.

    Besides out-of-reach points and |det Jv| <= det_tol at a sample, it flags a joint path that
    is not continuous between samples: the step q_k - q_(k-1) must agree with the trapezoidal
    integral of qd (error O(K^3)) to within half its size. Passing through a singularity
    between two samples (e.g. across the joint-1 axis, where q1 flips by pi) fails this test.
    """
    n = x.shape[0]
    two_pi = 2.0 * math.pi
    b = np.empty(3)
    v = np.empty(3)
    for k in range(n):
        qk = _fara.ik(x[k], rp, elbow)
        if not (math.isfinite(qk[0]) and math.isfinite(qk[1]) and math.isfinite(qk[2])):
            return _OUT_OF_REACH, k, 0.0
        if k > 0:  # unwrap: stay within pi of the previous sample
            for j in range(3):
                qk[j] -= two_pi * math.floor((qk[j] - q[k - 1, j]) / two_pi + 0.5)
        J = _fara.jacobian(qk, rp)
        det = _solve3(J, xd[k], v)
        if not abs(det) > det_tol:
            return _SINGULAR, k, det
        Jd = _fara.jacobian_dot(qk, v, rp)
        for i in range(3):
            b[i] = xdd[k, i] - (Jd[i, 0] * v[0] + Jd[i, 1] * v[1] + Jd[i, 2] * v[2])
        a = np.empty(3)
        _solve3(J, b, a)
        for j in range(3):
            q[k, j] = qk[j]
            qd[k, j] = v[j]
            qdd[k, j] = a[j]
        if k > 0:
            h = t[k] - t[k - 1]
            for j in range(3):
                dq = q[k, j] - q[k - 1, j]
                trap = 0.5 * h * (qd[k, j] + qd[k - 1, j])
                if abs(dq - trap) > 1e-9 + 0.5 * max(abs(dq), abs(trap)):
                    return _JUMP, k, dq
    return _OK, -1, 0.0


def _compute(
    t: np.ndarray, spec: ReferenceSection, rp: np.ndarray, elbow: int
) -> tuple[np.ndarray, ...]:
    x, xd, xdd = cartesian_path(t, spec)
    x, xd, xdd = (np.ascontiguousarray(a) for a in (x, xd, xdd))
    n = t.shape[0]
    q, qd, qdd = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    status, k, val = _joint_reference(t, x, xd, xdd, rp, float(elbow), SINGULAR_DET_TOL, q, qd, qdd)
    if status == _OUT_OF_REACH:
        raise ValueError(
            f"reference path leaves the FARA AT2 workspace at t = {t[k]:.6g} s (sample {k}): "
            f"point {np.round(x[k], 6).tolist()} m is out of reach"
        )
    if status == _SINGULAR:
        raise ValueError(
            f"reference path passes through a kinematic singularity at t = {t[k]:.6g} s "
            f"(sample {k}): point {np.round(x[k], 6).tolist()} m, |det Jv| = {abs(val):.3g} "
            f"m^3 <= {SINGULAR_DET_TOL:g}"
        )
    if status == _JUMP:
        raise ValueError(
            f"reference path passes through or near a kinematic singularity between "
            f"t = {t[k - 1]:.6g} s and t = {t[k]:.6g} s (samples {k - 1}, {k}): the joint "
            f"reference jumps by {val:.3g} rad, inconsistent with its velocity"
        )
    return x, xd, xdd, q, qd, qdd


@functools.lru_cache(maxsize=8)
def _cached(time_key, spec: ReferenceSection, robot_key, elbow: int) -> Reference:
    duration, sample_time, n_steps = time_key
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    rp = np.array(robot_key, dtype=np.float64)
    x, xd, xdd, q, qd, qdd = _compute(t, spec, rp, elbow)
    return Reference(t=t, x=x, xd=xd, xdd=xdd, q=q, qd=qd, qdd=qdd)


def make_reference(scenario: Scenario) -> Reference:
    """Sample the scenario's path on its time grid and map it to joint space (analytic).

    Raises ``ValueError`` naming the time if the path leaves the workspace or comes within
    :data:`SINGULAR_DET_TOL` of a singularity. Results are cached per (time grid, path, robot);
    the returned arrays are read-only, so sharing them is safe.
    """
    robot = scenario.robot_model()
    time_key = (scenario.time.duration_s, scenario.time.sample_time_s, scenario.n_steps)
    return _cached(time_key, scenario.reference, tuple(robot.rp.tolist()), robot.elbow)


def initial_state(scenario: Scenario, reference: Reference) -> tuple[np.ndarray, np.ndarray]:
    """Plant initial state: ``q(0) = q_d(0) + initial.q_offset_rad``, ``qd(0) = initial.qd_rad_s``."""
    q0 = reference.q[0] + np.asarray(scenario.initial.q_offset_rad, dtype=np.float64)
    qd0 = np.array(scenario.initial.qd_rad_s, dtype=np.float64)
    return q0, qd0
