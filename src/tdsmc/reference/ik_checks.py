"""The checks of a Cartesian path mapped by inverse kinematics: the worst point of each
(:class:`PathChecks`, what ``tdsmc check`` prints) and the problems that refuse a path
(reach, convergence, singularity, continuity, joint position and velocity limits), each naming
the field to change and the first time it fails."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robots import ik
from ..scenario import ReferenceSection
from .paths import _COARSE_PHASE_STEP, SINGULAR_DET_TOL, _fmt_pt, _pt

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
        out = [
            f"IK ({self.solver}, frame {self.frame}): worst residual ||fk(q) - x|| = "
            f"{self.residual_m:.3g} m at t = {self.residual_t:.6g} s (<= {ik.FAIL_TOL:g} needed)"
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
        # finite stand-ins for the unbounded joints' limits, masked out below (any value is
        # equivalent: no mutation of them is observable)
        lo_f, hi_f = np.where(bounded, lo, 0.0), np.where(bounded, hi, 0.0)  # pragma: no mutate
        m_lo = np.where(bounded, q - lo_f, np.inf)
        m_hi = np.where(bounded, hi_f - q, np.inf)
        margin = np.minimum(m_lo, m_hi)
        k, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
        bound = lo[j] if m_lo[k, j] <= m_hi[k, j] else hi[j]
        pos = (float(margin[k, j]), names[j], float(t[k]), float(q[k, j]), float(bound))
    limited = np.isfinite(vmax) & (vmax > 0)
    if limited.any() and qd.shape[0]:
        vmax_f = np.where(limited, vmax, 1.0)  # masked out below: equivalent  # pragma: no mutate
        ratio = np.where(limited, np.abs(qd) / vmax_f, -np.inf)
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        spd = (float(ratio[k, j]), names[j], float(t[k]), float(abs(qd[k, j])), float(vmax[j]))
    return pos, spd


def _checks(robot, frame, solver, t, x, q, qd, residual, sigma) -> PathChecks:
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
        threshold=ik.SINGULAR_SIGMA_MIN,
    )  # fmt: skip




def _ik_problems(path, robot, spec: ReferenceSection, t, x) -> list[tuple[str, str, int]]:
    """``(message, kind, sample)`` of every problem of an IK path, the first failure first."""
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
            where = "beyond" if dist > radius else "within"  # dist == radius exactly: equivalent  # pragma: no mutate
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
            f"reference: got {_show_ref(spec)}; the joint path leaves the position limit "
            f"{bound:.6g} of joint {joint!r} at t = {tk:.6g} s (x = {_fmt_pt(x[k])} m): q = {qv:.6g}, "
            f"{-margin:.4g} beyond it (the worst point); expected a path whose IK solution "
            f"stays inside every joint's limits", "joint_limit", k))  # fmt: skip
    if spd is not None and spd[0] > 1.0:
        _, joint, tk, v, vmax = spd
        k = int(np.searchsorted(t, tk))
        out.append((
            f"reference.omega_rad_s: got {list(spec.omega_rad_s)!r}; the joint path exceeds "
            f"the velocity limit of joint {joint!r} at t = {tk:.6g} s (x = {_fmt_pt(x[k])} m): |qd| = "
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

