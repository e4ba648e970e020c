"""tdsmc.scenario.robot pinned: the default joint task against its documented formula on
hand-built robots, the joint-task check on both sides of each limit, the robot's default
fields (offset, friction and disturbance scaled to the joint inertia, divergence bounds) against
hand computations on the UR5, the [robot] section of a name or a path, the missing-limits
message. Fast; also in pure Python for scripts/mutate.py."""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from tdsmc import Scenario
from tdsmc.scenario import robot as R
from tdsmc.scenario.sections import JointReferenceSection, LimitsSection, RobotSection


def fake(lo, hi, vmax, names=None):
    n = len(lo)
    return SimpleNamespace(position_lower=np.array(lo, float), position_upper=np.array(hi, float),
                           velocity_limit=np.array(vmax, float), n_dof=n, name="fake",
                           joint_names=tuple(names or [f"j{i}" for i in range(n)]))  # fmt: skip


def test_documented_fractions():
    assert (R.TASK_RANGE_FRACTION, R.TASK_MAX_AMPLITUDE, R.TASK_SPEED_FRACTION) == (0.25, 0.5, 0.5)
    assert tuple(R.PAPER_OFFSET) == (0.15, -0.08, 0.10)
    assert [R._task_omega(i) for i in range(3)] == [0.6, 0.6 + 0.2, 0.6 + 0.4]


def test_default_joint_task_formula():
    inf = math.inf
    rb = fake(lo=[-1.0, 0.0, -inf, -4.0, 0.0], hi=[1.0, 3.0, inf, 4.0, 10.0],
              vmax=[10.0, 0.12, inf, 10.0, 0.0])  # fmt: skip
    task = R.default_joint_task(rb)
    omega = [round(0.6 + 0.2 * i, 6) for i in range(5)]
    assert task["omega_rad_s"] == omega
    assert task["phase_rad"] == [0.0] * 5
    # centre: the middle of the range, 0 for an unbounded joint (-pi..pi)
    assert task["center_rad"] == [0.0, 1.5, 0.0, 0.0, 5.0]
    want = [
        min(0.25 * 0.5 * 2.0, 0.5),  # a quarter of half the range: 0.25
        min(0.25 * 0.5 * 3.0, 0.5, 0.5 * 0.12 / omega[1]),  # the speed bound: 0.075
        min(0.25 * 0.5 * 2 * math.pi, 0.5),  # unbounded: range -pi..pi
        0.5,  # TASK_MAX_AMPLITUDE
        0.5,  # vmax 0: no speed bound
    ]
    assert task["amplitude_rad"] == [round(x, 6) for x in want]


def test_default_joint_task_is_rounded_to_six_decimals():
    rb = fake(lo=[0.0], hi=[0.24691358], vmax=[100.0])
    task = R.default_joint_task(rb)
    assert task["center_rad"] == [0.123457] and task["amplitude_rad"] == [0.030864]


def test_default_joint_task_home_and_nearer_limit():
    rb = fake(lo=[-1.0, -1.0], hi=[1.0, 1.0], vmax=[100.0, 100.0], names=["a", "b"])
    task = R.default_joint_task(rb, home={"b": 0.9})
    assert task["center_rad"] == [0.0, 0.9]
    assert task["amplitude_rad"] == [0.25, round(1.0 - 0.9, 6)]
    task = R.default_joint_task(rb, home={"a": -0.95})
    assert task["amplitude_rad"][0] == round(-0.95 - (-1.0), 6)


def _spec(c, a, w):
    n = len(c)
    return JointReferenceSection(center_rad=tuple(c), amplitude_rad=tuple(a), omega_rad_s=tuple(w),
                                 phase_rad=(0.0,) * n)  # fmt: skip


def test_check_joint_task_position_limits_both_sides():
    rb = fake(lo=[-1.0], hi=[1.0], vmax=[100.0])
    assert R.check_joint_task(_spec([0.5], [0.5], [1.0]), rb) == []  # c + a == hi
    assert R.check_joint_task(_spec([-0.5], [0.5], [1.0]), rb) == []  # c - a == lo
    up = R.check_joint_task(_spec([0.5], [0.5 + 1e-15], [1.0]), rb)
    assert len(up) == 1 and up[0][0] == ("joint_reference", "amplitude_rad", 0)
    assert up[0][2] == ("an amplitude <= 0.5 (center +- amplitude inside the limits [-1, 1] rad "
                        "of joint 'j0', center 0.5)")  # fmt: skip
    lo = R.check_joint_task(_spec([-0.5], [0.5 + 1e-15], [1.0]), rb)
    assert len(lo) == 1 and lo[0][1] == 0.5 + 1e-15


