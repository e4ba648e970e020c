"""The desired trajectory's maths: the :class:`Reference` arrays, the sinusoidal Cartesian path
and joint task (:func:`cartesian_path`, :func:`joint_path`), and the FARA AT2's closed-form
joint reference (``q = IK(x)``, ``qd = Jv^-1 xd``, ``qdd = Jv^-1 (xdd - Jvdot qd)``; nothing
differentiated numerically) with its refusal rules: out of reach, singular, not continuous at
the sampling time (:class:`ReferencePathError`)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit
from ..robots import fara_at2 as _fara
from ..scenario import JointReferenceSection, ReferenceSection, ScenarioError
from ..section4 import sinusoids

SINGULAR_DET_TOL = 1e-9

_OK, _OUT_OF_REACH, _SINGULAR, _JUMP = 0, 1, 2, 3

#: Largest ``omega_i * sample_time`` (rad per sample) below which a discontinuous joint path is
#: blamed on the path (near a singularity) rather than on a sampling time too coarse for it.
_COARSE_PHASE_STEP = 0.1
_PAPER_SAMPLE_TIME = 0.001  # a path too fast even at the paper's sampling: blame omega


class ReferencePathError(ScenarioError):
    """The scenario's reference cannot be followed: out of reach, through a singularity, not
    continuous at the sampling time, or with non-finite derivatives. ``problem`` is the one
    message line (``<field>: ...``); ``kind``, ``t`` (s) and ``x`` (m) locate the first failure;
    ``more`` holds the other problems of the same path (``problems`` has them all).
    """

    def __init__(self, problem: str, kind: str, t: float, x: list[float],
                 more: tuple[str, ...] = ()) -> None:  # fmt: skip
        super().__init__([problem, *more])
        self.problem = problem
        self.kind = kind
        self.t = t
        self.x = x


@dataclass(frozen=True, eq=False)
class Reference:
    """Desired trajectory sampled on the scenario's time grid (read-only float64 arrays).

    ``t`` has shape (n,); ``x, xd, xdd`` (Cartesian tool point, m) have shape (n, 3) for a
    Cartesian path and (n, 0) for a joint-space task; ``q, qd, qdd`` (joints, rad) have shape
    (n, n_dof), row k at time ``t[k]``. ``ik``: the :class:`~tdsmc.robots.ik.IKPath` of a
    Cartesian path mapped by numerical IK (None for the FARA AT2's closed form and for a
    joint-space task).
    """

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    ik: object = None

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
    return sinusoids(t, spec.offset_m, spec.amplitude_m, spec.omega_rad_s, spec.phase_rad)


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
        if not (math.isfinite(qk[0]) and math.isfinite(qk[1]) and math.isfinite(qk[2])):  # equivalent index changes: ik() sets all three to NaN together  # pragma: no mutate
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
    with np.errstate(over="ignore", invalid="ignore"):  # overflows are reported below
        x, xd, xdd = cartesian_path(t, spec)
    x, xd, xdd = (np.ascontiguousarray(a) for a in (x, xd, xdd))
    n = t.shape[0]
    q, qd, qdd = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    status, k, val = _joint_reference(t, x, xd, xdd, rp, float(elbow), SINGULAR_DET_TOL, q, qd, qdd)
    if status != _OK:
        raise _path_error(status, k, val, t, x, spec, rp, elbow)
    for name, arr in (("qd", qd), ("qdd", qdd)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ReferencePathError(
                f"reference.omega_rad_s: got {list(spec.omega_rad_s)}; the joint "
                f"{'velocity' if name == 'qd' else 'acceleration'} of the path overflows at "
                f"t = {t[k]:.6g} s (amplitude * omega{'' if name == 'qd' else '^2'} too large "
                "for float64); expected a path with finite velocity and acceleration",
                "nonfinite", float(t[k]), _pt(x[k]),
            )  # fmt: skip
    return x, xd, xdd, q, qd, qdd


def _pt(x) -> list[float]:
    return [float(f"{v:.6g}") for v in np.asarray(x, dtype=np.float64)]


def _fmt_pt(x) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in np.asarray(x, dtype=np.float64)) + "]"


def _point_ok(x, rp, elbow) -> bool:
    """The point is reachable and away from singularities (on the scenario's elbow branch)."""
    x = np.asarray(x, dtype=np.float64)
    qk = _fara.ik(x, rp, float(elbow))
    if not np.all(np.isfinite(qk)):
        return False
    return abs(np.linalg.det(_fara.jacobian(qk, rp)[:3])) > SINGULAR_DET_TOL


def _path_error(status, k, val, t, x, spec, rp, elbow) -> ReferencePathError:
    """The message of a failed :func:`_joint_reference`: the field to change, the time, the point."""
    offset_ok = _point_ok(spec.offset_m, rp, elbow)
    field = "reference.offset_m" if not offset_ok else "reference.amplitude_m"
    value = list(spec.offset_m if not offset_ok else spec.amplitude_m)
    a1, a2, a3, d4 = (float(rp[i]) for i in (_fara.A1, _fara.A2, _fara.A3, _fara.D4))
    L3 = math.hypot(a3, d4)
    xk = x[k]
    if status == _OUT_OF_REACH:
        dist = math.hypot(math.hypot(xk[0], xk[1]) - a1, xk[2])
        text = (
            f"the path leaves the FARA AT2 workspace at t = {t[k]:.6g} s (sample {k}): x = {_fmt_pt(xk)} m "
            f"is {dist:.4g} m from the shoulder axis, the arm reaches {abs(a2 - L3):.4g} to "
            f"{a2 + L3:.4g} m; expected a path inside the workspace"
        )
        kind = "out_of_reach"
    elif status == _SINGULAR:
        text = (
            f"the path passes through a kinematic singularity at t = {t[k]:.6g} s (sample {k}): "
            f"x = {_fmt_pt(xk)} m, |det Jv| = {abs(val):.3g} m^3 <= {SINGULAR_DET_TOL:g} "
            "(on the joint-1 axis, or the arm fully stretched or folded); expected a path away "
            "from singularities"
        )
        kind = "singular"
    else:
        K = float(t[1] - t[0]) if len(t) > 1 else 0.0
        phase_step = max(spec.omega_rad_s) * K
        between = (
            f"between t = {t[k - 1]:.6g} s and t = {t[k]:.6g} s (samples {k - 1}, {k}, "
            f"x = {_fmt_pt(xk)} m): the joint reference jumps by {val:.3g} rad, inconsistent "
            "with its velocity"
        )
        if max(spec.omega_rad_s) * _PAPER_SAMPLE_TIME >= _COARSE_PHASE_STEP:
            field, value = "reference.omega_rad_s", list(spec.omega_rad_s)
            text = (
                f"the path is too fast for its sampling {between} (max omega * "
                f"time.sample_time_s = {phase_step:.3g} rad per sample); expected omega * "
                f"time.sample_time_s < {_COARSE_PHASE_STEP:g} rad"
            )
        elif phase_step >= _COARSE_PHASE_STEP:
            field, value = "time.sample_time_s", K
            text = (
                f"the sampling time is too coarse for the path {between} (max omega * "
                f"sample time = {phase_step:.3g} rad per sample); expected a sample time with "
                f"omega * sample time < {_COARSE_PHASE_STEP:g} rad"
            )
        else:
            text = (
                f"the path passes through or near a kinematic singularity {between}; expected "
                "a path away from singularities"
            )
        kind = "jump"
    return ReferencePathError(f"{field}: got {value!r}; {text}", kind, float(t[k]), _pt(xk))


@functools.lru_cache(maxsize=8)  # equivalent: a cache size  # pragma: no mutate
def _cached(time_key, spec: ReferenceSection, robot_key, elbow: int) -> Reference:
    duration, sample_time, n_steps = time_key
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    rp = np.array(robot_key, dtype=np.float64)
    x, xd, xdd, q, qd, qdd = _compute(t, spec, rp, elbow)
    return Reference(t=t, x=x, xd=xd, xdd=xdd, q=q, qd=qd, qdd=qdd)



def joint_path(t: np.ndarray | float, spec: JointReferenceSection):
    """``q_i = center_i + amplitude_i sin(omega_i t + phase_i)`` and its first two derivatives;
    ``t`` of shape (n,) gives arrays of shape (n, n_dof)."""
    return sinusoids(t, spec.center_rad, spec.amplitude_rad, spec.omega_rad_s, spec.phase_rad)


@functools.lru_cache(maxsize=8)  # equivalent: a cache size  # pragma: no mutate
def _cached_joint(time_key, spec: JointReferenceSection) -> Reference:
    duration, sample_time, n_steps = time_key
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    q, qd, qdd = (np.ascontiguousarray(a) for a in joint_path(t, spec))
    empty = np.zeros((n_steps, 0))
    return Reference(t=t, x=empty, xd=empty.copy(), xdd=empty.copy(), q=q, qd=qd, qdd=qdd)

