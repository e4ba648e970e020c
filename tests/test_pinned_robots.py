"""Robot loading (``tdsmc.robots.loader``), its checks (``tdsmc.robots.checks``) and the
:class:`~tdsmc.robots.robot.Robot` methods, pinned: every validator's boundary on both sides
(the value at the bound accepted or refused as documented, one ulp past it the other way),
limits and torque notes against hand counts, dynamics and kinematics against direct Pinocchio
calls, locked values against their documented defaults, sampled states against their ranges.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from tdsmc.robots import checks, loader
from tdsmc.robots.loader import load_robot
from tdsmc.robots.robot import RobotError, _known

# ------------------------------------------------------------------------- inertia validator


def test_inertia_mass_boundary_both_sides():
    I = np.diag([1.0, 1.0, 1.0])
    assert checks.inertia_problem("b", 1.0, I) is None
    assert checks.inertia_problem("b", 0.0, np.zeros((3, 3))) is None  # a massless frame
    for bad in (-5e-324, -1.0, math.nan, math.inf):
        p = checks.inertia_problem("b", bad, I)
        assert p is not None and p.startswith("b: mass = ") and "expected a finite number >= 0" in p
    assert "inertia [[1.0, 2.0]]" in checks.inertia_problem("b", 1.0, [[1.0, 2.0]])
    bad = I.copy()
    bad[1, 2] = math.nan
    assert "expected finite numbers" in checks.inertia_problem("b", 1.0, bad)
    bad[1, 2] = math.inf
    assert "expected finite numbers" in checks.inertia_problem("b", 1.0, bad)


def test_massless_body_with_inertia_is_refused_a_point_mass_is_not():
    p = checks.inertia_problem("b", 0.0, np.diag([0.0, 0.0, 5e-324]))
    assert p is not None and "mass 0 with inertia moments" in p
    assert checks.inertia_problem("b", 1e-300, np.diag([1.0, 1.0, 1.0])) is None
    assert checks.inertia_problem("b", 2.0, np.zeros((3, 3))) is None  # a point mass
    assert checks.inertia_problem("b", 2.0, np.diag([0.0, 1.0, 1.0])) is None  # a thin rod


def test_negative_moment_boundary_both_sides():
    # tol = INERTIA_RTOL * largest |moment| = 1e-9 here; a moment of exactly -tol is accepted
    assert checks.INERTIA_RTOL == 1e-9
    at = np.diag([-1e-9, 1.0, 1.0])
    assert np.linalg.eigvalsh(at)[0] == -1e-9
    assert checks.inertia_problem("b", 1.0, at) is None
    past = np.diag([np.nextafter(-1e-9, -1.0), 1.0, 1.0])
    p = checks.inertia_problem("b", 1.0, past)
    assert p is not None and "a negative moment" in p and "[-1e-09, 1, 1]" in p
    # the tolerance is relative to the largest moment
    assert checks.inertia_problem("b", 1.0, np.diag([-0.9e-3, 1e6, 1e6])) is None
    assert "negative" in checks.inertia_problem("b", 1.0, np.diag([-1.1e-3, 1e6, 1e6]))
    # a tiny body: still relative (1e-300 floor only for an all-zero inertia)
    assert checks.inertia_problem("b", 1.0, np.diag([-0.9e-19, 1e-10, 1e-10])) is None
    assert "negative" in checks.inertia_problem("b", 1.0, np.diag([-2e-19, 1e-10, 1e-10]))


def _triangle_bound():
    """The largest I3 with 0.5 + 0.5 >= I3 - 1e-9 I3 in floating point, and the next float."""
    rtol = checks.INERTIA_RTOL
    x = 1.0 / (1.0 - rtol) - 64 * np.spacing(1.0)
    assert x - rtol * x <= 1.0
    while np.nextafter(x, 2.0) - rtol * np.nextafter(x, 2.0) <= 1.0:
        x = np.nextafter(x, 2.0)
    return float(x), float(np.nextafter(x, 2.0))


def test_triangle_inequality_boundary_both_sides():
    at, past = _triangle_bound()
    assert at - checks.INERTIA_RTOL * at <= 1.0 < past - checks.INERTIA_RTOL * past
    assert checks.inertia_problem("b", 1.0, np.diag([0.5, 0.5, at])) is None
    p = checks.inertia_problem("b", 1.0, np.diag([0.5, 0.5, past]))
    assert p is not None and "breaks the triangle inequality" in p
    # rotated: the same moments, not on the diagonal
    Q = Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix()
    assert checks.inertia_problem("b", 1.0, Q @ np.diag([0.1, 0.4, 0.5]) @ Q.T) is None  # a plate
    assert "triangle" in checks.inertia_problem("b", 1.0, Q @ np.diag([0.1, 0.1, 0.5]) @ Q.T)
    # an asymmetric matrix is judged by its symmetric part
    A = np.diag([1.0, 1.0, 1.0])
    A[0, 1] = 0.4
    A[1, 0] = -0.4
    assert checks.inertia_problem("b", 1.0, A) is None


# ---------------------------------------------------------------------------- URDF elements


def _inertial(mass="1", **kw):
    vals = {"ixx": "0.1", "iyy": "0.1", "izz": "0.1", "ixy": "0", "ixz": "0", "iyz": "0"} | kw
    attrs = " ".join(f'{k}="{v}"' for k, v in vals.items())
    return f'<inertial><mass value="{mass}"/><inertia {attrs}/></inertial>'


def test_urdf_inertia_problems_only_of_the_named_links():
    root = ET.fromstring(
        "<robot>"
        f'<link name="good">{_inertial()}</link>'
        f'<link name="tri">{_inertial(izz="0.3")}</link>'
        f'<link name="neg">{_inertial(ixx="-0.1")}</link>'
        f'<link name="nomass">{_inertial(mass="abc")}</link>'
        f'<link name="badval">{_inertial(ixy="q", iyz="r")}</link>'
        '<link name="bare"/>'
        '<link name="nomasstag"><inertial><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>'
        '<link name="noinertia"><inertial><mass value="2"/></inertial></link>'
        "</robot>"
    )
    names = ["good", "tri", "neg", "nomass", "badval", "bare", "nomasstag", "noinertia"]
    probs = checks.urdf_inertia_problems(root, "U", names)
    joined = "\n".join(probs)
    assert len(probs) == 6, joined
    assert "U: link 'tri' <inertial>" in joined and "triangle" in joined
    assert 'izz="0.3"' in joined  # the attributes as written
    assert "U: link 'neg' <inertial>" in joined and "negative moment" in joined
    assert "link 'nomass' <inertial> <mass> value = 'abc': expected a number" in joined
    assert "ixy = 'q'" in joined and "iyz = 'r'" in joined
    assert "link 'nomasstag'" in joined and "mass 0 with inertia" in joined
    assert "noinertia" not in joined and "'good'" not in joined and "'bare'" not in joined
    assert checks.urdf_inertia_problems(root, "U", ["good", "bare"]) == []
    assert checks.urdf_bad_inertia_links(root, names) == {"tri", "neg", "nomass", "badval",
                                                          "nomasstag"}  # fmt: skip


def test_urdf_moving_links_against_a_hand_count():
    root = ET.fromstring(
        "<robot>" + "".join(f'<link name="{n}"/>' for n in "base a b c d e f".split())
        + '<joint name="fa" type="fixed"><parent link="base"/><child link="a"/></joint>'
        + '<joint name="jb" type="revolute"><parent link="a"/><child link="b"/></joint>'
        + '<joint name="fc" type="fixed"><parent link="b"/><child link="c"/></joint>'
        + '<joint name="jd" type="prismatic"><parent link="base"/><child link="d"/></joint>'
        + '<joint name="je" type="continuous"><parent link="d"/><child link="e"/></joint>'
        + '<joint name="jf" type="revolute"><child link="f"/><parent link="base"/></joint>'
        + "</robot>"
    )  # fmt: skip
    assert checks.urdf_moving_links(root, []) == ["b", "c", "d", "e", "f"]
    assert checks.urdf_moving_links(root, ["jb"]) == ["d", "e", "f"]
    assert checks.urdf_moving_links(root, {"jd": 0.0}) == ["b", "c", "e", "f"]
    assert checks.urdf_moving_links(root, ["jd", "je", "jb", "jf"]) == []
    # a loop does not hang
    loop = ET.fromstring('<robot><link name="a"/><link name="b"/>'
                         '<joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint>'
                         '<joint name="y" type="fixed"><parent link="b"/><child link="a"/></joint>'
                         "</robot>")  # fmt: skip
    assert checks.urdf_moving_links(loop, []) == []


def _lim(**kw):
    return "<limit " + " ".join(f'{k}="{v}"' for k, v in kw.items()) + "/>"


def _j(name, jt, lim=""):
    return f'<joint name="{name}" type="{jt}">{lim}</joint>'


def test_urdf_element_problems_each_rule_and_its_boundary():
    ok = dict(lower="-1", upper="1", effort="1", velocity="1")
    root = ET.fromstring(
        '<robot name="r">'
        + _j("rev_ok", "revolute", _lim(**ok))
        + _j("equal", "revolute", _lim(lower="0.5", upper="0.5", effort="1", velocity="1"))
        + _j("cont_nolim", "continuous")
        + _j("cont_backwards", "continuous", _lim(lower="2", upper="1", effort="1", velocity="1"))
        + _j("fixed_lim", "fixed", _lim(lower="x"))
        + _j("only_neg_lower", "prismatic", _lim(lower="-0.5", effort="1", velocity="1"))
        + "</robot>"
    )
    assert checks.urdf_element_problems(root, "W") == []
    root = ET.fromstring(
        "<robot>"
        + _j("rev_nolim", "revolute")
        + _j("pri_nolim", "prismatic")
        + _j("no_effort", "revolute", _lim(lower="0", upper="1", velocity="1"))
        + _j("no_velocity", "prismatic", _lim(lower="0", upper="1", effort="1"))
        + _j("no_both", "continuous", _lim())
        + _j("backwards", "revolute", _lim(lower="1", upper=np.nextafter(1.0, 0.0), effort="1",
                                           velocity="1"))  # fmt: skip
        + _j("nan_text", "revolute", _lim(lower="low", upper="1", effort="1", velocity="1"))
        + _j("only_pos_lower", "revolute", _lim(lower="0.5", effort="1", velocity="1"))
        + "</robot>"
    )
    probs = checks.urdf_element_problems(root, "W")
    assert probs[0] == "W: <robot> has no name attribute; expected <robot name=\"...\">"
    joined = "\n".join(probs)
    assert "joint 'rev_nolim' (type revolute) has no <limit>" in joined
    assert "joint 'pri_nolim' (type prismatic) has no <limit>" in joined
    assert "joint 'no_effort' <limit> has no effort attribute" in joined
    assert "joint 'no_velocity' <limit> has no velocity attribute" in joined
    assert "joint 'no_both' <limit> has no effort or velocity attribute" in joined
    assert "joint 'backwards' <limit lower=1.0 upper=0.9999999999999999>" in joined
    assert "joint 'nan_text' <limit lower='low'>: expected a number" in joined
    assert "joint 'only_pos_lower' <limit lower=0.5 upper=0.0>" in joined
    assert len(probs) == 9, joined


def test_urdf_effort_notes_against_a_hand_count():
    root = ET.fromstring(
        "<robot>"
        + _j("given", "revolute", _lim(effort="12.5"))
        + _j("tiny", "prismatic", _lim(effort="5e-324"))
        + _j("zero", "revolute", _lim(effort="0"))
        + _j("negative", "continuous", _lim(effort="-3"))
        + _j("text", "revolute", _lim(effort="lots"))
        + _j("infinite", "revolute", _lim(effort="inf"))
        + _j("absent", "revolute", _lim(velocity="1"))
        + _j("nolimit", "continuous")
        + _j("fixed", "fixed")
        + "</robot>"
    )
    assert checks.urdf_effort_notes(root) == {
        "zero": '<limit effort="0">',
        "negative": '<limit effort="-3">',
        "text": '<limit effort="lots">',
        "infinite": '<limit effort="inf">',
        "absent": '<limit effort="None">',
        "nolimit": "no <limit> (type continuous)",
    }


# ------------------------------------------------------------------------------------ MJCF


def test_mjcf_inertia_problems_each_form():
    root = ET.fromstring(
        "<mujoco><worldbody>"
        '<body name="ok"><inertial mass="1" diaginertia="1 1 1"/></body>'
        '<body name="full_ok"><inertial mass="1" fullinertia="1 1 1 0.1 0 0"/></body>'
        '<body name="tri"><inertial mass="1" diaginertia="0.1 0.1 0.5"/></body>'
        '<body name="fulltri"><inertial mass="1" fullinertia="0.1 0.1 0.5 0 0 0"/></body>'
        '<body name="short"><inertial mass="1" diaginertia="1 1"/></body>'
        '<body name="long"><inertial mass="1" fullinertia="1 1 1 0 0"/></body>'
        '<body name="text"><inertial mass="1" diaginertia="a b c"/></body>'
        '<body name="badmass"><inertial mass="heavy" diaginertia="1 1 1"/></body>'
        '<body name="negmass"><inertial mass="-1" diaginertia="1 1 1"/></body>'
        '<body name="geoms"><inertial mass="1"/></body>'
        '<body><inertial mass="1" diaginertia="-1 1 1"/></body>'
        '<body name="none"/>'
        "</worldbody></mujoco>"
    )
    probs = checks.mjcf_inertia_problems(root, "M")
    joined = "\n".join(probs)
    assert len(probs) == 8, joined
    assert "M: body 'tri' <inertial>" in joined and 'diaginertia="0.1 0.1 0.5"' in joined
    assert "body 'fulltri'" in joined and 'fullinertia="0.1 0.1 0.5 0 0 0"' in joined
    assert "body 'short' <inertial> diaginertia: got '1 1'; expected 3 numbers" in joined
    assert "body 'long' <inertial> fullinertia: got '1 1 1 0 0'; expected 6 numbers" in joined
    assert "body 'text' <inertial> diaginertia: got 'a b c'; expected 3 numbers" in joined
    assert "body 'badmass' <inertial> mass = 'heavy': expected a number" in joined
    assert "body 'negmass'" in joined and "mass = -1.0" in joined
    assert "body '(unnamed)'" in joined and "negative moment" in joined
    # fullinertia's off-diagonal order is ixy ixz iyz: a valid full tensor with them
    I = np.array([[0.3, 0.05, -0.02], [0.05, 0.4, 0.01], [-0.02, 0.01, 0.35]])
    good = ET.fromstring('<mujoco><worldbody><body name="b"><inertial mass="1" '
                         'fullinertia="0.3 0.4 0.35 0.05 -0.02 0.01"/></body></worldbody></mujoco>')
    assert checks.mjcf_inertia_problems(good, "M") == []
    # a rod along x written with the order swapped would break the triangle
    rod = 'fullinertia="0 1 1 0 0 0"'
    assert checks.mjcf_inertia_problems(ET.fromstring(
        f'<mujoco><worldbody><body><inertial mass="1" {rod}/></body></worldbody></mujoco>'),
        "M") == []  # fmt: skip
    bad_order = 'fullinertia="1 1 0 0 0 0"'  # izz 0: I1 + I2 >= I3 holds, fine
    assert checks.mjcf_inertia_problems(ET.fromstring(
        f'<mujoco><worldbody><body><inertial mass="1" {bad_order}/></body></worldbody></mujoco>'),
        "M") == []  # fmt: skip
    assert np.all(np.linalg.eigvalsh(I) > 0)


_EFFORT_MJCF = """<mujoco><worldbody><body name="b0">{bodies}</body></worldbody>
<actuator>{actuators}</actuator></mujoco>"""


def _effort_model():
    joints = ["motor", "two_motors", "frc", "frc_and_motor", "position", "free", "zero",
              "general", "asym", "gear_neg"]  # fmt: skip
    bodies = ""
    for i, j in enumerate(joints):
        extra = ""
        if j == "frc":
            extra = ' actuatorfrcrange="-5 7"'
        if j == "frc_and_motor":
            extra = ' actuatorfrcrange="-10 10"'
        bodies += (f'<body name="b{i + 1}"><joint name="{j}" type="hinge" axis="0 0 1"{extra}/>'
                   '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>')  # fmt: skip
    acts = (
        '<motor name="m1" joint="motor" gear="2" ctrlrange="-3 4"/>'
        '<motor name="m2a" joint="two_motors" gear="1" ctrlrange="-1 1"/>'
        '<motor name="m2b" joint="two_motors" gear="3" forcerange="-2 2"/>'
        '<motor name="m4" joint="frc_and_motor" gear="1" ctrlrange="-20 20"/>'
        '<position name="p5" joint="position" kp="10" ctrlrange="-1 1"/>'
        '<motor name="z7" joint="zero" gear="0" ctrlrange="-1 1"/>'
        '<general name="g8" joint="general" gainprm="3" ctrlrange="-2 2"/>'
        '<motor name="a9" joint="asym" gear="1" ctrlrange="-6 2.5"/>'
        '<motor name="n10" joint="gear_neg" gear="-4" ctrlrange="-1 1"/>'
    )
    return mujoco.MjModel.from_xml_string(_EFFORT_MJCF.format(bodies=bodies, actuators=acts)), joints


def test_mjcf_effort_limits_against_hand_computed_bounds():
    model, joints = _effort_model()
    limits, notes = checks.mjcf_effort_limits(model, joints + ["ghost"])
    expected = {
        "motor": 2 * 3.0,  # gear x the smaller |ctrlrange| end
        "two_motors": 1 * 1.0 + 3 * 2.0,  # the actuators add up
        "frc": 5.0,  # the smaller |actuatorfrcrange| end
        "frc_and_motor": 10.0,  # the smaller of the joint's bound and the actuator's 20
        "position": math.inf,
        "free": math.inf,
        "zero": math.inf,
        "general": 3.0 * 2.0,  # gain x ctrl
        "asym": 2.5,
        "gear_neg": 4.0,
        "ghost": math.inf,
    }
    assert dict(zip(joints + ["ghost"], limits, strict=True)) == expected
    assert notes == {
        "position": "actuator 'p5' has no forcerange and the joint no actuatorfrcrange",
        "free": "no actuator drives it and it has no actuatorfrcrange",
        "zero": "its actuator or actuatorfrcrange bounds it at 0",
        "ghost": "not a joint of the compiled MuJoCo model",
    }
    # the order follows the names asked for
    lim2, _ = checks.mjcf_effort_limits(model, ["frc", "motor"])
    assert lim2 == [5.0, 6.0]


def test_limits_line_and_stderr_reason_and_check_problems():
    assert checks.limits_line(["a", "b", "c"], [35.0, math.inf, 0.5], {}) == "tau_max = [35, T_b, 0.5]"
    with pytest.raises(ValueError):
        checks.limits_line(["a"], [1.0, 2.0], {})
    text = "Error: bad joint\n  at line 12 in urdf.cpp\n\nError: bad joint\nother thing\n"
    assert checks.stderr_reason(text) == "bad joint; other thing"
    assert checks.stderr_reason("") == ""
    checks.check_problems([])
    with pytest.raises(RobotError, match=r"^one; two$"):
        checks.check_problems(["one", "two"])


def test_captured_stderr_collects_what_c_code_writes():
    with checks.captured_stderr() as err:
        os.write(2, b"from C\n")
    assert err["text"] == "from C\n"
    with checks.captured_stderr() as err:
        pass
    assert err["text"] == ""


def test_captured_stderr_gives_the_process_its_stderr_back(capfd):
    capfd.readouterr()
    with checks.captured_stderr() as err:
        os.write(2, b"inside\n")
    os.write(2, b"after\n")
    assert err["text"] == "inside\n"
    assert capfd.readouterr().err == "after\n"


# --------------------------------------------------------------------------- Robot and limits

_ARM = """<?xml version="1.0"?>
<robot name="arm3">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.2 -0.1 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2.5" effort="{e1}" velocity="{v1}"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.02"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0.05" rpy="0 0.4 0"/><axis xyz="0 1 0"/>
    <limit effort="7" velocity="0"/></joint>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1.2"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.012" iyz="0.0005" izz="0.011"/></inertial></link>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0.02 0" rpy="0.1 0 -0.2"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.2" effort="0" velocity="0.5"/></joint>
  <link name="l3"><inertial><origin xyz="0.05 0 0"/><mass value="0.7"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.1 0 0.02"/></joint>
  <link name="tool"/>