def test_check_joint_task_a_centre_outside_the_limits_is_the_centres_problem():
    rb = fake(lo=[-1.0], hi=[1.0], vmax=[100.0])
    assert R.check_joint_task(_spec([1.0], [0.0], [1.0]), rb) == []  # on the limit, still
    for c in (np.nextafter(1.0, 2.0), np.nextafter(-1.0, -2.0)):
        (p,) = R.check_joint_task(_spec([c], [0.0], [1.0]), rb)
        assert p == (("joint_reference", "center_rad", 0), c,
                     "a centre inside the limits [-1, 1] rad of joint 'j0'")  # fmt: skip


def test_check_joint_task_speed_limit_both_sides():
    rb = fake(lo=[-10.0, -10.0], hi=[10.0, 10.0], vmax=[2.0, 1.0], names=["a", "b"])
    assert R.check_joint_task(_spec([0.0, 0.0], [1.0, 0.5], [2.0, 2.0]), rb) == []  # == vmax
    p = R.check_joint_task(_spec([0.0, 0.0], [1.0, 0.5], [2.0, np.nextafter(2.0, 3)]), rb)
    assert len(p) == 1 and p[0][0] == ("joint_reference", "omega_rad_s", 1)
    assert p[0][2] == ("omega <= 2 rad/s at amplitude 0.5 (the peak speed amplitude * omega = 1 "
                       "rad/s is above the velocity limit 1 rad/s of joint 'b')")  # fmt: skip


def test_check_joint_task_lengths():
    rb = fake(lo=[-1.0, -1.0], hi=[1.0, 1.0], vmax=[1.0, 1.0])
    p = R.check_joint_task(_spec([0.0], [0.1], [1.0]), rb)
    assert [x[0] for x in p] == [("joint_reference", f) for f in
                                 ("center_rad", "amplitude_rad", "omega_rad_s", "phase_rad")]  # fmt: skip
    assert "a list of 2 numbers (one per joint of fake)" in p[0][2]


def test_divergence_bounds_and_rounding():
    rb = fake(lo=[-1.0, -3.0], hi=[2.0, 1.0], vmax=[1.5, 4.0])
    assert R._divergence_bounds(rb) == {"max_abs_q_rad": R._round(3.0 + math.pi),
                                        "max_abs_qd_rad_s": 40.0}  # fmt: skip
    assert R._divergence_bounds(fake([-1.0], [1.0], [math.inf])) == {
        "max_abs_q_rad": R._round(1.0 + math.pi)}
    assert R._divergence_bounds(fake([-1.0], [1.0], [0.0])) == {"max_abs_q_rad": 4.14159}
    assert R._round(1.0 + math.pi) == 4.14159
    assert R._round(123456789.0) == 123457000.0


def test_robot_defaults_of_the_ur5_by_hand():
    sec = RobotSection(model="ur5")
    rb = R.load_robot_cached(sec)
    d = R.robot_defaults(sec)
    n = rb.n_dof
    task = R.default_joint_task(rb, None)
    assert d["joint_reference"] == task
    m = 1.0 / np.diag(np.linalg.inv(rb.mass_matrix(np.asarray(task["center_rad"]))))
    assert d["friction"]["viscous"] == [R._round(x) for x in m]
    assert d["friction"]["coulomb"] == [R._round(0.05 * x) for x in m]
    assert d["initial"] == {"q_offset_rad": [0.15, -0.08, 0.10, 0.15, -0.08, 0.10],
                            "qd_rad_s": [0.0] * n}  # fmt: skip
    assert d["uncertainty"] == {"damping": [0.0] * n, "armature": [0.0] * n}
    assert d["time"] == {"substeps": 1}
    assert d["limits"] == {"tau_max": [float(x) for x in rb.effort_limit]}
    assert d["divergence"] == R._divergence_bounds(rb)
    terms = d["disturbance"]["terms"]
    assert len(terms) == 2 * n
    for i in range(n):
        sign = 1.0 if i % 2 == 0 else -1.0
        assert terms[2 * i] == {"joint": i, "amplitude": R._round(sign * 2.0 * m[i]),
                                "omega_rad_s": 0.5}  # fmt: skip
        assert terms[2 * i + 1] == {"joint": i, "amplitude": R._round(sign * m[i]),
                                    "omega_rad_s": 0.25 * (1 + i % 4)}  # fmt: skip
    assert d["name"] == "ur5_task"
    assert "around the middle of each joint's range" in d["description"]


def test_robot_defaults_of_the_panda_use_its_home_and_no_limits_when_unknown():
    sec = RobotSection(model="panda")
    d = R.robot_defaults(sec)
    from tdsmc.robots.loader import BUNDLED

    home = dict(BUNDLED["panda"].home)
    rb = R.load_robot_cached(sec)
    assert d["joint_reference"]["center_rad"] == [round(home[j], 6) for j in rb.joint_names]
    assert "around its home posture" in d["description"]


