"""Numerical IK of the end-effector position (tdsmc.robots.ik) and Cartesian tasks for any
robot: the joint path against Pinocchio's forward kinematics, its derivatives against finite
differences, continuity, agreement with the FARA AT2's closed form, the pre-flight checks
(reach, joint limits, velocity limits, singularity) with the worst point named, the bundled
Cartesian scenarios and the CLI."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc.cli import app
from tdsmc.reference import (
    cartesian_path,
    default_cartesian_task,
    make_reference,
    path_checks,
)
from tdsmc.resolve import preflight
from tdsmc.robots import ik
from tdsmc.scenario import ReferenceSection, Scenario, ScenarioError, load_scenario

runner = CliRunner()
K = 1e-3


def _path(spec, n=20001, dt=K):
    t = np.arange(n) * dt
    x, xd, xdd = (np.ascontiguousarray(a) for a in cartesian_path(t, spec))
    return t, x, xd, xdd


@pytest.fixture(scope="module")
def panda():
    return tdsmc.load_robot("panda")


@pytest.fixture(scope="module")
def panda_path(panda):
    spec = ReferenceSection(**default_cartesian_task(panda))
    t, x, xd, xdd = _path(spec)
    return ik.solve_path(panda, t, x, xd, xdd), (t, x, xd, xdd)


def _urdf_with_prismatic() -> str:
    """4 joints: revolute z, revolute y, prismatic x, revolute y; a tool offset off every axis
    (exercises the prismatic terms of the second derivatives)."""
    def link(name, m):
        return (f'<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="{m}"/>'
                '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
                "</inertial></link>")  # fmt: skip

    def joint(name, kind, parent, child, xyz, axis, lim):
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="0.1 0 0.2"/>'
                f'<axis xyz="{axis}"/><limit lower="{lim[0]}" upper="{lim[1]}" effort="30" '
                'velocity="3"/></joint>')  # fmt: skip

    return "".join([
        '<robot name="slider">', '<link name="base"/>',
        link("l1", 2.0), joint("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 1", (-3, 3)),
        link("l2", 1.5), joint("j2", "revolute", "l1", "l2", "0 0 0.2", "0 1 0", (-3, 3)),
        link("l3", 1.0), joint("j3", "prismatic", "l2", "l3", "0.1 0 0.3", "1 0 0", (-0.3, 0.5)),
        link("l4", 0.5), joint("j4", "revolute", "l3", "l4", "0.2 0.05 0", "0 1 0", (-3, 3)),
        '<link name="tool"/><joint name="tf" type="fixed"><parent link="l4"/>'
        '<child link="tool"/><origin xyz="0.05 0.03 0.25"/></joint>', "</robot>",
    ])  # fmt: skip


@pytest.fixture(scope="module")
def slider(tmp_path_factory):
    p = tmp_path_factory.mktemp("slider") / "slider.urdf"
    p.write_text(_urdf_with_prismatic())
    return tdsmc.load_robot(str(p))


# ------------------------------------------------------------------------- the joint path


def test_ik_path_is_on_the_cartesian_path_by_pinocchio(panda, panda_path):
    path, (t, x, _, _) = panda_path
    assert path.ok and path.n_solved == len(t)
    assert path.worst_residual_m <= ik.FAIL_TOL
    for k in range(0, len(t), 250):  # Pinocchio's forward kinematics, not the solver's own
        assert np.linalg.norm(panda.fk(path.q[k]) - x[k]) < 1e-11


def test_ik_path_is_the_posture_nearest_the_rest_posture(panda, panda_path):
    # first-order condition of min ||q - r|| s.t. fk(q) = x: q - r in the row space of J
    path, (t, _, _, _) = panda_path
    r = ik.rest_posture(panda)
    for k in range(0, len(t), 997):
        J = panda.jacobian(path.q[k])[:3]
        N = np.eye(7) - np.linalg.pinv(J) @ J
        assert np.linalg.norm(N @ (path.q[k] - r)) < 1e-10
    # at t = 0 the default task starts at the rest posture's tool point
    np.testing.assert_allclose(path.q[0], r, atol=1e-5)


def test_velocity_and_acceleration_are_consistent_with_the_joint_path(panda, panda_path):
    path, (t, x, xd, xdd) = panda_path
    q, qd, qdd = path.q, path.qd, path.qdd
    # central differences: truncation K^2/6 |q'''| (|q'''| < 1 rad/s^3 here: < 2e-7), rounding
    # ~1e-12 / K; an O(K) inconsistency would show as ~1e-4
    assert np.abs((q[2:] - q[:-2]) / (2 * K) - qd[1:-1]).max() < 2e-7
    assert np.abs((qd[2:] - qd[:-2]) / (2 * K) - qdd[1:-1]).max() < 2e-7
    assert np.abs((q[2:] - 2 * q[1:-1] + q[:-2]) / K**2 - qdd[1:-1]).max() < 1e-5
    h = 1e-6
    for k in range(0, len(t), 500):  # J qd = xd, J qdd + Jd qd = xdd with Pinocchio's J
        J = panda.jacobian(q[k])[:3]
        Jd = (panda.jacobian(q[k] + h * qd[k])[:3] - panda.jacobian(q[k] - h * qd[k])[:3]) / (2 * h)
        np.testing.assert_allclose(J @ qd[k], xd[k], atol=1e-12)
        np.testing.assert_allclose(J @ qdd[k] + Jd @ qd[k], xdd[k], atol=1e-8)


def test_prismatic_joint_and_offset_tool(slider):
    spec = ReferenceSection(offset_m=tuple(slider.fk(np.array([0.3, 0.4, 0.1, -0.5]))),
                            amplitude_m=(0.03, 0.05, 0.04), omega_rad_s=(1.0, 1.3, 0.7))  # fmt: skip
    t, x, xd, xdd = _path(spec, n=4001)
    path = ik.solve_path(slider, t, x, xd, xdd, q_start=[0.3, 0.4, 0.1, -0.5])
    assert path.ok, path.status
    q, qd, qdd = path.q, path.qd, path.qdd
    for k in range(0, len(t), 400):
        assert np.linalg.norm(slider.fk(q[k]) - x[k]) < 1e-11
    assert np.abs((q[2:] - q[:-2]) / (2 * K) - qd[1:-1]).max() < 1e-6
    assert np.abs((qd[2:] - qd[:-2]) / (2 * K) - qdd[1:-1]).max() < 1e-6


def test_joint_path_is_continuous_and_reproducible(panda, panda_path):
    path, (t, x, xd, xdd) = panda_path
    step = np.abs(np.diff(path.q, axis=0)).max()
    assert step < 1e-3  # a slow ellipse: no branch jumps (at most 0.16 rad/s * 1 ms)
    again = ik.solve_path(panda, t, x, xd, xdd)
    for name in ("q", "qd", "qdd", "residual_m", "sigma_min"):
        assert np.array_equal(getattr(path, name), getattr(again, name))
    assert np.bincount(path.iterations).argmax() <= 2  # warm start: 1-2 iterations a sample


def test_fara_at2_numerical_ik_equals_its_closed_form():
    sc = Scenario()
    ref = make_reference(sc)
    fara = tdsmc.load_robot("fara_at2")
    path = ik.solve_path(fara, ref.t, ref.x, ref.xd, ref.xdd, q_start=np.zeros(3))
    assert path.ok
    assert np.abs(path.q - ref.q).max() < 1e-9
    assert np.abs(path.qd - ref.qd).max() < 1e-9
    assert np.abs(path.qdd - ref.qdd).max() < 1e-9


def test_fara_at2_paper_reference_is_unchanged():
    # the paper's arrays, bit for bit (sha256 of t, x, xd, xdd, q, qd, qdd as computed before
    # numerical IK existed)
    ref = make_reference(Scenario())
    h = hashlib.sha256()
    for a in (ref.t, ref.x, ref.xd, ref.xdd, ref.q, ref.qd, ref.qdd):
        h.update(a.tobytes())
    assert h.hexdigest() == "5824129d2128ba7a0cd7b598c34f4b3ddc4f89538f812ff8f409d94034d9b205"
    assert ref.ik is None


def test_singular_rest_posture_is_restarted(tmp_path):
    # a planar-ish arm whose rest posture (middle of its ranges: all zero) is stretched out
    # straight up, a singularity where the damped step toward a point below vanishes
    from test_robot_scenarios import arm_urdf

    p = tmp_path / "arm4.urdf"
    p.write_text(arm_urdf(4))
    robot = tdsmc.load_robot(str(p))
    # from the rest posture the error (0, 0.3, -0.4) is orthogonal to every Jacobian column
    # (all along x there): the step is zero, only a restart gets away
    q, res = ik.solve_point(robot, [0.0, 0.3, 0.9])
    assert res <= ik.FAIL_TOL
    assert np.linalg.norm(robot.fk(q) - [0.0, 0.3, 0.9]) < 1e-11


def test_solve_path_checks_its_arguments(panda):
    with pytest.raises(ValueError, match="x: shape"):
        ik.solve_path(panda, np.arange(3.0), np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="increasing"):
        z = np.zeros((2, 3))
        ik.solve_path(panda, np.zeros(2), z, z, z)
    with pytest.raises(ValueError, match="no such frame"):
        ik.chain(panda, "nope")


# -------------------------------------------------------------- scenarios and their checks


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_bundled_cartesian_scenarios_follow_the_documented_rule(name):
    sc = load_scenario(f"{name}_cartesian")
    robot = tdsmc.load_robot(name)
    assert sc.robot.model == name and sc.joint_reference is None
    assert sc.reference.model_dump() == ReferenceSection(**default_cartesian_task(robot)).model_dump()
    pf = preflight(sc)
    c = path_checks(sc, pf.reference)
    assert c.residual_m <= ik.FAIL_TOL and c.limit_margin > 0 and c.speed_ratio < 1
    assert c.sigma_min > ik.SINGULAR_SIGMA_MIN
    # the paper's initial offset in joint space
    assert list(sc.initial.q_offset_rad[:3]) == [0.15, -0.08, 0.10]


def _problems(data) -> list[str]:
    with pytest.raises(ScenarioError) as e:
        preflight(Scenario.from_dict(data))
    return e.value.problems


PANDA_OFFSET = [0.306871, 0.0, 0.386876]


def test_unreachable_path_names_the_first_failing_time_and_the_reach():
    (msg,) = _problems({"robot": {"model": "panda"}, "reference": {"offset_m": [2.0, 0.0, 0.4]}})
    assert msg.startswith("reference.offset_m: got [2.0, 0.0, 0.4]; the path leaves the "
                          "workspace of panda at t = 0 s (sample 0): x = [2, 0, 0.5] m")  # fmt: skip
    assert "beyond the arm's reach of at most 1.09 m" in msg
    # a path that leaves the workspace later: the amplitude is to blame, and the time is named
    probs = _problems({"robot": {"model": "panda"},
                       "reference": {"offset_m": PANDA_OFFSET, "amplitude_m": [0.02, 0.9, 0.1]}})  # fmt: skip
    assert probs[0].startswith("reference.amplitude_m: got [0.02, 0.9, 0.1]; the path leaves "
                               "the workspace of panda at t = 1.357 s (sample 1357)")  # fmt: skip


def test_joint_limit_path_names_the_worst_joint(tmp_path):
    from test_robot_scenarios import arm_urdf

    p = tmp_path / "arm4.urdf"
    p.write_text(arm_urdf(4))
    (msg,) = _problems({"robot": {"urdf": str(p)},
                        "reference": {"offset_m": [0.5, 0.0, 0.3], "amplitude_m": [0.02, 0.4, 0.1]}})  # fmt: skip
    assert msg.startswith("reference: got offset_m = [0.5, 0.0, 0.3], amplitude_m = [0.02, 0.4, "
                          "0.1]; the joint path leaves the position limit 2 of joint 'j3' at t = ")  # fmt: skip
    # the named point is the worst one: recompute it with the IK
    robot = tdsmc.load_robot(str(p))
    spec = ReferenceSection(offset_m=(0.5, 0.0, 0.3), amplitude_m=(0.02, 0.4, 0.1))
    path = ik.solve_path(robot, *_path(spec))
    k = int(np.argmax(path.q[:, 2]))
    assert f"t = {path.t[k]:.6g} s" in msg and f"q = {path.q[k, 2]:.6g}" in msg


def test_velocity_limit_path_is_refused_with_the_worst_point():
    (msg,) = _problems({"robot": {"model": "panda"},
                        "reference": {"offset_m": PANDA_OFFSET, "omega_rad_s": [20, 20, 10]}})  # fmt: skip
    assert msg.startswith("reference.omega_rad_s: got [20.0, 20.0, 10.0]; the joint path exceeds "
                          "the velocity limit of joint 'panda_joint2' at t = ")  # fmt: skip
    assert "> 2.175 (the worst point)" in msg


def test_near_singular_path_reports_every_problem_at_once(tmp_path):
    from test_robot_scenarios import arm_urdf

    p = tmp_path / "arm4.urdf"
    p.write_text(arm_urdf(4))
    # an ellipse brushing the joint-1 axis (x = 0.005 m from it at t = 0)
    probs = _problems({"robot": {"urdf": str(p)}, "reference": {"offset_m": [0.005, 0.0, 0.6]}})
    kinds = [m.split(":")[0] for m in probs]
    assert kinds == ["reference.offset_m", "reference", "reference.omega_rad_s", "reference"]
    assert "too close to a singularity" in probs[3] and "< 0.01" in probs[3]
    assert "velocity limit of joint 'j1' at t = 0 s (x = [0.005, 0, 0.7] m)" in probs[2]


def test_end_effector_frame_is_selectable_and_checked(panda):
    probs = _problems({"robot": {"model": "panda", "end_effector": "panda_hnd"}, "reference": {}})
    assert probs[0].startswith("robot.end_effector: got 'panda_hnd'; expected a frame of panda: "
                               "one of ['universe'")  # fmt: skip
    assert "did you mean 'panda_hand'" in probs[0]
    sc = Scenario.from_dict({"robot": {"model": "panda", "end_effector": "panda_link8"},
                             "reference": {"offset_m": [0.35, 0.0, 0.6]}})  # fmt: skip
    ref = make_reference(sc)
    assert ref.ik.frame == "panda_link8"
    for k in (0, 5000, 20000):
        np.testing.assert_allclose(panda.fk(ref.q[k], frame="panda_link8"), ref.x[k], atol=1e-11)
    (msg,) = _problems({"robot": {"end_effector": "link2"}})
    assert msg.startswith("robot.end_effector: got 'link2'; expected 'tool' for fara_at2")


def test_cartesian_reference_needs_three_joints_moving_the_point(tmp_path):
    from test_robot_scenarios import arm_urdf

    p = tmp_path / "arm2.urdf"
    p.write_text(arm_urdf(2))
    with pytest.raises(ScenarioError, match="needs at least 3 joints moving frame 'tool', which has 2"):
        Scenario.from_dict({"robot": {"urdf": str(p)}, "reference": {}})


# --------------------------------------------------------------------------------------- CLI


def test_check_prints_the_worst_point_of_each_check():
    r = runner.invoke(app, ["check", "panda_cartesian"])
    assert r.exit_code == 0, r.output
    out = r.output
    assert "Cartesian path, worst point of each check:" in out
    assert "IK (numerical, damped least squares, frame panda_hand_tcp): worst residual" in out
    assert "joint position limits: smallest margin 0.492 (>= 0 needed), joint panda_joint4" in out
    assert "joint velocity limits: largest |qd| / limit = 0.07355 (<= 1 needed)" in out
    assert "singularity: smallest sigma_min(Jv) = 0.2437 m/rad (>= 0.01 needed)" in out
    r = runner.invoke(app, ["check", "paper"])
    assert r.exit_code == 0
    assert "IK (FARA AT2 closed form, frame tool)" in r.output
    assert "joint position limits: none given" in r.output


def test_check_of_a_bad_cartesian_path_exits_2_with_every_problem(tmp_path):
    f = tmp_path / "fast.toml"
    f.write_text('[robot]\nmodel = "panda"\n[reference]\noffset_m = [0.306871, 0.0, 0.386876]\n'
                 "amplitude_m = [0.02, 0.9, 0.1]\n")  # fmt: skip
    r = runner.invoke(app, ["check", str(f)])
    assert r.exit_code == 2
    assert "reference.amplitude_m: got [0.02, 0.9, 0.1]; the path leaves the workspace" in r.output
    assert "reference.omega_rad_s" in r.output and "too close to a singularity" in r.output
    assert "Traceback" not in r.output


@pytest.mark.parametrize("scenario", ["panda_cartesian"])
def test_simulate_cartesian_scenario_end_to_end_through_the_cli(tmp_path, scenario):
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--scenario", scenario, "--controller", "proposed",
                            "--out", str(out), "--quiet"])  # fmt: skip
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok"
    assert all(math.isfinite(v) for v in m["rmse"]) and max(m["rmse"]) < 1e-4
    res = np.load(out / "result.npz")
    sc = load_scenario(scenario)
    ref = make_reference(sc)
    np.testing.assert_array_equal(res["q_ref"], ref.q)