</robot>
"""


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory):
    p = tmp_path_factory.mktemp("arm") / "arm3.urdf"
    p.write_text(_ARM.format(e1="20", v1="3"))
    return p


@pytest.fixture(scope="module")
def arm(arm_path):
    return load_robot(arm_path)


def test_known_limit_boundary():
    assert _known(0.0) == math.inf and _known(-1.0) == math.inf and _known(-0.0) == math.inf
    assert _known(5e-324) == 5e-324 and _known(3.5) == 3.5


def test_limits_and_notes_as_written(arm):
    assert repr(arm) == f"Robot('arm3', n_dof=3, source={str(arm.source)!r})"
    assert arm.joint_names == ("j1", "j2", "j3") and arm.n_dof == 3
    np.testing.assert_array_equal(arm.position_lower, [-2.0, -math.inf, -0.1])
    np.testing.assert_array_equal(arm.position_upper, [2.5, math.inf, 0.2])
    np.testing.assert_array_equal(arm.velocity_limit, [3.0, math.inf, 0.5])
    np.testing.assert_array_equal(arm.effort_limit, [20.0, 7.0, math.inf])
    assert arm.effort_notes == {"j3": '<limit effort="0">'}
    np.testing.assert_array_equal(arm.gravity_vector, [0.0, 0.0, -9.81])
    assert arm.ee_frame == "tool" and arm.format == "urdf" and arm.locked_joints == {}
    for a in (arm.position_lower, arm.effort_limit, arm.gravity_vector):
        assert not a.flags.writeable


def test_pin_q_of_a_continuous_joint(arm):
    q = np.array([0.3, 2.2, -0.05])
    pq = arm.pin_q(q)
    assert arm.pin_model.nq == 4
    np.testing.assert_array_equal(pq, [0.3, math.cos(2.2), math.sin(2.2), -0.05])
    with pytest.raises(ValueError, match=r"q: shape \(2,\), expected \(3,\) for arm3"):
        arm.pin_q([0.0, 0.0])
    with pytest.raises(ValueError, match=r"q = \[0.0, nan, 0.0\]: expected finite numbers"):
        arm.pin_q([0.0, math.nan, 0.0])


def test_dynamics_methods_are_pinocchios(arm):
    pm, d = arm.pin_model, arm.pin_model.createData()
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = rng.uniform([-2, -3, -0.1], [2.5, 3, 0.2])
        qd, qdd, tau = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        pq = arm.pin_q(q)
        M = arm.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        ref_M = np.column_stack([pin.rnea(pm, d, pq, np.zeros(3), e) - pin.rnea(
            pm, d, pq, np.zeros(3), np.zeros(3)) for e in np.eye(3)])  # fmt: skip
        np.testing.assert_allclose(M, ref_M, atol=1e-12)
        b = pin.rnea(pm, d, pq, qd, np.zeros(3))
        np.testing.assert_allclose(arm.bias(q, qd), b, atol=1e-12)
        g = pin.rnea(pm, d, pq, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(arm.gravity(q), g, atol=1e-12)
        np.testing.assert_allclose(arm.coriolis_matrix(q, qd) @ qd, b - g, atol=1e-12)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), M @ qdd + b, atol=1e-12)
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau),
                                   np.linalg.solve(M, tau - b), atol=1e-10)  # fmt: skip


def test_kinematics_methods_are_pinocchios(arm):
    pm, d = arm.pin_model, arm.pin_model.createData()
    q = np.array([0.4, -1.1, 0.07])
    pin.framesForwardKinematics(pm, d, arm.pin_q(q))
    tool, l2 = pm.getFrameId("tool"), pm.getFrameId("l2")
    np.testing.assert_allclose(arm.fk(q), d.oMf[tool].translation, atol=1e-15)
    np.testing.assert_allclose(arm.fk(q, "l2"), d.oMf[l2].translation, atol=1e-15)
    R, p = arm.fk_pose(q, "l2")
    np.testing.assert_allclose(R, d.oMf[l2].rotation, atol=1e-15)
    np.testing.assert_allclose(p, d.oMf[l2].translation, atol=1e-15)
    # the Jacobian against central differences of fk and of the orientation
    J = arm.jacobian(q)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        np.testing.assert_allclose(J[:3, k], (arm.fk(q + e) - arm.fk(q - e)) / (2 * h), atol=1e-8)
        Rp, _ = arm.fk_pose(q + e)
        Rm, _ = arm.fk_pose(q - e)
        w = Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * h)
        np.testing.assert_allclose(J[3:, k], w, atol=1e-7)
    assert arm.frame_id() == tool and arm.frame_id("l2") == l2
    with pytest.raises(ValueError, match=r"frame = 'tol': no such frame.*did you mean 'tool'"):
        arm.fk(q, "tol")


def test_with_payload_validators_both_sides(arm):
    arm.with_payload(0.0)  # no payload: accepted
    base_mass = arm.rbd.mass.copy()
    heavy = arm.with_payload(1.5, com=(0.0, 0.0, 0.0))
    assert heavy.mass[2] == pytest.approx(base_mass[2] + 1.5, rel=1e-14)
    np.testing.assert_array_equal(heavy.mass[:2], base_mass[:2])
    np.testing.assert_array_equal(arm.rbd.mass, base_mass)  # the robot is unchanged
    for bad in (-5e-324, math.nan, math.inf, "x", None):
        with pytest.raises(ValueError, match="payload mass = .*expected a finite number >= 0"):
            arm.with_payload(bad)
    with pytest.raises(ValueError, match=r"payload com = \[0.0, 0.0\]: expected 3 finite"):
        arm.with_payload(1.0, com=(0.0, 0.0))
    with pytest.raises(ValueError, match="payload com"):
        arm.with_payload(1.0, com=(0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match="payload inertia: expected a finite 3x3"):
        arm.with_payload(1.0, inertia=np.eye(2))
    with pytest.raises(ValueError, match="payload inertia: expected a finite 3x3"):
        arm.with_payload(1.0, inertia=np.full((3, 3), math.nan))
    # symmetric to 1e-12 (relative to max(1, largest entry)): both sides
    near = np.diag([0.1, 0.1, 0.1])
    near[0, 1] = 0.9e-12
    arm.with_payload(1.0, inertia=near)
    far = np.diag([0.1, 0.1, 0.1])
    far[0, 1] = 2e-12
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        arm.with_payload(1.0, inertia=far)
    arm.with_payload(1.0, inertia=np.diag([0.0, 0.1, 0.1]))  # semi-definite: accepted
    # a rounding-level negative moment, inside the tolerance: accepted (Pinocchio's Inertia
    # refused it with a RuntimeError before), the payload within 2e-12 of the one asked for
    tiny = arm.with_payload(1.0, inertia=np.diag([-0.9e-12, 0.1, 0.1]))
    exact = arm.with_payload(1.0, inertia=np.diag([0.0, 0.1, 0.1]))
    np.testing.assert_allclose(tiny.inertia, exact.inertia, rtol=0, atol=2e-12)
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        arm.with_payload(1.0, inertia=np.diag([-1.5e-12, 0.1, 0.1]))
    # the tolerances scale with the largest entry above 1
    big = np.diag([10.0, 10.0, 10.0])
    big[0, 1] = 0.9e-11
    arm.with_payload(1.0, inertia=big)
    big[0, 1] = 2e-11
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        arm.with_payload(1.0, inertia=big)
    arm.with_payload(1.0, inertia=np.diag([-0.9e-11, 10.0, 10.0]))
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        arm.with_payload(1.0, inertia=np.diag([-1.1e-11, 10.0, 10.0]))
    with pytest.raises(ValueError, match="symmetric positive semi-definite"):
        arm.with_payload(1.0, inertia=np.diag([-2e-12, 0.1, 0.1]))
    # all problems at once
    with pytest.raises(ValueError) as e:
        arm.with_payload(-1.0, com=(0.0,), inertia=np.eye(2))
    assert str(e.value).count("; ") == 2
    with pytest.raises(ValueError, match="fixed to the base, carries no payload"):
        arm.with_payload(1.0, frame="base")


def test_payload_inertia_is_added_in_the_frames_axes(arm):
    """A payload off the body's origin, with its own inertia, against Pinocchio's Inertia
    algebra done by hand (the tool frame sits at (0.1, 0, 0.02) in l3)."""
    Ic = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, 0.0], [0.0, 0.0, 0.025]])
    m = arm.with_payload(0.8, com=(0.01, -0.02, 0.03), inertia=Ic)
    pm = arm.pin_model.copy()
    f = pm.frames[pm.getFrameId("tool")]
    pm.inertias[f.parentJoint] = pm.inertias[f.parentJoint] + f.placement.act(
        pin.Inertia(0.8, np.array([0.01, -0.02, 0.03]), Ic))
    from tdsmc.robots import rbd

    ref = rbd.from_pinocchio(pm)
    np.testing.assert_allclose(m.mass, ref.mass, rtol=1e-14)
    np.testing.assert_allclose(m.lever, ref.lever, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(m.inertia, ref.inertia, rtol=1e-13, atol=1e-16)
    # and not the same as with the inertia ignored
    assert not np.allclose(arm.with_payload(0.8, com=(0.01, -0.02, 0.03)).inertia, m.inertia)


def test_duplicate_frame_name_gives_the_body_frame(tmp_path):
    text = _ARM.format(e1="20", v1="3").replace('name="tool"', 'name="j3"').replace(
        'link="tool"', 'link="j3"')  # fmt: skip
    p = tmp_path / "dup.urdf"
    p.write_text(text)
    robot = load_robot(p, ee_frame="j3")
    ids = [i for i, f in enumerate(robot.pin_model.frames) if f.name == "j3"]
    assert len(ids) == 2
    assert robot.pin_model.frames[robot.frame_id()].type == pin.FrameType.BODY
    assert robot.frame_id("j3") == robot.frame_id()


# ------------------------------------------------------------------------------- loading


def test_resolve_locked_forms_defaults_and_boundaries(arm_path):
    full = pin.buildModelFromUrdf(str(arm_path))
    r = loader._resolve_locked
    assert r(full, (), "s") == {}
    assert r(full, "j1", "s") == {"j1": 0.0}
    assert r(full, ["j1"], "s") == {"j1": 0.0}
    assert r(full, {"j3"}, "s") == {"j3": 0.0}
    assert r(full, frozenset({"j2"}), "s") == {"j2": 0.0}
    assert r(full, {"j1": 1.25, "j3": "0.1"}, "s") == {"j1": 1.25, "j3": 0.1}
    with pytest.raises(RobotError, match=r"locked_joints = 3: expected a list of joint names"):
        r(full, 3, "s")
    with pytest.raises(RobotError, match=r"all 3 joints locked, expected at least one free"):
        r(full, ["j1", "j2", "j3"], "s")
    assert len(r(full, ["j1", "j2"], "s")) == 2
    with pytest.raises(RobotError) as e:
        r(full, {"jj1": 0.0, "j1": "x", "j2": math.nan, "j3": math.inf}, "src")
    msg = str(e.value)
    assert "'jj1' is not a moving joint of 'src'" in msg and "did you mean 'j1'" in msg
    assert "locked_joints['j1'] = 'x': expected a number" in msg
    assert "locked_joints['j2'] = nan: expected a finite number" in msg
    assert "locked_joints['j3'] = inf: expected a finite number" in msg
    # default value: 0 clipped into [lower, upper]
    for lo, hi, want in ((-1.0, 2.0, 0.0), (0.25, 2.0, 0.25), (-2.0, -0.5, -0.5), (0.3, 0.3, 0.3),
                         (0.0, 0.0, 0.0)):  # fmt: skip
        full.lowerPositionLimit[0], full.upperPositionLimit[0] = lo, hi
        assert r(full, ["j1"], "s") == {"j1": want}
    full.lowerPositionLimit[0], full.upperPositionLimit[0] = 1.0, np.nextafter(1.0, 0.0)
    assert r(full, ["j1"], "s") == {"j1": 0.0}  # lower > upper: 0


def test_with_default_locks():
    w = loader._with_default_locks
    assert w(("a",), ()) == ("a",)
    marker = object()
    assert w(marker, ()) is marker and w(marker, ("f",)) is marker
    assert w((), ("f1", "f2")) == ("f1", "f2")
    assert w("x", ("f1",)) == ("f1", "x")
    assert w(["f2", "x"], ("f1", "f2")) == ("f1", "f2", "x")
    assert w({"f2": 0.01}, ("f1", "f2")) == {"f1": None, "f2": 0.01}
    assert w({"x": 1.0}, ("f1",)) == {"f1": None, "x": 1.0}


def test_locked_joint_value_reaches_the_model(arm_path):
    robot = load_robot(arm_path, {"j2": 0.7})
    assert robot.joint_names == ("j1", "j3") and robot.locked_joints == {"j2": 0.7}
    full = load_robot(arm_path)
    q = np.array([0.3, 0.7, 0.05])
    np.testing.assert_allclose(robot.fk([0.3, 0.05]), full.fk(q), atol=1e-14)
    M = full.mass_matrix(q)
    np.testing.assert_allclose(robot.mass_matrix([0.3, 0.05]), M[np.ix_([0, 2], [0, 2])],
                               atol=1e-14)  # fmt: skip
    # the MuJoCo URDF fixes the locked joint at its value too
    text = loader.mujoco_urdf(robot)
    root = ET.fromstring(text)
    j2 = next(j for j in root.findall("joint") if j.get("name") == "j2")
    assert j2.get("type") == "fixed"


def test_empty_position_range_is_refused_a_one_ulp_range_is_not(tmp_path):
    p = tmp_path / "stuck.urdf"
    p.write_text(_ARM.format(e1="20", v1="3").replace('lower="-2" upper="2.5"',
                                                      'lower="0.5" upper="0.5"'))  # fmt: skip
    with pytest.raises(RobotError, match=r"joints 'j1' \[0.5, 0.5\] have an empty position range"):
        load_robot(p)
    assert load_robot(p, ["j1"]).n_dof == 2  # locking it is the way out
    p.write_text(_ARM.format(e1="20", v1="3").replace(
        'lower="-2" upper="2.5"', f'lower="0.5" upper="{float(np.nextafter(0.5, 1.0))!r}"'))  # fmt: skip
    assert load_robot(p).n_dof == 3


def test_default_ee_frame_is_the_last_frame(arm_path):
    robot = load_robot(arm_path)
    assert robot.ee_frame == robot.pin_model.frames[len(robot.pin_model.frames) - 1].name
    assert load_robot(arm_path, ee_frame="l1").ee_frame == "l1"
    assert load_robot(arm_path, name="mine").name == "mine"


def test_lookup_and_names(tmp_path, arm_path):
    assert loader.is_robot_path(Path("panda")) and loader.is_robot_path("a/b")
    assert loader.is_robot_path("x.urdf") and not loader.is_robot_path("panda")
    assert not loader.is_robot_path(3)
    assert loader.lookup_robot("panda") == ("bundled", "panda")
    assert loader.lookup_robot(str(arm_path)) == ("urdf", arm_path)
    xml = tmp_path / "m.XML"
    xml.write_text("<mujoco/>")
    assert loader.lookup_robot(xml) == ("mjcf", xml)
    (tmp_path / "m.mjcf").write_text("<mujoco/>")
    assert loader.lookup_robot(tmp_path / "m.mjcf")[0] == "mjcf"
    with pytest.raises(RobotError, match="unknown extension '.sdf'"):
        loader.lookup_robot(tmp_path / "a.sdf")
    with pytest.raises(RobotError, match="no such file"):
        loader.lookup_robot(tmp_path / "none.urdf")
    (tmp_path / "dir.urdf").mkdir()
    with pytest.raises(RobotError, match="no such file"):
        loader.lookup_robot(tmp_path / "dir.urdf")
    with pytest.raises(RobotError, match=r"robot = 3.5: expected a bundled robot name"):
        loader.lookup_robot(3.5)
    names = loader.robot_names()
    assert names[:3] == list(loader.BUNDLED) and len(names) == len(set(names))
    extra = loader.example_robot_data_urdfs()
    if extra:
        name = sorted(extra)[0]
        kind, where = loader.lookup_robot(name)
        assert kind == "example-robot-data" and where == extra[name] and where.is_file()
        assert all(p.suffix == ".urdf" for p in extra.values())
    msg = loader.unknown_robot_message("pandaa", {})
    assert "pip install 'tdsmc[robots]'" in msg and "did you mean 'panda'" in msg
    msg = loader.unknown_robot_message("ur55", {"kinova": Path("k.urdf"), "ur10": Path("u.urdf")})
    assert "(2 names, e.g. ['kinova', 'ur10'])" in msg and "'ur5'" in msg


def test_fara_refuses_locks_and_keeps_its_paper_limits():
    with pytest.raises(RobotError, match="the FARA AT2's closed form has all 3 joints"):
        load_robot("fara_at2", ["joint1"])
    fara = load_robot("fara_at2")
    np.testing.assert_array_equal(fara.effort_limit, [35.0, 55.0, 30.0])
    assert np.all(np.isinf(fara.position_lower)) and np.all(fara.position_lower < 0)
    assert np.all(np.isinf(fara.position_upper)) and np.all(fara.position_upper > 0)
    assert np.all(np.isinf(fara.velocity_limit))
    assert fara.format == "closed_form" and fara.ee_frame == "tool"


def test_sample_states_cover_their_ranges(arm):
    states = list(loader.sample_states(arm, 400, seed=3))
    q, qd, qdd, tau = (np.array(x) for x in zip(*states, strict=True))
    lo = [-2.0, -math.pi, -0.1]
    hi = [2.5, math.pi, 0.2]
    vmax = [3.0, 3.0, 0.5]
    emax = [20.0, 7.0, 10.0]
    for a, l, h in ((q, lo, hi), (qd, np.negative(vmax), vmax), (qdd, [-5.0] * 3, [5.0] * 3),
                    (tau, np.negative(emax), emax)):  # fmt: skip
        assert np.all(a >= l) and np.all(a <= h)
        span = np.subtract(h, l)
        assert np.all(a.min(axis=0) < np.add(l, 0.03 * span))
        assert np.all(a.max(axis=0) > np.subtract(h, 0.03 * span))
    again = list(loader.sample_states(arm, 400, seed=3))
    np.testing.assert_array_equal(np.array([s[0] for s in again]), q)
    assert not np.array_equal(np.array([s[0] for s in loader.sample_states(arm, 400, seed=4)]), q)


def test_mujoco_model_argument_boundaries(arm):
    m = loader.mujoco_model(arm, timestep=5e-324, integrator="implicitfast")
    assert m.opt.timestep == 5e-324
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for bad in (0.0, -0.001, math.inf, math.nan):
        with pytest.raises(ValueError, match="timestep = .*expected a finite number > 0"):
            loader.mujoco_model(arm, timestep=bad)
    m = loader.mujoco_model(arm)
    assert m.opt.timestep == 0.0005 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(m.opt.gravity, arm.gravity_vector)
    np.testing.assert_array_equal(m.dof_armature, arm.rbd.armature)
    for bit in ("CONTACT", "CONSTRAINT", "EQUALITY", "LIMIT", "FRICTIONLOSS", "ACTUATION",
                "SPRING", "DAMPER"):  # fmt: skip
        assert m.opt.disableflags & int(getattr(mujoco.mjtDisableBit, f"mjDSBL_{bit}"))
    assert loader.mujoco_removed(arm) == {}
    assert loader._one_line(ValueError("a\n  b\tc")) == "a b c"


_MJCF = """<mujoco model="m2">{option}
<worldbody><body name="b1" pos="0 0 0.1"><joint name="h1" type="hinge" axis="0 0 1" range="-2 2"/>
<inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.02"/>
<body name="b2" pos="0.3 0 0" quat="0.9 0.1 0.3 0.2"><joint name="h2" type="hinge" axis="0 1 0" range="-2 2" ref="0.3" pos="0.05 0.02 -0.03"/>
<inertial pos="0.1 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>
<body name="b3" pos="0.2 0 0" gravcomp="1"><joint name="s3" type="slide" axis="1 0 0" range="-0.1 0.1" damping="0.5" frictionloss="0.2" stiffness="3" armature="0.01"/>
<inertial pos="0.05 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/></body></body></body></worldbody>
<actuator><motor joint="h1" gear="2" ctrlrange="-5 5"/><motor name="m2" joint="h2" ctrlrange="-1 1"/></actuator>
<sensor><jointpos joint="h1"/></sensor>
<keyframe><key name="k" qpos="0 0 0"/></keyframe>
</mujoco>"""


def test_mjcf_gravity_option_and_flag(tmp_path):
    p = tmp_path / "g.xml"
    p.write_text(_MJCF.format(option=""))
    np.testing.assert_array_equal(load_robot(p).gravity_vector, [0.0, 0.0, -9.81])
    p.write_text(_MJCF.format(option='<option gravity="0 -3 -1.5"/>'))
    robot = load_robot(p)
    np.testing.assert_array_equal(robot.gravity_vector, [0.0, -3.0, -1.5])
    assert robot.name == "m2" and robot.format == "mjcf"
    np.testing.assert_array_equal(robot.effort_limit, [10.0, 1.0, math.inf])
    assert loader.mujoco_removed(robot) == {"actuators": 2, "sensors": 1, "keyframes": 1,
                                            "bodies with gravity compensation": 1}  # fmt: skip
    m = loader.mujoco_model(robot)
    for name in ("dof_damping", "dof_frictionloss", "jnt_stiffness", "jnt_limited", "body_gravcomp"):
        assert not np.any(getattr(m, name)), name
    assert m.nu == 0 and m.nkey == 0 and m.nsensor == 0
    np.testing.assert_array_equal(m.dof_armature, robot.rbd.armature)
    assert robot.rbd.armature[2] == 0.01
    assert m.opt.density == 0.0 and m.opt.viscosity == 0.0 and not np.any(m.opt.wind)
    assert not m.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)
    p.write_text(_MJCF.format(option='<option gravity="0 -3 -1.5"><flag gravity="disable"/></option>'))
    np.testing.assert_array_equal(load_robot(p).gravity_vector, [0.0, 0.0, 0.0])
    p.write_text(_MJCF.format(option='<option><flag gravity="enable"/></option>'))
    np.testing.assert_array_equal(load_robot(p).gravity_vector, [0.0, 0.0, -9.81])
    p.write_text("<robot/>")
    with pytest.raises(RobotError, match="root element <robot>, expected <mujoco>"):
        load_robot(p)
    p.write_text('<mujoco><worldbody><body><joint name="bj" type="ball"/>'
                 '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>')
    with pytest.raises(RobotError, match=r"\['bj'\] are free or ball joints"):
        load_robot(p)


@pytest.mark.parametrize("locked", [{"h2": 0.9}, {"s3": 0.07}, {"h1": -0.4}])
def test_mjcf_locked_joint_mujoco_plant_matches_pinocchio(tmp_path, locked):
    """A locked MJCF joint folded into its body's placement (MuJoCo plant) against the
    Pinocchio model reduced at the same value: the same mass matrix and bias."""
    p = tmp_path / "lock.xml"
    p.write_text(_MJCF.format(option=""))
    robot = load_robot(p, locked)
    m = loader.mujoco_model(robot)
    d = mujoco.MjData(m)
    q = np.array([0.3, -0.5, 0.05])[: robot.n_dof]
    qd = np.array([0.4, 0.2, -0.1])[: robot.n_dof]
    d.qpos[:] = q
    d.qvel[:] = qd
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    np.testing.assert_allclose(M, robot.mass_matrix(q), atol=1e-10)
    np.testing.assert_allclose(d.qfrc_bias, robot.bias(q, qd), atol=1e-10)


def test_bundled_home_postures_are_the_upstream_srdf_default():
    """The Panda's documented home (BundledRobot.home, the default joint task's centre) and the
    IK's rest posture are the "default" group state of example-robot-data's panda.srdf."""
    from tdsmc.robots import ik

    home = dict(loader.BUNDLED["panda"].home)
    assert home == ik.HOME_POSTURES["panda"]
    assert loader.BUNDLED["ur5"].home is None and loader.BUNDLED["fara_at2"].home is None
    d = loader.example_robot_data_dir()
    if d is None:
        pytest.skip("example-robot-data is not installed (the SRDF to compare with)")
    srdf = ET.parse(d / "panda_description" / "srdf" / "panda.srdf").getroot()
    (state,) = [g for g in srdf.iter("group_state") if g.get("name") == "default"]
    upstream = {j.get("name"): float(j.get("value")) for j in state.iter("joint")
                if j.get("name").startswith("panda_joint")}  # fmt: skip
    assert home == upstream
    panda = load_robot("panda")
    assert tuple(home) == panda.joint_names
    assert np.all(panda.position_lower < list(home.values()))
    assert np.all(list(home.values()) < panda.position_upper)


_CLASH = """<?xml version="1.0"?>
<robot name="so">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="5" velocity="3"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="3"/></joint>
  <link name="l2"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="gripper" type="revolute"><parent link="l2"/><child link="gripper"/>
    <origin xyz="0.15 0.02 0" rpy="0.4 -0.2 0.6"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="3"/></joint>
  <link name="gripper"><inertial><origin xyz="0.03 0 0"/><mass value="0.2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="gripper"/><child link="tip"/>
    <origin xyz="0.05 0 0.01"/></joint>
  <link name="tip"/>