def test_robot_section_of_names_and_paths(tmp_path):
    assert R.robot_section_of("ur5") == {"model": "ur5"}
    assert R.robot_section_of("ur5", ["a"]) == {"model": "ur5", "locked_joints": ["a"]}
    u = tmp_path / "arm.urdf"
    assert R.robot_section_of(u) == {"urdf": str(u.resolve())}
    assert R.robot_section_of(str(tmp_path / "arm.xml")) == {"mjcf": str((tmp_path / "arm.xml").resolve())}
    assert R.robot_section_of(str(tmp_path / "arm.MJCF")) == {"mjcf": str((tmp_path / "arm.MJCF").resolve())}
    assert R.robot_section_of("dir/arm.sdf") == {"urdf": "dir/arm.sdf"}


def test_file_stamp(tmp_path):
    assert R._file_stamp(None) == 0
    assert R._file_stamp(str(tmp_path / "missing.urdf")) == -1
    f = tmp_path / "a.urdf"
    f.write_text("x")
    os.utime(f, ns=(10**18, 10**18))
    assert R._file_stamp(str(f)) == 10**18


def test_missing_limits_message_and_when_it_applies():
    rb = SimpleNamespace(effort_notes={"j1": "effort 0"}, joint_names=("j0", "j1"),
                         effort_limit=np.array([5.0, 0.0]), n_dof=2)  # fmt: skip
    out = R.missing_limits("arm", LimitsSection(), rb)
    assert len(out) == 1
    loc, value, text = out[0]
    assert loc == ("limits", "tau_max") and repr(value) == "nothing"
    assert "since arm gives none for 1 of its 2 joints: j1 (effort 0)" in text
    assert R.missing_limits("arm", LimitsSection(tau_max=(1.0, 2.0)), rb) == []
    rb.effort_notes = {}
    assert R.missing_limits("arm", LimitsSection(), rb) == []


def test_load_robot_cached_is_one_object_and_reports_errors(tmp_path):
    sec = RobotSection(model="ur5")
    assert R.load_robot_cached(sec) is R.load_robot_cached(RobotSection(model="ur5"))
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    with pytest.raises(ValueError):
        R.load_robot_cached(RobotSection(urdf=str(bad)))


def test_scenario_for_another_robot_checks_per_joint_fields_and_term_joints():
    sc = Scenario.for_robot("ur5")
    assert sc.n_dof == 6 and sc.limits.tau_max == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    from tdsmc import ScenarioError

    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"robot": {"model": "ur5"}, "friction": {"viscous": [1.0] * 5},
                            "disturbance": {"terms": [{"joint": 5, "amplitude": 1.0, "omega_rad_s": 1.0},
                                                      {"joint": 6, "amplitude": 1.0, "omega_rad_s": 1.0}]}})  # fmt: skip
    ps = e.value.problems
    assert any(p.startswith("friction.viscous: ") and "a list of 6 numbers (one per joint of ur5)" in p
               for p in ps)  # fmt: skip
    assert [p.split(":")[0] for p in ps if "terms" in p] == ["disturbance.terms.1.joint"]
    assert any("a joint index in 0..5 (ur5 has 6 joints)" in p for p in ps)


# ------------------------------------------------------------------------------ the schema's robot rules


def _problems(d) -> list[str]:
    from tdsmc import ScenarioError

    try:
        Scenario.from_dict(d)
    except ScenarioError as exc:
        return list(exc.problems)
    return []


def test_fara_end_effector_must_be_its_tool():
    assert _problems({"robot": {"end_effector": "tool"}}) == []
    assert _problems({"robot": {"end_effector": "base"}}) == [
        "robot.end_effector: got 'base'; expected 'tool' for fara_at2 (its closed-form inverse "
        "kinematics)"]  # fmt: skip


def test_robot_loading_problems_name_the_field():
    p = _problems({"robot": {"model": "ur5", "end_effector": "nope"}})
    assert len(p) == 1 and p[0].startswith("robot.end_effector: got 'nope'; expected a frame of "
                                           "ur5: one of ['universe'")  # fmt: skip
    p = _problems({"robot": {"urdf": "/nonexistent/arm.urdf"}})
    assert p == ["robot.urdf: got '/nonexistent/arm.urdf'; expected a loadable robot: robot file "
                 "'/nonexistent/arm.urdf': no such file"]  # fmt: skip
    p = _problems({"robot": {"mjcf": "/nonexistent/arm.xml"}})
    assert len(p) == 1 and p[0].startswith("robot.mjcf: got '/nonexistent/arm.xml'; expected a loadable")
    p = _problems({"robot": {"model": "fara_at2", "locked_joints": ["joint3"]}})
    assert len(p) == 1 and p[0].startswith("robot.model: got 'fara_at2'; expected a loadable robot")


