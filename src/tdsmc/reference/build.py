"""The reference of a scenario: its path sampled on the time grid and mapped to joint space
(the FARA AT2's closed form, any other robot's numerical IK, or a joint task sampled directly),
cached per (time grid, path, robot), and the initial state it implies."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..robots import fara_at2 as _fara
from ..robots import ik
from ..scenario import ReferenceSection, Scenario
from ..scenario.robot import _file_stamp, load_robot_cached
from .ik_checks import _CLOSED_FORM, PathChecks, _checks, _ik_problems
from .paths import Reference, ReferencePathError, _cached, _cached_joint, _pt, cartesian_path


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



@functools.lru_cache(maxsize=8)  # equivalent: a cache size  # pragma: no mutate
def _cached_ik(time_key, spec: ReferenceSection, section, stamp: int) -> Reference:
    duration, sample_time, n_steps = time_key
    robot = load_robot_cached(section)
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
        sec = scenario.robot
        return _cached_ik(time_key, scenario.reference, sec, _file_stamp(sec.urdf or sec.mjcf))
    robot = scenario.robot_model()
    return _cached(time_key, scenario.reference, tuple(robot.rp.tolist()), robot.elbow)



def initial_state(scenario: Scenario, reference: Reference) -> tuple[np.ndarray, np.ndarray]:
    """Plant initial state: ``q(0) = q_d(0) + initial.q_offset_rad``, ``qd(0) = initial.qd_rad_s``."""
    q0 = reference.q[0] + np.asarray(scenario.initial.q_offset_rad, dtype=np.float64)
    qd0 = np.array(scenario.initial.qd_rad_s, dtype=np.float64)
    return q0, qd0
