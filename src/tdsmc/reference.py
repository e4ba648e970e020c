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

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .robots import fara_at2 as _fara
from .scenario import JointReferenceSection, ReferenceSection, Scenario, ScenarioError

__all__ = [
    "SINGULAR_DET_TOL",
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

#: |det Jv| (m^3) below which a reference point is treated as singular. For the FARA AT2
#: ``det Jv = -r * a2 * L3 * sin(elbow angle)`` (``r`` the reach from the joint-1 axis); along
#: the paper's path it stays between 0.031 and 0.037 m^3.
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


@functools.lru_cache(maxsize=8)
def _cached(time_key, spec: ReferenceSection, robot_key, elbow: int) -> Reference:
    duration, sample_time, n_steps = time_key
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    rp = np.array(robot_key, dtype=np.float64)
    x, xd, xdd, q, qd, qdd = _compute(t, spec, rp, elbow)
    return Reference(t=t, x=x, xd=xd, xdd=xdd, q=q, qd=qd, qdd=qdd)


# ------------------------------------------------------------- Cartesian path of any other robot


_CLOSED_FORM = "FARA AT2 closed form"


@dataclass(frozen=True)
class PathChecks:
    """The worst point of each check of a Cartesian path (:func:`path_checks`), pass or fail.

    ``residual_m`` the largest ``||fk(q_k) - x_k||`` (m) at ``residual_t``; ``limit_*`` the
    joint nearest its position limits (``limit_margin`` = distance to the nearer limit, rad or
    m, negative outside; None when the robot gives no position limits); ``speed_*`` the joint
    with the largest ``|qd| / velocity limit`` (None without velocity limits); ``sigma_*`` the
    smallest singular value of the position Jacobian (m/rad) and where; ``threshold`` is
    :data:`tdsmc.robots.ik.SINGULAR_SIGMA_MIN`. Times in s, points in m.
    """

    frame: str
    solver: str
    residual_m: float
    residual_t: float
    limit_margin: float | None
    limit_joint: str | None
    limit_t: float | None
    limit_q: float | None
    limit_bound: float | None
    speed_ratio: float | None
    speed_joint: str | None
    speed_t: float | None
    speed_qd: float | None
    speed_limit: float | None
    sigma_min: float
    sigma_t: float
    sigma_x: tuple[float, ...]
    threshold: float

    def lines(self) -> list[str]:
        """Human-readable lines, one per check (``tdsmc check``)."""
        from .robots.ik import FAIL_TOL

        out = [
            f"IK ({self.solver}, frame {self.frame}): worst residual ||fk(q) - x|| = "
            f"{self.residual_m:.3g} m at t = {self.residual_t:.6g} s (<= {FAIL_TOL:g} needed)"
        ]
        if self.limit_margin is None:
            out.append("joint position limits: none given")
        else:
            out.append(
                f"joint position limits: smallest margin {self.limit_margin:.4g} (>= 0 needed), "
                f"joint {self.limit_joint} at t = {self.limit_t:.6g} s (q = {self.limit_q:.6g}, "
                f"limit {self.limit_bound:.6g})"
            )
        if self.speed_ratio is None:
            out.append("joint velocity limits: none given")
        else:
            out.append(
                f"joint velocity limits: largest |qd| / limit = {self.speed_ratio:.4g} (<= 1 "
                f"needed), joint {self.speed_joint} at t = {self.speed_t:.6g} s (|qd| = "
                f"{self.speed_qd:.4g}, limit {self.speed_limit:.4g})"
            )
        need = (f"the closed form refuses |det Jv| <= {SINGULAR_DET_TOL:g} m^3"
                if self.solver == _CLOSED_FORM else f">= {self.threshold:g} needed")  # fmt: skip
        out.append(
            f"singularity: smallest sigma_min(Jv) = {self.sigma_min:.4g} m/rad ({need}) at "
            f"t = {self.sigma_t:.6g} s, x = {_fmt_pt(self.sigma_x)} m"
        )
        return out


def _worst_limits(robot, t, q, qd):
    """``(margin, joint, t, q, bound)`` nearest the position limits and ``(ratio, joint, t, qd,
    limit)`` of the largest speed ratio, over the rows of ``q``, ``qd`` (None where the robot
    gives no such limits)."""
    names = robot.joint_names
    lo = np.asarray(robot.position_lower, dtype=np.float64)
    hi = np.asarray(robot.position_upper, dtype=np.float64)
    vmax = np.asarray(robot.velocity_limit, dtype=np.float64)
    pos = spd = None
    bounded = np.isfinite(lo) & np.isfinite(hi)
    if bounded.any() and q.shape[0]:
        m_lo = np.where(bounded, q - np.where(bounded, lo, 0.0), np.inf)
        m_hi = np.where(bounded, np.where(bounded, hi, 0.0) - q, np.inf)
        margin = np.minimum(m_lo, m_hi)
        k, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
        bound = lo[j] if m_lo[k, j] <= m_hi[k, j] else hi[j]
        pos = (float(margin[k, j]), names[j], float(t[k]), float(q[k, j]), float(bound))
    limited = np.isfinite(vmax) & (vmax > 0)
    if limited.any() and qd.shape[0]:
        ratio = np.where(limited, np.abs(qd) / np.where(limited, vmax, 1.0), -np.inf)
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        spd = (float(ratio[k, j]), names[j], float(t[k]), float(abs(qd[k, j])), float(vmax[j]))
    return pos, spd


def _checks(robot, frame, solver, t, x, q, qd, residual, sigma) -> PathChecks:
    from .robots.ik import SINGULAR_SIGMA_MIN

    pos, spd = _worst_limits(robot, t, q, qd)
    kr = int(np.argmax(residual))
    ks = int(np.argmin(sigma))
    p = pos or (None,) * 5
    v = spd or (None,) * 5
    return PathChecks(
        frame=frame, solver=solver, residual_m=float(residual[kr]), residual_t=float(t[kr]),
        limit_margin=p[0], limit_joint=p[1], limit_t=p[2], limit_q=p[3], limit_bound=p[4],
        speed_ratio=v[0], speed_joint=v[1], speed_t=v[2], speed_qd=v[3], speed_limit=v[4],
        sigma_min=float(sigma[ks]), sigma_t=float(t[ks]), sigma_x=tuple(_pt(x[ks])),
        threshold=SINGULAR_SIGMA_MIN,
    )  # fmt: skip


def path_checks(scenario: Scenario, reference: Reference | None = None) -> PathChecks | None:
    """The worst point of each check of the scenario's Cartesian path (None for a joint-space
    task): the IK residual, the joint position and velocity limits, the distance to singularity.
    For a numerical-IK path these are the checks :func:`make_reference` applied; for the FARA
    AT2's closed form they are evaluated here (its own refusal rules are
    :data:`SINGULAR_DET_TOL` and continuity; the paper gives no joint limits)."""
    ref = make_reference(scenario) if reference is None else reference
    if ref.x.shape[1] == 0:
        return None
    if ref.ik is not None:
        path = ref.ik
        robot = scenario.robot_info()
        return _checks(robot, path.frame, "numerical, damped least squares", ref.t, ref.x,
                       ref.q, ref.qd, path.residual_m, path.sigma_min)  # fmt: skip
    fara = scenario.robot_model()
    rp = fara.rp
    residual = np.empty(ref.n_samples)
    sigma = np.empty(ref.n_samples)
    for k in range(ref.n_samples):
        q = np.ascontiguousarray(ref.q[k])
        residual[k] = np.linalg.norm(_fara.fk(q, rp) - ref.x[k])
        sigma[k] = np.linalg.svd(_fara.jacobian(q, rp)[:3], compute_uv=False)[-1]
    robot = scenario.robot_info()
    return _checks(robot, "tool", _CLOSED_FORM, ref.t, ref.x, ref.q, ref.qd,
                   residual, sigma)  # fmt: skip


def _ik_problems(path, robot, spec: ReferenceSection, t, x) -> list[tuple[str, str, int]]:
    """``(message, kind, sample)`` of every problem of an IK path, the first failure first."""
    from .robots import ik

    out: list[tuple[str, str, int]] = []
    n = path.n_solved
    name = robot.name
    if path.status != "ok":
        k = path.fail_index
        xk = x[k]
        if path.status == "not_converged" and not path.residual_m[k] <= ik.FAIL_TOL:
            _, off_res = ik.solve_point(robot, spec.offset_m, frame=path.frame)
            field = "reference.offset_m" if not off_res <= ik.FAIL_TOL else "reference.amplitude_m"
            value = list(spec.offset_m if field.endswith("offset_m") else spec.amplitude_m)
            origin, radius = ik.reach(robot, path.frame)
            dist = float(np.linalg.norm(xk - origin))
            where = "beyond" if dist > radius else "within"
            text = (
                f"the path leaves the workspace of {name} at t = {t[k]:.6g} s (sample {k}): "
                f"x = {_fmt_pt(xk)} m is not reached by the IK (residual "
                f"{path.residual_m[k]:.3g} m after {path.iterations[k]} iterations); it is "
                f"{dist:.4g} m from the first joint (at {_fmt_pt(origin)} m), {where} the arm's "
                f"reach of at most {radius:.4g} m; expected a path inside the workspace"
            )
            out.append((f"{field}: got {value!r}; {text}", "out_of_reach", k))
        elif path.status == "not_converged":
            out.append((
                f"reference: got {_show_ref(spec)}; the IK's redundancy resolution does not "
                f"converge at t = {t[k]:.6g} s (sample {k}, x = {_fmt_pt(xk)} m): "
                f"||N (r - q)|| = {path.null_residual[k]:.3g} after {path.iterations[k]} "
                "iterations; expected a path the nearest posture to the rest posture follows",
                "not_converged", k))  # fmt: skip
        elif path.status == "kkt_singular":
            out.append((
                f"reference: got {_show_ref(spec)}; the path reaches a singularity of the IK at "
                f"t = {t[k]:.6g} s (sample {k}, x = {_fmt_pt(xk)} m): sigma_min(Jv) = "
                f"{path.sigma_min[k]:.3g} m/rad, or the posture nearest the rest posture stops "
                "being unique there; expected a path away from singularities",
                "singular", k))  # fmt: skip
        else:  # jump
            K = float(t[k] - t[k - 1])
            phase_step = max(spec.omega_rad_s) * K
            text = (
                f"between t = {t[k - 1]:.6g} s and t = {t[k]:.6g} s (samples {k - 1}, {k}, "
                f"x = {_fmt_pt(xk)} m) the joint path jumps, inconsistent with its velocity"
            )
            if phase_step >= _COARSE_PHASE_STEP:
                out.append((
                    f"time.sample_time_s: got {K!r}; the sampling time is too coarse for the "
                    f"path: {text} (max omega * sample time = {phase_step:.3g} rad per "
                    f"sample); expected omega * sample time < {_COARSE_PHASE_STEP:g} rad",
                    "jump", k))  # fmt: skip
            else:
                out.append((
                    f"reference: got {_show_ref(spec)}; {text}: the IK changes branch near a "
                    "singularity; expected a path away from singularities", "jump", k))  # fmt: skip
    q, qd = path.q[:n], path.qd[:n]
    pos, spd = _worst_limits(robot, t[:n], q, qd)
    if pos is not None and pos[0] < 0.0:
        margin, joint, tk, qv, bound = pos
        k = int(np.searchsorted(t, tk))
        out.append((
            f"reference: got {_show_ref(spec)}; the joint path leaves joint {joint}'s position "
            f"limit {bound:.6g} at t = {tk:.6g} s (x = {_fmt_pt(x[k])} m): q = {qv:.6g}, "
            f"{-margin:.4g} beyond it (the worst point); expected a path whose IK solution "
            f"stays inside every joint's limits", "joint_limit", k))  # fmt: skip
    if spd is not None and spd[0] > 1.0:
        _, joint, tk, v, vmax = spd
        k = int(np.searchsorted(t, tk))
        out.append((
            f"reference.omega_rad_s: got {list(spec.omega_rad_s)!r}; the joint path exceeds "
            f"joint {joint}'s velocity limit at t = {tk:.6g} s (x = {_fmt_pt(x[k])} m): |qd| = "
            f"{v:.4g} > {vmax:.4g} (the worst point); expected a slower path (smaller omega or "
            "amplitude) or one farther from singularities", "velocity_limit", k))  # fmt: skip
    if n:
        ks = int(np.argmin(path.sigma_min[:n]))
        if path.sigma_min[ks] < ik.SINGULAR_SIGMA_MIN:
            out.append((
                f"reference: got {_show_ref(spec)}; the path comes too close to a singularity at "
                f"t = {t[ks]:.6g} s, x = {_fmt_pt(x[ks])} m: the smallest singular value of the "
                f"position Jacobian is {path.sigma_min[ks]:.3g} m/rad < {ik.SINGULAR_SIGMA_MIN:g} "
                "(tdsmc.robots.ik.SINGULAR_SIGMA_MIN; the worst point); expected a path away "
                "from singularities", "singular", ks))  # fmt: skip
    return out


def _show_ref(spec: ReferenceSection) -> str:
    return f"offset_m = {list(spec.offset_m)!r}, amplitude_m = {list(spec.amplitude_m)!r}"


@functools.lru_cache(maxsize=8)
def _cached_ik(time_key, spec: ReferenceSection, section, stamp: int) -> Reference:
    from .robots import ik
    from .scenario import _load_robot_cached

    duration, sample_time, n_steps = time_key
    robot = _load_robot_cached(section, stamp)
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    with np.errstate(over="ignore", invalid="ignore"):  # overflows are reported below
        x, xd, xdd = (np.ascontiguousarray(a) for a in cartesian_path(t, spec))
    for name, arr in (("x", x), ("xd", xd), ("xdd", xdd)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ReferencePathError(
                f"reference.amplitude_m: got {list(spec.amplitude_m)}; the path's "
                f"{ {'x': 'position', 'xd': 'velocity', 'xdd': 'acceleration'}[name]} overflows "
                f"at t = {t[k]:.6g} s (amplitude * omega^i too large for float64); expected a "
                "path with finite position, velocity and acceleration",
                "nonfinite", float(t[k]), [math.nan] * 3,
            )  # fmt: skip
    path = ik.solve_path(robot, t, x, xd, xdd)
    problems = _ik_problems(path, robot, spec, t, x)
    if problems:
        first, kind, k = problems[0]
        raise ReferencePathError(first, kind, float(t[k]), _pt(x[k]),
                                 tuple(p[0] for p in problems[1:]))  # fmt: skip
    return Reference(t=t, x=x, xd=xd, xdd=xdd, q=np.array(path.q), qd=np.array(path.qd),
                     qdd=np.array(path.qdd), ik=path)  # fmt: skip


def default_cartesian_task(robot) -> dict:
    """The default Cartesian task of ``robot`` (a :func:`tdsmc.load_robot` robot), as a
    ``[reference]`` table: the paper's ellipse (section 4: amplitudes 0.02, 0.1, 0.1 m,
    frequencies 1, 1, 0.5 rad/s, phases 0, 0, pi/2) in the robot's base frame, placed so that it
    starts, at t = 0, at the end-effector point of the robot's rest posture
    (:func:`tdsmc.robots.ik.rest_posture`, the documented home posture of a bundled arm):
    ``offset = fk(rest) - amplitude * sin(phase)``, rounded to the micrometre. The joint path then
    starts at the rest posture and the ellipse spans 0.2 m below it and 0.1 m to each side."""
    from .robots import ik

    paper = ReferenceSection()
    amp = np.asarray(paper.amplitude_m, dtype=np.float64)
    ph = np.asarray(paper.phase_rad, dtype=np.float64)
    x0 = robot.fk(ik.rest_posture(robot))
    offset = x0 - amp * np.sin(ph)
    return {
        "offset_m": [round(float(v), 6) + 0.0 for v in offset],
        "amplitude_m": list(paper.amplitude_m),
        "omega_rad_s": list(paper.omega_rad_s),
        "phase_rad": list(paper.phase_rad),
    }


def joint_path(t: np.ndarray | float, spec: JointReferenceSection):
    """``q_i = center_i + amplitude_i sin(omega_i t + phase_i)`` and its first two derivatives;
    ``t`` of shape (n,) gives arrays of shape (n, n_dof)."""
    tt = np.asarray(t, dtype=np.float64)
    c = np.asarray(spec.center_rad, dtype=np.float64)
    amp = np.asarray(spec.amplitude_rad, dtype=np.float64)
    w = np.asarray(spec.omega_rad_s, dtype=np.float64)
    ph = np.asarray(spec.phase_rad, dtype=np.float64)
    arg = tt[..., None] * w + ph
    s, co = np.sin(arg), np.cos(arg)
    return c + amp * s, amp * w * co, -amp * w * w * s


@functools.lru_cache(maxsize=8)
def _cached_joint(time_key, spec: JointReferenceSection) -> Reference:
    duration, sample_time, n_steps = time_key
    t = np.arange(n_steps, dtype=np.float64) * sample_time
    q, qd, qdd = (np.ascontiguousarray(a) for a in joint_path(t, spec))
    empty = np.zeros((n_steps, 0))
    return Reference(t=t, x=empty, xd=empty.copy(), xdd=empty.copy(), q=q, qd=qd, qdd=qdd)


def make_reference(scenario: Scenario) -> Reference:
    """Sample the scenario's path on its time grid and map it to joint space (analytic).

    Raises :class:`ReferencePathError` (a :class:`~tdsmc.scenario.ScenarioError`, so a
    ``ValueError``) naming the field to change and the time if the path leaves the workspace,
    comes within :data:`SINGULAR_DET_TOL` of a singularity, is not continuous at the sampling
    time or has non-finite derivatives. Results are cached per (time grid, path, robot);
    the returned arrays are read-only, so sharing them is safe. A ``[joint_reference]`` task is
    sampled directly (:func:`joint_path`; its limits are checked when the scenario is built).
    """
    time_key = (scenario.time.duration_s, scenario.time.sample_time_s, scenario.n_steps)
    if scenario.joint_reference is not None:
        return _cached_joint(time_key, scenario.joint_reference)
    if scenario.robot.model != "fara_at2":
        from .scenario import _file_stamp

        sec = scenario.robot
        return _cached_ik(time_key, scenario.reference, sec, _file_stamp(sec.urdf or sec.mjcf))
    robot = scenario.robot_model()
    return _cached(time_key, scenario.reference, tuple(robot.rp.tolist()), robot.elbow)


# ------------------------------------------------------------------ default tasks of a robot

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
PAPER_OFFSET = (0.15, -0.08, 0.10)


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
    from .scenario import _file_stamp, _load_robot_cached

    robot = _load_robot_cached(section, _file_stamp(section.urdf or section.mjcf))
    n = robot.n_dof
    eff = np.asarray(robot.effort_limit, dtype=np.float64)
    from .robots.loader import BUNDLED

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


def check_joint_task(spec: JointReferenceSection, robot) -> list:
    """Problems of a joint task for ``robot``, in the scenario's ``(loc, value, expected)`` form:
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
        if c - a < lo[i] or c + a > hi[i]:
            problems.append((("joint_reference", "amplitude_rad", i), a,
                             f"center +- amplitude inside joint {name}'s limits [{lo[i]:.6g}, "
                             f"{hi[i]:.6g}] rad (center {c:.6g})"))  # fmt: skip
        if a * w > vmax[i]:
            problems.append((("joint_reference", "omega_rad_s", i), w,
                             f"a peak speed amplitude * omega = {a * w:.6g} rad/s <= joint "
                             f"{name}'s velocity limit {vmax[i]:.6g} rad/s"))  # fmt: skip
    return problems


def initial_state(scenario: Scenario, reference: Reference) -> tuple[np.ndarray, np.ndarray]:
    """Plant initial state: ``q(0) = q_d(0) + initial.q_offset_rad``, ``qd(0) = initial.qd_rad_s``."""
    q0 = reference.q[0] + np.asarray(scenario.initial.q_offset_rad, dtype=np.float64)
    qd0 = np.array(scenario.initial.qd_rad_s, dtype=np.float64)
    return q0, qd0