def test_exactly_one_task_kind():
    jr = {"center_rad": [0.0] * 6, "amplitude_rad": [0.0] * 6, "omega_rad_s": [0.0] * 6,
          "phase_rad": [0.0] * 6}  # fmt: skip
    p = _problems({"robot": {"model": "ur5"}, "reference": {"offset_m": [0.4, 0.1, 0.3]},
                   "joint_reference": jr})  # fmt: skip
    assert len(p) == 1 and p[0].endswith(
        "expected exactly one of [reference] (a Cartesian path) and [joint_reference]")
    # a joint task on the paper's robot replaces its Cartesian path
    sc = Scenario.from_dict({"joint_reference": {"center_rad": [0.0, 0.5, 0.5], "amplitude_rad": [0.1] * 3,
                                                 "omega_rad_s": [1.0] * 3, "phase_rad": [0.0] * 3}})  # fmt: skip
    assert sc.reference is None and sc.joint_reference.center_rad == (0.0, 0.5, 0.5)


def test_a_cartesian_path_needs_three_joints_moving_the_frame_both_sides():
    ref = {"offset_m": [0.4, 0.1, 0.3]}
    three = ["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    sc = Scenario.model_validate({"robot": {"model": "ur5", "locked_joints": three}, "reference": ref})
    assert sc.n_dof == 3 and sc.reference is not None and sc.name == "ur5_cartesian"
    assert sc.description.startswith("ur5 tracking a Cartesian path of its end-effector")
    p = _problems({"robot": {"model": "ur5", "locked_joints": three + ["elbow_joint"]},
                   "reference": ref})  # fmt: skip
    assert len(p) == 1 and p[0].endswith("it needs at least 3 joints moving frame 'tool0', which has 2)")


def test_another_robots_defaults_fill_what_is_not_given():
    s = Scenario(robot=RobotSection(model="ur5"))  # a section object, not a table
    assert s.n_dof == 6 and s.reference is None and s.joint_reference is not None
    s = Scenario.from_dict({"robot": {"model": "ur5"}, "friction": {"coulomb": [0.0] * 6}})
    d = R.robot_defaults(RobotSection(model="ur5"))
    assert s.friction.viscous == tuple(d["friction"]["viscous"])
    assert s.friction.coulomb == (0.0,) * 6
    assert s.name == "paper+overrides"  # partial data (Scenario.from_dict)
    s = Scenario.model_validate({"robot": {"model": "ur5"}})
    assert s.name == "ur5_task" and s.description == d["description"]
    s = Scenario.from_dict({"robot": {"model": "ur5"}, "name": "mine"})
    assert s.name == "mine"
    s = Scenario.from_dict({"robot": {"model": "ur5", "locked_joints": ["wrist_3_joint"]}})
    assert s.n_dof == 5 and len(s.limits.tau_max) == 5


def test_for_robot_names_and_overrides():
    assert Scenario.for_robot("fara_at2") == Scenario()
    assert Scenario.for_robot("fara_at2", seed=2).name == "paper+overrides"
    s = Scenario.for_robot("ur5")
    assert s.name == "ur5_task" and s.description.startswith("Default task of ur5: joint-space")
    assert Scenario.for_robot("ur5", seed=0).name == "ur5_task"
    s = Scenario.for_robot("ur5", time__duration_s=1.0, metrics__rmse_window_s=[0, 1])
    assert s.name == "ur5_task+overrides" and s.time.duration_s == 1.0
    assert s.description.endswith("Changed: time.duration_s = 1.0 (was 20.0); "
                                  "metrics.rmse_window_s = [0.0, 1.0] (was [2.0, 20.0]).")  # fmt: skip
    s = Scenario.for_robot("ur5", limits__tau_max__0=100.0)
    assert s.limits.tau_max == (100.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert s.name == "ur5_task+overrides"
    s = Scenario.for_robot("ur5", name="x", time__duration_s=1.0, metrics__rmse_window_s=[0, 1])
    assert s.name == "x"


def test_a_joint_task_given_for_another_robot_replaces_the_cartesian_default():
    jr = {"center_rad": [0.0] * 6, "amplitude_rad": [0.1] * 6, "omega_rad_s": [1.0] * 6,
          "phase_rad": [0.0] * 6}  # fmt: skip
    sc = Scenario.from_dict({"robot": {"model": "ur5"}, "joint_reference": jr})
    assert sc.reference is None and sc.joint_reference.amplitude_rad == (0.1,) * 6


def test_a_file_that_does_not_load_is_blamed_even_with_an_end_effector():
    p = _problems({"robot": {"urdf": "/nonexistent/arm.urdf", "end_effector": "tool0"}})
    assert len(p) == 1 and p[0].startswith("robot.urdf: got '/nonexistent/arm.urdf'; expected a "
                                           "loadable robot")  # fmt: skip
