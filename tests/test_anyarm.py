"""Any arm, for real (issue 16): the arms users have load, run on both plants and are checked
honestly, or get one clear error. Each test here failed on the code before its fix.

* the MuJoCo plant of an MJCF arm drops the file's actuators, tendons and equality constraints
  and is checked against the compiled plant before any MuJoCo run;
* torque limits from MJCF actuators and joints; unknown limits are asked for, never the paper's;
* one name lookup for every entry point; one source of default gains;
* physical inertia, locked joints named like links, empty ranges, URDF elements urdfdom refuses;
* torque feasibility of the reference and the TDE warning.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdsmc
from tdsmc.resolve import preflight
from tdsmc.robots import RobotError
from tdsmc.robots.loader import example_robot_data_urdfs, load_robot, mujoco_model
from tdsmc.scenario import Scenario, ScenarioError

MJCF = Path(__file__).resolve().parent / "data" / "mjcf"
HAVE_ERD = bool(example_robot_data_urdfs())
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data (test extra) not installed")


def short(sc: Scenario, T: float = 0.3) -> Scenario:
    return sc.with_overrides({"time.duration_s": T, "metrics.rmse_window_s": [0.0, T]})


def _link(name, mass=1.0, ixx=0.01, iyy=0.01, izz=0.01, com="0 0 0.1", extra=""):
    return (f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>'
            f"{extra}</link>")  # fmt: skip


def _joint(name, parent, child, jtype="revolute", limit='lower="-2" upper="2" effort="30" '
           'velocity="2"', xyz="0 0 0.2", axis="0 1 0"):  # fmt: skip
    lim = "" if limit is None else f"<limit {limit}/>"
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{lim}</joint>')  # fmt: skip


def urdf(tmp_path, body: str, name="arm", robot_name='name="arm"') -> Path:
    p = tmp_path / f"{name}.urdf"
    p.write_text(f'<?xml version="1.0"?><robot {robot_name}><link name="base"/>{body}</robot>')
    return p


def three_joint(tmp_path, j3_limit='lower="-2" upper="2" effort="30" velocity="2"', j3="revolute",
                **kw) -> Path:  # fmt: skip
    body = (_link("l1") + _joint("j1", "base", "l1", axis="0 0 1") + _link("l2")
            + _joint("j2", "l1", "l2") + _link("l3", mass=0.5)
            + _joint("j3", "l2", "l3", jtype=j3, limit=j3_limit))  # fmt: skip
    return urdf(tmp_path, body, **kw)


# ------------------------------------------------------------------------ the MuJoCo plant


def test_mujoco_plant_of_an_mjcf_arm_has_no_actuators_and_equals_the_compiled_plant():
    """Menagerie-style position servos pulled every joint to q = 0: accelerations off by
    orders of magnitude, the run still 'ok'. Now the MuJoCo model has no actuator, tendon or
    equality, and both plants give the same run."""
    from tdsmc.robots.loader import sample_states

    for name in ("servo6", "tendon5"):
        robot = load_robot(MJCF / f"{name}.xml")
        m = mujoco_model(robot)
        assert (m.nu, m.ntendon, m.neq) == (0, 0, 0)
        assert not np.any(m.body_gravcomp)
        import mujoco

        d = mujoco.MjData(m)
        for q, qd, _, tau in sample_states(robot, 10, 0):
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
            mujoco.mj_forward(m, d)
            want = robot.forward_dynamics(q, qd, tau)
            assert np.abs(d.qacc - want).max() <= 1e-10 * max(1.0, np.abs(want).max())
    sc = Scenario.for_robot(MJCF / "position7.xml").with_overrides(
        {"time.duration_s": 0.3, "metrics.rmse_window_s": [0.0, 0.3]})  # fmt: skip
    a, b = (tdsmc.simulate(sc, "proposed", plant=p) for p in ("closed-form", "mujoco"))
    assert a.ok and b.ok
    np.testing.assert_allclose(b.rmse, a.rmse, rtol=0.02)
    from tdsmc.robots.loader import mujoco_removed

    assert mujoco_removed(load_robot(MJCF / "tendon5.xml")) == {
        "actuators": 5, "tendons": 1, "equality constraints": 1, "sensors": 1,
        "bodies with gravity compensation": 2}  # fmt: skip


def test_locked_joints_of_an_mjcf_arm_on_the_mujoco_plant():
    """Refused before ('not supported for the MuJoCo plant of an MJCF robot'); now the joint is
    removed from MuJoCo's model, its motion at the locked value folded into its body, and the
    plants agree (a hinge with its axis off the body's, a slide joint, angles in degrees)."""
    from tdsmc import plant

    for name, locks in (("position7", {"joint7": 0.4, "joint4": -1.0}), ("scara4", {"j3": -0.1}),
                        ("motor6_degrees", {"a2": 0.5})):  # fmt: skip
        robot = load_robot(MJCF / f"{name}.xml", locked_joints=locks)
        diff, reason = plant.mujoco_plant_difference(mujoco_model(robot), robot.rbd, robot)
        assert diff < 1e-10, (name, reason)
    sc = short(Scenario.for_robot(MJCF / "position7.xml", locked_joints=["joint7"]))
    a, b = (tdsmc.simulate(sc, "ctc", plant=p) for p in ("closed-form", "mujoco"))
    assert a.ok and b.ok and a.q.shape[1] == 6
    np.testing.assert_allclose(b.rmse, a.rmse, rtol=0.02)


@pytest.mark.filterwarnings("ignore:.*settotalmass")
def test_a_mujoco_plant_that_differs_is_refused_before_any_run(tmp_path, monkeypatch):
    """Checked before every MuJoCo run (not only with [uncertainty]): the measured difference
    and the reason, as one error of the pre-flight, `simulate` and `tdsmc check --plant`."""
    p = tmp_path / "totalmass.xml"
    p.write_text("""<mujoco model="totalmass"><compiler settotalmass="10"/><worldbody>
      <body name="l1" pos="0 0 0.3"><joint name="j1" axis="0 1 0" range="-2 2" actuatorfrcrange="-50 50"/>
        <inertial mass="2" pos="0.15 0 0" diaginertia="0.01 0.02 0.02"/>
        <body name="l2" pos="0.3 0 0"><joint name="j2" axis="0 1 0" range="-2 2" actuatorfrcrange="-50 50"/>
          <inertial mass="1" pos="0.15 0 0" diaginertia="0.01 0.01 0.002"/></body></body>
      </worldbody></mujoco>""")
    monkeypatch.chdir(tmp_path)  # MuJoCo's deprecation warning must not reach MUJOCO_LOG.TXT
    sc = short(Scenario.for_robot(p))
    preflight(sc)  # the closed-form plant is the file as Pinocchio reads it
    with pytest.raises(ScenarioError) as e:
        tdsmc.simulate(sc, "ctc", plant="mujoco")
    msg = str(e.value)
    assert "differ from the compiled plant's by" in msg and "settotalmass" in msg
    assert "mass matrices differ" in msg
    toml = tmp_path / "s.toml"
    toml.write_text(f'[robot]\nmjcf = "{p}"\n')
    out = _cli("check", str(toml), "--plant", "mujoco")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "differ from the compiled plant's by" in out.stderr
    assert _cli("check", str(toml)).returncode == 0
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_an_mjcf_without_gravity_and_a_joint_off_its_body_origin(tmp_path):
    """<flag gravity="disable"> was kept by MuJoCo and ignored by the compiled plant; a joint
    with a pos made the [uncertainty] bodies land in the wrong frame (refused as 'cannot be
    written'). Now both plants agree on both."""
    p = tmp_path / "arm.xml"
    p.write_text("""<mujoco model="arm"><option><flag gravity="disable"/></option><worldbody>
      <body name="l1" pos="0 0 0.3"><joint name="j1" axis="0 1 0" pos="0.05 0 0" range="-2 2" actuatorfrcrange="-50 50"/>
        <inertial mass="2" pos="0.15 0 0" diaginertia="0.01 0.02 0.02"/>
        <body name="l2" pos="0.3 0 0"><joint name="j2" axis="0 1 0" range="-2 2" actuatorfrcrange="-50 50"/>
          <inertial mass="1" pos="0.15 0 0" diaginertia="0.01 0.01 0.002"/></body></body>
      </worldbody></mujoco>""")
    assert load_robot(p).gravity_vector.tolist() == [0.0, 0.0, 0.0]
    sc = short(Scenario.for_robot(p, uncertainty__link_mass_scale=1.1, uncertainty__payload_kg=0.3))
    preflight(sc, plant="mujoco")
    a, b = (tdsmc.simulate(sc, "ctc", plant=pl) for pl in ("closed-form", "mujoco"))
    np.testing.assert_allclose(b.rmse, a.rmse, rtol=0.02)


def test_uncertainty_on_an_mjcf_arm_runs_on_mujoco_without_traceback():
    """[uncertainty] link_mass_scale = 1.1 on a Menagerie-style file: a traceback whose reason
    (the plant changes cannot be written) was not the real one; now it runs, both plants
    agreeing."""
    sc = short(Scenario.for_robot(MJCF / "servo6.xml", uncertainty__link_mass_scale=1.1))
    a, b = (tdsmc.simulate(sc, "proposed", plant=p) for p in ("closed-form", "mujoco"))
    assert a.ok and b.ok
    np.testing.assert_allclose(b.rmse, a.rmse, rtol=0.05)


def test_a_urdf_mujoco_refuses_is_one_error_block_not_a_traceback(tmp_path):
    """A thin rod (zero moment, physically possible) that MuJoCo's importer rejects: the
    compiled plant runs, the MuJoCo plant is refused by the pre-flight naming the element."""
    body = (_link("l1", ixx=0.01, iyy=0.01, izz=0.0) + _joint("j1", "base", "l1")
            + _link("l2") + _joint("j2", "l1", "l2"))  # fmt: skip
    p = urdf(tmp_path, body)
    out = _cli("simulate", "--robot", str(p), "--plant", "mujoco", "--duration", "2.2",
               "--out", str(tmp_path / "run"))  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and "MuJoCo's URDF importer refused it" in out.stderr
    assert "'l1'" in out.stderr
    ok = _cli("simulate", "--robot", str(p), "--duration", "2.2", "--out", str(tmp_path / "cf"))
    assert ok.returncode == 0, ok.stderr


# ------------------------------------------------------------------------------ torque limits


def test_mjcf_torque_limits_come_from_actuators_and_joints():
    """forcerange x gear, joint actuatorfrcrange (the smaller wins), ctrlrange x gear of a
    motor; Pinocchio's reader sees only actuatorfrcrange."""
    assert load_robot(MJCF / "motor6_degrees.xml").effort_limit.tolist() == [200, 240, 160, 40, 40, 20]
    assert load_robot(MJCF / "position7.xml").effort_limit.tolist() == [87] * 4 + [12] * 3
    assert load_robot(MJCF / "scara4.xml").effort_limit.tolist() == [80, 40, 150, 6]
    assert load_robot(MJCF / "velocity3.xml").effort_limit.tolist() == [30, 60, 35]
    sc = Scenario.for_robot(MJCF / "servo6.xml")
    assert sc.limits.tau_max == (150.0,) * 3 + (28.0,) * 3


#: a 2-joint MJCF arm whose first joint has no torque limit (an actuator without forcerange)
NOLIMIT_MJCF = """<mujoco model="nolimit"><worldbody>
      <body name="l1" pos="0 0 0.3"><joint name="j1" axis="0 1 0" range="-2 2"/>
        <inertial mass="2" pos="0.15 0 0" diaginertia="0.01 0.02 0.02"/>
        <body name="l2" pos="0.3 0 0"><joint name="j2" axis="0 1 0" range="-2 2" actuatorfrcrange="-9 9"/>
          <inertial mass="1" pos="0.15 0 0" diaginertia="0.01 0.01 0.002"/></body></body>
      </worldbody><actuator><position name="a1" joint="j1" kp="100"/></actuator></mujoco>"""


def test_an_mjcf_arm_without_limits_is_asked_for_them(tmp_path):
    p = tmp_path / "nolimit.xml"
    p.write_text(NOLIMIT_MJCF)
    with pytest.raises(ScenarioError) as e:
        Scenario.for_robot(p)
    msg = str(e.value)
    assert "limits.tau_max: got nothing" in msg and "tau_max = [T_j1, 9]" in msg
    assert "actuator 'a1' has no forcerange" in msg
    assert Scenario.for_robot(p, limits__tau_max=[40, 9]).limits.tau_max == (40.0, 9.0)


def test_unknown_urdf_limits_are_asked_for_never_the_papers(tmp_path):
    """A 3-joint URDF with a continuous joint without <limit> ran with the FARA AT2's
    [35, 55, 30]; effort="0" did the same; a 2-joint one got 'expected a list of 2 numbers'
    for a field never set. Now: which joints, why, and the line to add; overrides work."""
    for limit, why in ((None, "no <limit>"), ('effort="0" velocity="0"', 'effort="0"')):
        p = three_joint(tmp_path, j3_limit=limit, j3="continuous")
        robot = load_robot(p)
        assert robot.effort_limit.tolist() == [30, 30, np.inf]
        with pytest.raises(ScenarioError) as e:
            Scenario.for_robot(p)
        msg = str(e.value)
        assert "[35.0, 55.0, 30.0]" not in msg and "tau_max = [30, 30, T_j3]" in msg
        assert why in msg
        sc = Scenario.for_robot(p, limits__tau_max=[30, 30, 5])
        assert sc.limits.tau_max == (30.0, 30.0, 5.0) and sc.name == "arm_task+overrides"
        toml = tmp_path / "s.toml"
        toml.write_text(f'[robot]\nurdf = "{p}"\n[limits]\ntau_max = [30, 30, 5]\n')
        assert tdsmc.load_scenario(toml).limits.tau_max == (30.0, 30.0, 5.0)
    limits = tmp_path / "limits.toml"
    limits.write_text("[limits]\ntau_max = [30, 30, 5]\n")
    out = _cli("simulate", "--robot", str(p), "--scenario", str(limits), "-c", "ctc",
               "--duration", "2.2", "--out", str(tmp_path / "run"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "tau_max = [30.0, 30.0, 5.0]" in (tmp_path / "run" / "scenario.toml").read_text()
    body = (_link("l1") + _joint("j1", "base", "l1", limit='lower="-2" upper="2" effort="0" '
            'velocity="2"') + _link("l2") + _joint("j2", "l1", "l2"))  # fmt: skip
    with pytest.raises(ScenarioError, match=r"tau_max = \[T_j1, 30\]"):
        Scenario.for_robot(urdf(tmp_path, body, name="two"))


# ------------------------------------------------------------------- names and default gains


@needs_erd
def test_every_entry_point_takes_the_same_names(tmp_path):
    """load_robot took example-robot-data names; --robot, simulate(robot=...),
    Scenario.for_robot and [robot] model refused them."""
    assert Scenario.for_robot("z1").n_dof == 7
    toml = tmp_path / "k.toml"
    toml.write_text('[robot]\nmodel = "kinova"\n[time]\nduration_s = 0.2\n'
                    "[metrics]\nrmse_window_s = [0.0, 0.2]\n")  # fmt: skip
    sc = tdsmc.load_scenario(toml)
    assert sc.n_dof == 6 and sc.limits.tau_max == (40.0, 80.0, 40.0, 20.0, 20.0, 20.0)
    r = tdsmc.simulate(robot="ur10_robot", controller="ctc")
    assert r.ok and r.q.shape[1] == 6
    out = _cli("simulate", "--robot", "kinova", "-c", "ctc", "--duration", "2.2", "--out",
               str(tmp_path / "kin"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    with pytest.raises(ScenarioError, match="did you mean 'kinova'"):
        Scenario.for_robot("kinva")


def test_leaving_out_c_is_c_proposed(tmp_path):
    """`simulate --robot FILE` ran the paper's gains and J_bar, `-c proposed` the robot's, both
    labelled proposed; `--robot panda` without -c exited 2 with a J_bar error."""
    import json

    runs = {}
    for label, extra in (("none", []), ("proposed", ["-c", "proposed"])):
        out = _cli("simulate", "--robot", "panda", "--duration", "2.2", *extra, "--out",
                   str(tmp_path / label))  # fmt: skip
        assert out.returncode == 0, out.stderr
        runs[label] = json.loads((tmp_path / label / "run.json").read_text())["controller_params"]
    assert runs["none"] == runs["proposed"]
    assert len(runs["none"]["J_bar"]) == 7  # the Panda's, not the paper's three


# --------------------------------------------------------------------------- robot files


def test_physically_impossible_inertia_is_refused_at_load(tmp_path):
    neg = urdf(tmp_path, _link("l1", ixx=-0.01) + _joint("j1", "base", "l1"), name="neg")
    with pytest.raises(RobotError, match=r"link 'l1' <inertial>.*negative moment") as e:
        load_robot(neg)
    assert 'ixx="-0.01"' in str(e.value) and "neg.urdf" in str(e.value)
    tri = urdf(tmp_path, _link("l1", ixx=0.001, iyy=0.001, izz=0.01) + _joint("j1", "base", "l1"),
               name="tri")  # fmt: skip
    with pytest.raises(RobotError, match="triangle inequality"):
        load_robot(tri)
    with pytest.raises(ScenarioError, match="triangle inequality"):  # check refuses it too
        Scenario.for_robot(tri)
    # a base link (no joint moves it) enters no dynamics and is not checked
    base_bad = urdf(tmp_path, _link("l1") + _joint("j1", "base", "l1") + _link("cam", ixx=-1)
                    + _joint("fix", "base", "cam", jtype="fixed", limit=None), name="basebad")  # fmt: skip
    assert load_robot(base_bad).n_dof == 1
    m = tmp_path / "bad.xml"
    m.write_text('<mujoco><worldbody><body name="b1"><joint name="j" axis="0 1 0"/><inertial '
                 'mass="1" pos="0 0 0.1" fullinertia="0.01 0.01 0.05 0 0 0"/></body></worldbody>'
                 "</mujoco>")  # fmt: skip
    with pytest.raises(RobotError, match=r"body 'b1' <inertial>.*triangle"):
        load_robot(m)


def test_locking_a_joint_named_like_a_link(tmp_path):
    """Pinocchio's raw 'Several frames match the filter' (shown garbled) for the SO-100's
    'gripper': now the joint locks."""
    body = (_link("l1") + _joint("j1", "base", "l1") + _link("gripper", mass=0.2)
            + _joint("gripper", "l1", "gripper"))  # fmt: skip
    p = urdf(tmp_path, body)
    r = load_robot(p, locked_joints=["gripper"], ee_frame="gripper")
    assert r.n_dof == 1 and r.joint_names == ("j1",)
    full = load_robot(p)
    q = np.array([0.3, 0.0])
    np.testing.assert_allclose(r.fk([0.3]), full.fk(q, frame="gripper"), atol=1e-12)
    np.testing.assert_allclose(r.mass_matrix([0.3]), full.mass_matrix(q)[:1, :1], atol=1e-12)
    if HAVE_ERD:
        assert load_robot("so100", locked_joints=["gripper"]).n_dof == 5


def test_zero_velocity_limit_is_unknown_and_an_empty_range_is_refused(tmp_path):
    lim = 'lower="-2" upper="2" effort="30" velocity="0"'
    p = three_joint(tmp_path, j3_limit=lim)
    robot = load_robot(p)
    assert robot.velocity_limit[2] == np.inf
    sc = Scenario.for_robot(p)  # its default task passes its own check
    assert sc.joint_reference.amplitude_rad[2] > 0.0
    stuck = three_joint(tmp_path, j3_limit='lower="0" upper="0" effort="30" velocity="2"',
                        name="stuck")  # fmt: skip
    with pytest.raises(RobotError, match=r"'j3' \[0, 0\] have an empty position range"):
        load_robot(stuck)
    assert load_robot(stuck, locked_joints=["j3"]).n_dof == 2


@pytest.mark.parametrize("case", ["no_limit", "no_effort", "no_name"])
def test_urdf_elements_urdfdom_refuses_are_reported_once_by_us(tmp_path, case):
    """urdfdom printed its own error (twice) on stderr before ours."""
    kw = {}
    if case == "no_limit":
        kw["j3_limit"] = None
    elif case == "no_effort":
        kw["j3_limit"] = 'lower="-1" upper="1" velocity="1"'
    else:
        kw["robot_name"] = ""
    p = three_joint(tmp_path, **kw)
    code = (f"import tdsmc\ntry:\n    tdsmc.load_robot({str(p)!r})\nexcept tdsmc.robots.RobotError as e:"
            "\n    print(e)\n")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_env(), timeout=300)  # fmt: skip
    assert out.stderr.strip() == "", out.stderr
    expect = {"no_limit": "joint 'j3' (type revolute) has no <limit>",
              "no_effort": "joint 'j3' <limit> has no effort attribute",
              "no_name": "<robot> has no name attribute"}[case]  # fmt: skip
    assert expect in out.stdout


def test_urdfdom_errors_we_do_not_foresee_are_captured_into_our_message(tmp_path):
    from tdsmc.robots import checks

    with checks.captured_stderr() as err:
        os.write(2, b"Error:   something urdfdom says\n         at line 3 in joint.cpp\n")
    assert checks.stderr_reason(err["text"]) == "something urdfdom says"


# ------------------------------------------------------------------------- feasibility, TDE


def test_an_infeasible_task_is_refused_before_the_run(tmp_path):
    """Baxter's, PR2's and TALOS's default tasks needed more than their effort limit for
    gravity alone; check said valid, the runs said ok."""
    lim = 'lower="-2" upper="2" effort="0.2" velocity="2"'  # its gravity torque is 0.5 N·m
    p = three_joint(tmp_path, j3_limit=lim)
    sc = Scenario.for_robot(p)
    with pytest.raises(ScenarioError) as e:
        preflight(sc)
    msg = str(e.value)
    assert msg.startswith("limits.tau_max.2: got 0.2; the reference needs |tau| =")
    assert "x its limit) at t = " in msg
    with pytest.raises(ScenarioError):
        tdsmc.simulate(sc, "ctc")
    from tdsmc.resolve.feasibility import feasibility

    f = feasibility(Scenario())  # the paper's task is feasible
    assert f.worst_ratio < 1 and not f.infeasible()
    assert len(f.lines()) == 3 and "joint3: nominal" in f.lines()[2]


def test_check_prints_feasibility_and_warns_near_tde_1(tmp_path):
    toml = tmp_path / "p.toml"
    toml.write_text('[robot]\nmodel = "panda"\n')  # its TDE worst value is 0.98
    out = _cli("check", str(toml))
    assert out.returncode == 0, out.stderr
    assert "Torque the reference needs" in out.stdout and "panda_joint4: nominal" in out.stdout
    assert "warning: the TDE condition's worst value 0.97" in out.stdout
    paper = _cli("check", "paper")
    assert paper.returncode == 0 and "warning" not in paper.stdout


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p),
                MPLBACKEND="Agg")  # fmt: skip


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tdsmc", *args], capture_output=True,
                          text=True, env=_env(), timeout=600)  # fmt: skip


def test_the_robots_rules_are_reported_with_another_field_invalid(tmp_path):
    """Any invalid field hid the rules that need the robot's file (per-joint lengths, missing
    torque limits, the disturbance's joints, the joint task within the limits): a file with
    one more error reported fewer problems. Without one, the robot's defaults raise nothing."""
    def problems(data):
        with pytest.raises(ScenarioError) as e:
            Scenario.from_dict(data)
        return e.value.problems

    bad = {"time": {"substeps": 0}}
    substeps = "time.substeps: got 0; expected an integer in 1..1000"
    for robot in ({"model": "panda"}, {"model": "ur5"}):  # the robot's defaults: nothing more
        assert problems({"robot": robot, **bad}) == [substeps]
    assert problems({"robot": {"model": "ur5"}, "reference": {"omega_rad_s": [1, 1, 1]}, **bad}) \
        == [substeps]  # a Cartesian task: no joint task to judge
    got = problems({"robot": {"model": "panda"}, "uncertainty": {"damping": [1.0, 2.0]}, **bad})
    assert got == [substeps, "uncertainty.damping: got [1.0, 2.0]; expected a list of 7 numbers "
                             "(one per joint of panda)"]  # fmt: skip
    term = {"joint": 9, "amplitude": 1.0, "omega_rad_s": 1.0}
    got = problems({"robot": {"model": "ur5"}, "disturbance": {"terms": [term]}, **bad})
    assert got[1] == "disturbance.terms.0.joint: got 9; expected a joint index in 0..5 (ur5 has " \
                     "6 joints)"  # fmt: skip
    task = {"center_rad": [0, -0.78, 0, -2.35, 0, 1.57, 0.78], "phase_rad": [0] * 7,
            "amplitude_rad": [0.5, 3.0, 0.5, 0.3, 0.5, 0.4, 0.5],
            "omega_rad_s": [0.6, 0.8, 1.0, 30, 1.4, 1.6, 1.8]}  # fmt: skip
    alone = problems({"robot": {"model": "panda"}, "joint_reference": task})
    assert len(alone) == 3
    assert problems({"robot": {"model": "panda"}, "joint_reference": task, **bad}) == [substeps, *alone]
    p = tmp_path / "nolimit.xml"  # a joint without a torque limit: asked for, as when valid
    p.write_text(NOLIMIT_MJCF)
    got = problems({"robot": {"mjcf": str(p)}, **bad})
    assert got[0] == substeps and got[1].startswith("limits.tau_max: got nothing") and len(got) == 2
    assert problems({"robot": {"mjcf": str(p)}, "limits": {"tau_max": [40, 9]}, **bad}) == [substeps]
    got = problems({"robot": {"mjcf": str(tmp_path / "missing.xml")}, **bad})
    assert got[0] == substeps and got[1].startswith("robot.mjcf: got ") and "a loadable robot" in got[1]
    # found by a second hostile pass: the scenario's own problems alone (every field valid) are
    # not judged again (the missing limits were listed twice) ...
    (only,) = problems({"robot": {"mjcf": str(p)}})
    assert only.startswith("limits.tau_max: got nothing")
    got = problems({"robot": {"mjcf": str(p)}, "metrics": {"chattering_cutoff_hz": 600.0}})
    assert len(got) == 2 and len(set(got)) == 2
    # ... a robot file that fails is not the paper's 3 joints ...
    six = {"friction": {"viscous": [1.0] * 6}}
    for robot in ({"urdf": str(tmp_path / "missing.urdf")}, {"mjcf": 5}):
        (only,) = problems({"robot": robot, **six})
        assert only.startswith(f"robot.{next(iter(robot))}: got ")
    # ... and sections given as objects are judged as tables are
    from tdsmc.scenario.sections import LimitsSection, SensorsSection

    limits = LimitsSection(tau_max=(40.0, 9.0))
    Scenario(robot={"mjcf": str(p)}, limits=limits)
    with pytest.raises(ScenarioError) as e:
        Scenario(robot={"mjcf": str(p)}, limits=limits, seed=-1)
    assert [x.split(":")[0] for x in e.value.problems] == ["seed"]
    noise = SensorsSection(position_noise_std_rad=(1e-6, 1e-6))
    for extra in ({}, {"seed": -1}):
        with pytest.raises(ScenarioError) as e:
            Scenario(robot={"model": "panda"}, sensors=noise, **extra)
        assert e.value.problems[-1].startswith("sensors.position_noise_std_rad: got [1e-06, 1e-06]; "
                                               "expected a list of 7 numbers")  # fmt: skip
