"""tdsmc.reference pinned: the initial state's sign, the joint reference of the FARA AT2 against
an independent linear solve and its refusal rules (which field, which kind, which time), the
Cartesian path's checks on both sides of each bound, every IK status mapped to its problem
(a path the IK did not solve is never accepted), the default Cartesian task by hand. Short
paths, so that it is fast also in pure Python (scripts/mutate.py)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tdsmc import Scenario
from tdsmc.reference import (
    Reference,
    ReferencePathError,
    cartesian_path,
    default_cartesian_task,
    initial_state,
    joint_path,
    make_reference,
    path_checks,
)
from tdsmc.reference import ik_checks as IC
from tdsmc.reference import paths as PA
from tdsmc.robots import fara_at2 as _fara
from tdsmc.robots import ik
from tdsmc.scenario import JointReferenceSection, ReferenceSection

SHORT = {"time.duration_s": 0.05, "metrics.rmse_window_s": [0.0, 0.05]}


def short(over=None) -> Scenario:
    return Scenario().with_overrides({**SHORT, **(over or {})})


# ------------------------------------------------------------------------------ initial state


def test_initial_state_is_the_reference_plus_the_offset():
    sc = short({"initial.q_offset_rad": [0.1, -0.2, 0.3], "initial.qd_rad_s": [1.0, 2.0, -3.0]})
    ref = make_reference(sc)
    q0, qd0 = initial_state(sc, ref)
    np.testing.assert_array_equal(q0, ref.q[0] + np.array([0.1, -0.2, 0.3]))
    assert not np.allclose(q0, ref.q[0] - np.array([0.1, -0.2, 0.3]))
    np.testing.assert_array_equal(qd0, [1.0, 2.0, -3.0])
    qd0[0] = 5.0  # a fresh array
    assert sc.initial.qd_rad_s[0] == 1.0


# ------------------------------------------------------------------------------ paths


def test_solve3_is_a_linear_solve():
    rng = np.random.default_rng(1)
    for _ in range(5):
        A = rng.standard_normal((3, 3))
        b = rng.standard_normal(3)
        out = np.empty(3)
        det = PA._solve3(A, b, out)
        assert det == pytest.approx(np.linalg.det(A), rel=1e-12)
        np.testing.assert_allclose(out, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    out = np.full(3, 7.0)
    assert PA._solve3(np.ones((3, 3)), np.ones(3), out) == 0.0
    assert (out == 7.0).all()


def test_fara_joint_reference_is_ik_and_jacobian_solves():
    sc = short()
    ref = make_reference(sc)
    rp = sc.robot_model().rp
    assert ref.x.shape == (51, 3) and ref.q.shape == (51, 3) and len(ref) == ref.n_samples == 51
    x, xd, xdd = cartesian_path(ref.t, sc.reference)
    np.testing.assert_array_equal(ref.x, x)
    for k in (0, 17, 50):
        q = ref.q[k]
        np.testing.assert_allclose(_fara.fk(np.ascontiguousarray(q), rp), x[k], atol=1e-13)
        J = _fara.jacobian(np.ascontiguousarray(q), rp)[:3]
        np.testing.assert_allclose(J @ ref.qd[k], xd[k], atol=1e-12)
        Jd = _fara.jacobian_dot(np.ascontiguousarray(q), np.ascontiguousarray(ref.qd[k]), rp)[:3]
        np.testing.assert_allclose(J @ ref.qdd[k] + Jd @ ref.qd[k], xdd[k], atol=1e-11)
    assert ref.ik is None and not ref.q.flags.writeable
    assert make_reference(sc) is ref


def test_reference_checks_its_arrays():
    t = np.zeros(3)
    good = dict(t=t, x=np.zeros((3, 3)), xd=np.zeros((3, 3)), xdd=np.zeros((3, 3)),
                q=np.zeros((3, 2)), qd=np.zeros((3, 2)), qdd=np.zeros((3, 2)))  # fmt: skip
    r = Reference(**good)
    assert r.n_samples == 3 and len(r) == 3 and not r.t.flags.writeable
    with pytest.raises(ValueError, match=r"Reference.q: expected float64 with 3 rows"):
        Reference(**{**good, "q": np.zeros((2, 2))})
    with pytest.raises(ValueError, match=r"Reference.qd: expected float64"):
        Reference(**{**good, "qd": np.zeros((3, 2), dtype=np.float32)})


def _err(over) -> ReferencePathError:
    with pytest.raises(ReferencePathError) as e:
        make_reference(short(over))
    return e.value


def test_out_of_reach_names_the_offset_or_the_amplitude():
    # the offset itself out of reach: blame the offset
    e = _err({"reference.offset_m": [2.0, 0.0, 0.26]})
    assert e.kind == "out_of_reach" and e.t == 0.0
    assert e.problem.startswith("reference.offset_m: got [2.0, 0.0, 0.26]; the path leaves")
    assert "is 1.885 m from the shoulder axis, the arm reaches 0.05999 to 0.57 m" in e.problem
    # the offset inside, the path leaving: blame the amplitude (at 50 ms: 30 * sin(0.05) > 0.6)
    e = _err({"reference.amplitude_m": [30.0, 0.0, 0.0]})
    assert e.kind == "out_of_reach" and 0.0 < e.t <= 0.05
    assert e.problem.startswith("reference.amplitude_m: got [30.0, 0.0, 0.0];")


def test_singular_and_jump_and_the_field_they_name():
    axis = {"reference.offset_m": [0.0, 0.0, 0.26], "reference.amplitude_m": [0.2, 0.0, 0.0],
            "reference.omega_rad_s": [0.5, 0.0, 0.0]}  # fmt: skip
    e = _err({**axis, "reference.phase_rad": [0.0, 0.0, 0.0]})
    assert e.kind == "singular" and e.t == 0.0
    assert e.problem.startswith("reference.offset_m: got [0.0, 0.0, 0.26]; the path passes "
                                "through a kinematic singularity at t = 0 s (sample 0)")  # fmt: skip
    # across the axis between two samples (X = 0.2 cos(w t)): a jump
    e = _err({**axis, "reference.phase_rad": [math.pi / 2, 0.0, 0.0],
              "reference.omega_rad_s": [50.0, 0.0, 0.0]})  # fmt: skip
    assert e.kind == "jump" and e.problem.startswith("reference.offset_m: got [0.0, 0.0, 0.26];")
    assert "passes through or near a kinematic singularity between t = 0.031 s" in e.problem
    # ... by a path too fast even at 1 ms: blame omega
    e = _err({**axis, "reference.phase_rad": [math.pi / 2, 0.0, 0.0],
              "reference.omega_rad_s": [100.0, 0.0, 0.0]})  # fmt: skip
    assert e.kind == "jump" and e.problem.startswith("reference.omega_rad_s: got [100.0, 0.0, 0.0];")
    assert "too fast for its sampling" in e.problem


def test_jump_blames_a_coarse_sample_time():
    sc = Scenario().with_overrides({"time.duration_s": 2.0, "time.sample_time_s": 0.05,
                                    "metrics.rmse_window_s": [0.0, 2.0],
                                    "metrics.chattering_cutoff_hz": 5.0,
                                    "reference.omega_rad_s": [40.0, 40.0, 20.0]})  # fmt: skip
    with pytest.raises(ReferencePathError) as e:
        make_reference(sc)
    assert e.value.kind == "jump"
    assert e.value.problem.startswith("time.sample_time_s: got 0.05; the sampling time is too coarse")


def test_point_ok():
    rp = Scenario().robot_model().rp
    assert PA._point_ok([0.43, 0.0, 0.26], rp, -1)
    assert not PA._point_ok([2.0, 0.0, 0.26], rp, -1)
    assert not PA._point_ok([0.0, 0.0, 0.26], rp, -1)  # on the joint-1 axis


def test_pt_and_fmt_pt():
    assert PA._pt([0.1234567, 1.0]) == [0.123457, 1.0]
    assert PA._fmt_pt([0.1234567, 2.0]) == "[0.123457, 2]"
    assert PA.SINGULAR_DET_TOL == 1e-9 and PA._COARSE_PHASE_STEP == 0.1


def test_joint_path_and_its_reference():
    spec = JointReferenceSection(center_rad=(0.1, -0.2), amplitude_rad=(0.3, 0.0),
                                 omega_rad_s=(2.0, 1.0), phase_rad=(0.5, 0.0))  # fmt: skip
    t = np.array([0.0, 0.3])
    q, qd, qdd = joint_path(t, spec)
    np.testing.assert_allclose(q[:, 0], 0.1 + 0.3 * np.sin(2 * t + 0.5))
    np.testing.assert_allclose(qd[:, 0], 0.6 * np.cos(2 * t + 0.5))
    np.testing.assert_allclose(qdd[:, 0], -1.2 * np.sin(2 * t + 0.5))
    np.testing.assert_allclose(q[:, 1], -0.2)
    ref = PA._cached_joint((0.3, 0.1, 4), spec)
    assert ref.x.shape == (4, 0) and ref.q.shape == (4, 2)
    np.testing.assert_allclose(ref.t, [0.0, 0.1, 0.2, 0.3])


# ------------------------------------------------------------------------------ path checks


def ur5_cartesian(over=None) -> Scenario:
    rb = Scenario.for_robot("ur5").robot_info()
    task = default_cartesian_task(rb)
    d = {"robot": {"model": "ur5"}, "reference": task, "time": {"duration_s": 0.02},
         "metrics": {"rmse_window_s": [0.0, 0.02]}}  # fmt: skip
    sc = Scenario.from_dict(d)
    return sc.with_overrides(over) if over else sc


def test_default_cartesian_task_by_hand():
    rb = Scenario.for_robot("ur5").robot_info()
    task = default_cartesian_task(rb)
    x0 = rb.fk(ik.rest_posture(rb))
    amp = np.array([0.02, 0.1, 0.1])
    ph = np.array([0.0, 0.0, math.pi / 2])
    assert task["offset_m"] == [round(float(v), 6) for v in x0 - amp * np.sin(ph)]
    assert task["amplitude_m"] == [0.02, 0.1, 0.1] and task["omega_rad_s"] == [1.0, 1.0, 0.5]
    assert task["phase_rad"] == [0.0, 0.0, math.pi / 2]


def test_path_checks_of_a_numerical_ik_path():
    sc = ur5_cartesian()
    ref = make_reference(sc)
    assert ref.ik is not None and ref.ik.status == "ok"
    c = path_checks(sc)
    assert c.solver == "numerical, damped least squares" and c.frame == "tool0"
    assert c.residual_m == float(np.max(ref.ik.residual_m))
    ks = int(np.argmin(ref.ik.sigma_min))
    assert c.sigma_min == float(ref.ik.sigma_min[ks]) and c.sigma_t == float(ref.t[ks])
    rb = sc.robot_info()
    lo, hi = np.asarray(rb.position_lower), np.asarray(rb.position_upper)
    margin = np.minimum(ref.q - lo, hi - ref.q)
    assert c.limit_margin == pytest.approx(margin.min(), abs=0)
    k, j = np.unravel_index(np.argmin(margin), margin.shape)
    assert (c.limit_joint, c.limit_t, c.limit_q) == (rb.joint_names[j], ref.t[k], ref.q[k, j])
    assert c.limit_bound == (lo[j] if ref.q[k, j] - lo[j] <= hi[j] - ref.q[k, j] else hi[j])
    ratio = np.abs(ref.qd) / np.asarray(rb.velocity_limit)
    assert c.speed_ratio == pytest.approx(ratio.max(), abs=0)
    k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
    assert c.speed_joint == rb.joint_names[j] and c.speed_t == ref.t[k]
    assert c.speed_qd == abs(ref.qd[k, j]) and c.speed_limit == rb.velocity_limit[j]
    assert c.residual_t == ref.t[int(np.argmax(ref.ik.residual_m))]
    assert c.sigma_x == tuple(PA._pt(ref.x[ks]))
    assert c.threshold == ik.SINGULAR_SIGMA_MIN
    lines = c.lines()
    assert len(lines) == 4 and lines[0].startswith("IK (numerical, damped least squares, frame tool0)")
    assert lines[3].endswith(f"x = {PA._fmt_pt(ref.x[ks])} m")


def test_path_checks_of_the_closed_form_and_a_joint_task():
    sc = short()
    c = path_checks(sc)
    assert c.solver == IC._CLOSED_FORM and c.residual_m < 1e-14
    assert c.limit_margin is None and c.speed_ratio is None
    ref = make_reference(sc)
    rp = sc.robot_model().rp
    s = [np.linalg.svd(_fara.jacobian(np.ascontiguousarray(q), rp)[:3], compute_uv=False)[-1]
         for q in ref.q]  # fmt: skip
    assert c.sigma_min == pytest.approx(min(s), rel=1e-12)
    lines = c.lines()
    assert lines[1] == "joint position limits: none given"
    assert lines[2] == "joint velocity limits: none given"
    assert "the closed form refuses |det Jv| <= 1e-09 m^3" in lines[3]
    with pytest.raises(AttributeError):  # frozen: a check's result cannot be edited after it
        c.sigma_min = 1.0
    assert hash(c) == hash(path_checks(sc))
    assert path_checks(Scenario.for_robot("ur5", time__duration_s=0.01,
                                          metrics__rmse_window_s=[0, 0.01])) is None


def test_worst_limits_both_sides():
    rb = SimpleNamespace(joint_names=("a", "b"), position_lower=np.array([-1.0, -np.inf]),
                         position_upper=np.array([2.0, np.inf]),
                         velocity_limit=np.array([2.0, 0.0]))  # fmt: skip
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0, 50.0], [1.5, -50.0], [-0.9, 0.0]])
    qd = np.array([[1.0, 9.0], [-1.5, 9.0], [0.5, 9.0]])
    pos, spd = IC._worst_limits(rb, t, q, qd)
    assert pos == (pytest.approx(0.1), "a", 2.0, -0.9, -1.0)
    assert spd == (0.75, "a", 1.0, 1.5, 2.0)
    q2 = np.array([[1.9, 0.0]])
    pos, _ = IC._worst_limits(rb, t[:1], q2, qd[:1])
    assert pos[4] == 2.0 and pos[0] == pytest.approx(0.1)
    q3 = np.array([[0.5, 0.0]])  # equally far from both: the lower bound reported
    pos, _ = IC._worst_limits(rb, t[:1], q3, qd[:1])
    assert pos[4] == -1.0
    none = SimpleNamespace(joint_names=("a",), position_lower=np.array([-np.inf]),
                           position_upper=np.array([np.inf]), velocity_limit=np.array([np.inf]))  # fmt: skip
    assert IC._worst_limits(none, t, q[:, :1], qd[:, :1]) == (None, None)
    assert IC._worst_limits(rb, t[:0], q[:0], qd[:0]) == (None, None)


# ------------------------------------------------------------------------------ IK problems


def _path(sc, **kw):
    ref = make_reference(sc)
    p = ref.ik
    n = ref.n_samples
    base = dict(status="ok", fail_index=-1, n_solved=n, frame=p.frame, q=np.array(p.q),
                qd=np.array(p.qd), residual_m=np.array(p.residual_m),
                iterations=np.array(p.iterations), null_residual=np.array(p.null_residual),
                sigma_min=np.array(p.sigma_min))  # fmt: skip
    base.update(kw)
    return SimpleNamespace(**base), ref


def _problems(sc, **kw):
    path, ref = _path(sc, **kw)
    return IC._ik_problems(path, sc.robot_info(), sc.reference, ref.t, ref.x)


def test_an_ok_path_has_no_problem():
    assert _problems(ur5_cartesian()) == []


def test_every_failed_ik_status_is_a_problem():
    sc = ur5_cartesian()
    res = np.zeros(21)
    res[5] = 1e-3
    out = _problems(sc, status="not_converged", fail_index=5, residual_m=res, n_solved=5)
    assert [(p[1], p[2]) for p in out] == [("out_of_reach", 5)]
    assert out[0][0].startswith("reference.amplitude_m: got [0.02, 0.1, 0.1]; the path leaves the "
                                "workspace of ur5 at t = 0.005 s (sample 5)")  # fmt: skip
    assert "within the arm's reach" in out[0][0]
    # residual at the tolerance: converged in position, the redundancy resolution did not
    res[5] = ik.FAIL_TOL
    nul = np.zeros(21)
    nul[5] = 0.5
    out = _problems(sc, status="not_converged", fail_index=5, residual_m=res, null_residual=nul,
                    n_solved=5)  # fmt: skip
    assert [(p[1], p[2]) for p in out] == [("not_converged", 5)]
    assert "||N (r - q)|| = 0.5 after" in out[0][0]
    out = _problems(sc, status="kkt_singular", fail_index=7, n_solved=7)
    assert [(p[1], p[2]) for p in out] == [("singular", 7)]
    out = _problems(sc, status="jump", fail_index=3, n_solved=3)
    assert [(p[1], p[2]) for p in out] == [("jump", 3)]
    assert out[0][0].startswith("reference: got offset_m = ")
    assert "between t = 0.002 s and t = 0.003 s (samples 2, 3" in out[0][0]


def test_out_of_reach_blames_an_unreachable_offset(monkeypatch):
    sc = ur5_cartesian()
    # the offset's own IK (500 iterations from the rest posture) replaced by its outcome
    monkeypatch.setattr(ik, "solve_point", lambda robot, x, frame=None: (None, 1.0))
    far = sc.reference.model_copy(update={"offset_m": (3.0, 0.0, 0.0)})
    path, ref = _path(sc, status="not_converged", fail_index=0, n_solved=0,
                      residual_m=np.full(21, 1.0))  # fmt: skip
    x = ref.x + (np.array([3.0, 0.0, 0.0]) - np.array(sc.reference.offset_m))
    out = IC._ik_problems(path, sc.robot_info(), far, ref.t, x)
    assert out[0][0].startswith("reference.offset_m: got [3.0, 0.0, 0.0];")
    assert "beyond the arm's reach" in out[0][0]
    # the distance from the first joint (the UR5's shoulder, above the base origin), by hand
    origin, radius = ik.reach(sc.robot_info(), path.frame)
    assert origin[2] > 0.05
    dist = float(np.sqrt(np.sum((x[0] - origin) ** 2)))
    assert f"it is {dist:.4g} m from the first joint" in out[0][0]
    assert f"{float(np.sqrt(np.sum((x[0] + origin) ** 2))):.4g} m from" not in out[0][0]


def test_joint_path_jump_blames_a_coarse_sample_time():
    sc = ur5_cartesian({"reference.omega_rad_s": [200.0, 1.0, 0.5]})
    path, ref = _path(ur5_cartesian(), status="jump", fail_index=3, n_solved=3)
    out = IC._ik_problems(path, sc.robot_info(), sc.reference, ref.t, ref.x)
    assert out[0][0].startswith("time.sample_time_s: got 0.001; the sampling time is too coarse")
    assert "(max omega * sample time = 0.2 rad per sample)" in out[0][0]
    # exactly at the bound: still coarse
    sc = ur5_cartesian({"reference.omega_rad_s": [100.0, 1.0, 0.5]})
    out = IC._ik_problems(path, sc.robot_info(), sc.reference, ref.t, ref.x)
    assert out[0][0].startswith("time.sample_time_s:")
    sc = ur5_cartesian({"reference.omega_rad_s": [99.0, 1.0, 0.5]})
    out = IC._ik_problems(path, sc.robot_info(), sc.reference, ref.t, ref.x)
    assert out[0][0].startswith("reference: got")


def test_limits_and_singularity_of_a_solved_path_both_sides():
    sc = ur5_cartesian()
    rb = sc.robot_info()
    path, ref = _path(sc)
    hi = np.asarray(rb.position_upper)
    q = path.q.copy()
    q[4, 2] = hi[2]  # exactly at the limit: accepted
    assert _problems(sc, q=q) == []
    q[4, 2] = float(np.nextafter(hi[2], np.inf))
    out = _problems(sc, q=q)
    assert [(p[1], p[2]) for p in out] == [("joint_limit", 4)]
    assert "the joint path leaves the position limit" in out[0][0] and "of joint 'elbow_joint'" in out[0][0]
    vmax = np.asarray(rb.velocity_limit)
    qd = path.qd.copy()
    qd[6, 0] = -vmax[0]
    assert _problems(sc, qd=qd) == []
    qd[6, 0] = -float(np.nextafter(vmax[0], np.inf))
    out = _problems(sc, qd=qd)
    assert [(p[1], p[2]) for p in out] == [("velocity_limit", 6)]
    s = path.sigma_min.copy()
    s[9] = ik.SINGULAR_SIGMA_MIN
    assert _problems(sc, sigma_min=s) == []
    s[9] = float(np.nextafter(ik.SINGULAR_SIGMA_MIN, 0))
    out = _problems(sc, sigma_min=s)
    assert [(p[1], p[2]) for p in out] == [("singular", 9)]
    # only the solved samples count
    s2 = path.sigma_min.copy()
    s2[15] = 0.0
    assert _problems(sc, sigma_min=s2, n_solved=15, status="ok") == []
    assert _problems(sc, sigma_min=s2, n_solved=16, status="ok")[0][2] == 15


def test_an_overflowing_cartesian_path_is_refused():
    sc = ur5_cartesian({"reference.amplitude_m": [1e300, 0.1, 0.1],
                        "reference.omega_rad_s": [1e10, 1.0, 0.5]})  # fmt: skip
    with pytest.raises(ReferencePathError) as e:
        make_reference(sc)
    assert e.value.kind == "nonfinite"
    assert "the path's velocity overflows at t = 0 s" in e.value.problem


def test_cartesian_path_values():
    spec = ReferenceSection()
    x, xd, xdd = cartesian_path(np.array([1.0]), spec)
    np.testing.assert_allclose(x[0], [0.43 + 0.02 * math.sin(1), 0.1 * math.sin(1),
                                      0.26 + 0.1 * math.cos(0.5)], rtol=1e-14)  # fmt: skip


def test_joint_angles_are_unwrapped_across_pi():
    # behind the base (X < 0), Y crossing 0 at t = 25 ms: atan2 jumps from pi to -pi there
    sc = short({"reference.offset_m": [-0.43, 0.0, 0.26], "reference.phase_rad": [0.0, -0.025, 0.0]})
    ref = make_reference(sc)
    q1 = ref.q[:, 0]
    assert np.abs(np.diff(q1)).max() < 1e-3
    assert abs(abs(q1[25]) - math.pi) < 1e-3
    assert q1.min() < math.pi < q1.max() or q1.min() < -math.pi < q1.max()
    rp = sc.robot_model().rp
    for k in (0, 30, 50):
        np.testing.assert_allclose(_fara.fk(np.ascontiguousarray(ref.q[k]), rp), ref.x[k], atol=1e-13)


def test_default_cartesian_task_rounds_to_the_micrometre_without_negative_zero():
    # a hand-built arm whose rest point is (-4e-8, 0.1234567, 0.5 + 0.1): the offset is
    # fk(rest) - amplitude * sin(phase) = (-4e-8, 0.1234567, 0.5), rounded to 1e-6 m
    rb = SimpleNamespace(position_lower=np.array([-1.0]), position_upper=np.array([1.0]),
                         joint_names=("j",), source="hand-built",
                         fk=lambda q: np.array([-4e-8, 0.1234567, 0.6]))  # fmt: skip
    task = default_cartesian_task(rb)
    assert task["offset_m"] == [0.0, 0.123457, 0.5]
    assert math.copysign(1.0, task["offset_m"][0]) == 1.0  # 0.0, not -0.0 (written as "-0.0")


def test_a_cartesian_path_with_several_problems_reports_the_first_first():
    sc = ur5_cartesian({"reference.amplitude_m": [0.6, 0.1, 0.1],
                        "reference.omega_rad_s": [40.0, 40.0, 20.0]})  # fmt: skip
    with pytest.raises(ReferencePathError) as e:
        make_reference(sc)
    err = e.value
    assert err.kind == "out_of_reach" and err.t == pytest.approx(0.018)
    assert len(err.problems) == 2 and err.problems[0] == err.problem
    assert err.problem.startswith("reference.amplitude_m: got [0.6, 0.1, 0.1]; the path leaves")
    assert err.problems[1].startswith("reference.omega_rad_s: got [40.0, 40.0, 20.0]; the joint "
                                      "path exceeds the velocity limit of joint 'elbow_joint'")  # fmt: skip
    assert err.x == PA._pt(make_reference_x(sc, 18))


def make_reference_x(sc, k):
    x, _, _ = cartesian_path(np.array([k * sc.time.sample_time_s]), sc.reference)
    return x[0]


def test_a_solved_cartesian_path_over_the_velocity_limit_is_refused():
    sc = ur5_cartesian({"reference.omega_rad_s": [40.0, 40.0, 20.0]})
    with pytest.raises(ReferencePathError) as e:
        make_reference(sc)
    assert e.value.kind == "velocity_limit" and e.value.t == 0.0
    assert e.value.problems == [e.value.problem]


def _arm_urdf(path, l2="0.2"):
    def link(n):
        return (f'<link name="{n}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia '
                'ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')

    def joint(n, p, c, axis, xyz):
        return (f'<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
                f'<origin xyz="{xyz}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" '
                'effort="30" velocity="5"/></joint>')

    body = (link("l1") + joint("j1", "base", "l1", "0 0 1", "0 0 0.2") + link("l2")
            + joint("j2", "l1", "l2", "0 1 0", "0 0 0.2") + link("l3")
            + joint("j3", "l2", "l3", "0 1 0", f"0 0 {l2}") + link("tip")
            + '<joint name="jt" type="fixed"><parent link="l3"/><child link="tip"/>'
            '<origin xyz="0.2 0 0"/></joint>')  # fmt: skip
    path.write_text(f'<?xml version="1.0"?><robot name="arm"><link name="base"/>{body}</robot>')


def test_the_ik_reference_of_a_file_is_recomputed_when_the_file_changes(tmp_path):
    import os

    p = tmp_path / "arm.urdf"
    _arm_urdf(p)
    base = Scenario.for_robot(p)
    task = default_cartesian_task(base.robot_info())
    sc = Scenario.from_dict({"robot": {"urdf": str(p)}, "reference": task,
                             "time": {"duration_s": 0.01}, "metrics": {"rmse_window_s": [0, 0.01]}})  # fmt: skip
    first = make_reference(sc)
    assert make_reference(sc) is first
    os.utime(p, ns=(p.stat().st_mtime_ns + 10**9,) * 2)  # the same file, touched: a new stamp
    assert make_reference(sc) is not first


def test_a_two_sample_path_that_jumps_blames_its_sample_time():
    sc = Scenario().with_overrides({"time.duration_s": 0.05, "time.sample_time_s": 0.05,
                                    "metrics.rmse_window_s": [0.0, 0.05],
                                    "metrics.chattering_cutoff_hz": 5.0,
                                    "reference.offset_m": [0.0, 0.0, 0.26],
                                    "reference.amplitude_m": [0.2, 0.0, 0.0],
                                    "reference.phase_rad": [math.pi / 2, 0.0, 0.0],
                                    "reference.omega_rad_s": [40.0, 0.0, 0.0]})  # fmt: skip
    assert sc.n_steps == 2
    with pytest.raises(ReferencePathError) as e:
        make_reference(sc)
    assert e.value.kind == "jump" and e.value.t == 0.05
    assert e.value.problem.startswith("time.sample_time_s: got 0.05; the sampling time is too "
                                      "coarse for the path between t = 0 s and t = 0.05 s")  # fmt: skip
    assert "(max omega * sample time = 2 rad per sample)" in e.value.problem