</robot>
"""


@pytest.mark.parametrize("value", [0.0, 0.6])
def test_locked_joint_named_like_its_link(tmp_path, value):
    """A locked joint that shares its name with a link (the SO-100's "gripper"): the reduced
    model keeps every frame name, and each frame is where the full model puts it with the
    joint at its locked value."""
    p = tmp_path / "so.urdf"
    p.write_text(_CLASH)
    full = pin.buildModelFromUrdf(str(p))
    assert sum(f.name == "gripper" for f in full.frames) == 2
    robot = load_robot(p, {"gripper": value}, ee_frame="tip")
    assert robot.joint_names == ("j1", "j2") and robot.locked_joints == {"gripper": value}
    pm = robot.pin_model
    assert not any("#" in f.name for f in pm.frames)
    assert not any("#" in n for n in pm.names)
    assert sorted(f.name for f in pm.frames) == sorted(f.name for f in full.frames)
    q = np.array([0.3, -0.7])
    dfull = full.createData()
    qf = pin.neutral(full)
    qf[:3] = [0.3, -0.7, value]
    pin.framesForwardKinematics(full, dfull, qf)
    d = pm.createData()
    pin.framesForwardKinematics(pm, d, q)
    for i, f in enumerate(pm.frames):
        j = [k for k, g in enumerate(full.frames) if g.name == f.name and (
            g.type == f.type or {g.type, f.type} == {pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT})]  # fmt: skip
        assert j, f.name
        np.testing.assert_allclose(d.oMf[i].translation, dfull.oMf[j[0]].translation, atol=1e-14)
        np.testing.assert_allclose(d.oMf[i].rotation, dfull.oMf[j[0]].rotation, atol=1e-14)
    np.testing.assert_allclose(robot.fk(q), dfull.oMf[full.getFrameId("tip")].translation, atol=1e-14)
    np.testing.assert_allclose(robot.fk(q, "gripper"),
                               dfull.oMf[full.getFrameId("gripper", pin.FrameType.BODY)].translation,
                               atol=1e-14)  # fmt: skip
    # the unlocked model still has the joint, under its own name
    free = load_robot(p, ee_frame="tip")
    assert free.joint_names == ("j1", "j2", "gripper")


def test_bundled_robot_names_and_frames():
    ur5 = load_robot("ur5")
    assert ur5.name == "ur5" and ur5.source == "ur5" and ur5.ee_frame == "tool0"
    mine = load_robot("ur5", name="mine", ee_frame="wrist_3_link")
    assert mine.name == "mine" and mine.source == "ur5" and mine.ee_frame == "wrist_3_link"
    panda = load_robot("panda", name="p")
    assert panda.name == "p" and panda.ee_frame == "panda_hand_tcp"
    assert set(panda.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert load_robot("panda", default_locks=False).n_dof == 9


def test_mjcf_locked_joint_in_an_unnamed_body_is_refused_for_the_mujoco_plant(tmp_path):
    p = tmp_path / "unnamed.xml"
    p.write_text(_MJCF.format(option="").replace('<body name="b2" ', "<body "))
    robot = load_robot(p, {"h2": 0.2})
    assert robot.joint_names == ("h1", "s3")
    with pytest.raises(RobotError, match="locked joint 'h2' shares its body with other joints"):
        loader.mujoco_model(robot)
    # a joint alone in a named body: fine
    assert loader.mujoco_model(load_robot(p, {"s3": 0.05})).nv == 2


def test_mujoco_model_refuses_a_bad_integrator_and_a_different_joint_order(tmp_path, arm):
    with pytest.raises(ValueError, match=r"integrator = 'rk4': expected one of \['Euler', 'RK4'"):
        loader.mujoco_model(arm, integrator="rk4")
    # a side branch listed before the chain: MuJoCo's importer orders the joints as written,
    # Pinocchio depth-first; the same number of joints, in another order
    text = """<robot name="br"><link name="base"/>
      <joint name="a" type="revolute"><parent link="base"/><child link="la"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="side" type="revolute"><parent link="la"/><child link="ls"/><axis xyz="1 0 0"/>
        <origin xyz="0 0.1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="b" type="revolute"><parent link="la"/><child link="lb"/><axis xyz="0 1 0"/>
        <origin xyz="0 0 0.2"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="c" type="revolute"><parent link="lb"/><child link="lc"/><axis xyz="0 1 0"/>
        <origin xyz="0.2 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      """ + "".join(f'<link name="{n}"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>'
                    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
                    "</inertial></link>" for n in ("la", "ls", "lb", "lc")) + "</robot>"  # fmt: skip
    p = tmp_path / "br.urdf"
    p.write_text(text)
    robot = load_robot(p, ee_frame="lc")
    assert robot.joint_names[:2] == ("a", "b")
    with pytest.raises(RobotError, match=r"MuJoCo's joints differ .*at position 1: 'side' against 'b'"):
        loader.mujoco_model(robot)
    assert loader.mujoco_model(load_robot(p, ["side"], ee_frame="lc")).nv == 3


def test_mujoco_urdf_drops_an_impossible_inertial_only_where_nothing_moves(tmp_path, arm_path):
    """A link fixed to the base (TIAGo's antennas) may carry an impossible inertial: it enters
    no dynamics, tdsmc loads the arm, and the URDF given to MuJoCo leaves that inertial out."""
    bad = ('<link name="antenna"><inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" '
           'ixz="0" iyy="0.001" iyz="0" izz="0.01"/></inertial></link>'
           '<joint name="ant_joint" type="fixed"><parent link="base"/><child link="antenna"/>'
           '<origin xyz="0 0.1 0"/></joint>')  # fmt: skip
    p = tmp_path / "ant.urdf"
    p.write_text(_ARM.format(e1="20", v1="3").replace('<link name="base"/>', '<link name="base"/>' + bad))
    robot = load_robot(p)
    root = ET.fromstring(loader.mujoco_urdf(robot))
    links = {ln.get("name"): ln for ln in root.findall("link")}
    assert links["antenna"].find("inertial") is None
    for name in ("l1", "l2", "l3"):
        assert links[name].find("inertial") is not None
    assert root[0].tag == "mujoco" and root[0][0].get("balanceinertia") == "false"
    m = loader.mujoco_model(robot)
    assert m.nv == 3
    # the same impossible inertial on a moving link is refused at load
    p.write_text(_ARM.format(e1="20", v1="3").replace(
        '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>',
        '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.004"/>'))  # fmt: skip
    with pytest.raises(RobotError, match="link 'l3' <inertial>.*triangle inequality"):
        load_robot(p)


def test_fara_dynamics_and_kinematics_are_its_closed_form_bit_for_bit():
    """The FARA AT2 keeps its closed form (loader docstring): every method returns the closed
    form's numbers exactly, not Pinocchio's (which agree to ~1e-12 only); a named frame goes
    through Pinocchio."""
    fara = load_robot("fara_at2")
    cf = fara.closed_form
    q, qd, qdd, tau = (np.array(v) for v in ([0.3, -0.5, 0.8], [0.4, 0.2, -0.6],
                                              [1.0, -2.0, 0.5], [5.0, -10.0, 3.0]))  # fmt: skip
    np.testing.assert_array_equal(fara.mass_matrix(q), cf.mass_matrix(q))
    np.testing.assert_array_equal(fara.bias(q, qd), cf.bias(q, qd))
    np.testing.assert_array_equal(fara.gravity(q), cf.gravity(q))
    np.testing.assert_array_equal(fara.coriolis_matrix(q, qd), cf.coriolis_matrix(q, qd))
    np.testing.assert_array_equal(fara.inverse_dynamics(q, qd, qdd),
                                  cf.mass_matrix(q) @ qdd + cf.bias(q, qd))  # fmt: skip
    np.testing.assert_array_equal(fara.forward_dynamics(q, qd, tau), cf.forward_dynamics(q, qd, tau))
    np.testing.assert_array_equal(fara.fk(q), cf.fk(q))
    np.testing.assert_array_equal(fara.jacobian(q), cf.jacobian(q))
    # and Pinocchio's model of the same arm agrees (to rounding)
    pm, d = fara.pin_model, fara.pin_model.createData()
    np.testing.assert_allclose(pin.rnea(pm, d, q, qd, qdd), fara.inverse_dynamics(q, qd, qdd),
                               rtol=1e-9, atol=1e-9)  # fmt: skip
    pin.framesForwardKinematics(pm, d, q)
    np.testing.assert_allclose(fara.fk(q, "tool"), d.oMf[pm.getFrameId("tool")].translation,
                               atol=1e-12)  # fmt: skip
    with pytest.raises(ValueError, match=r"qd: shape \(2,\)"):
        fara.bias(q, qd[:2])


def test_a_joint_moving_nothing_is_refused_a_tiny_inertia_is_not(tmp_path):
    """The mass-matrix rank check: a joint whose axis passes through a point mass moves
    nothing (rank 1 of 2); a tiny inertia about that axis is enough."""
    body = _ARM.format(e1="20", v1="3").replace(
        '<mass value="0.7"/>\n    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>',
        '<mass value="0.7"/>\n    <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>')  # fmt: skip
    body = body.replace('<origin xyz="0.05 0 0"/><mass value="0.7"/>', '<origin xyz="0 0 0"/><mass value="0.7"/>')
    body = body.replace('type="prismatic"', 'type="revolute"').replace(
        'lower="-0.1" upper="0.2" effort="0"', 'lower="-1" upper="1" effort="1"')  # fmt: skip
    p = tmp_path / "rank.urdf"
    p.write_text(body.replace("{i}", "0"))
    with pytest.raises(RobotError, match=r"mass matrix rank 2 at q = .* expected 3"):
        load_robot(p)
    p.write_text(body.replace("{i}", "1e-6"))
    assert load_robot(p).n_dof == 3
