"""``tdsmc.load_robot``: bundled robots, user URDF / MJCF files, locked joints, MuJoCo models.

* The bundled mesh-free URDFs have the dynamics of the example-robot-data files they come from
  (1e-12 relative, 1000 states; skipped if example-robot-data is not installed).
* MuJoCo, reading the same URDF through :func:`tdsmc.robots.loader.mujoco_model`, agrees with
  Pinocchio and with the compiled ``rbd`` functions in M, bias and forward dynamics to 1e-8.
* Kinematics: the Jacobian against finite differences of ``fk``; the FARA AT2's closed form
  against its exported URDF.
* Every bad input named in the issue gets one clear error.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import tdsmc
from tdsmc.robots import export, loader, rbd
from tdsmc.robots.base import Arm
from tdsmc.robots.loader import BUNDLED, RobotError, load_robot, mujoco_model, sample_states

ERD = loader.example_robot_data_dir()
needs_erd = pytest.mark.skipif(
    ERD is None, reason="example-robot-data is not installed (pip install 'tdsmc[test]')"
)


def rel(x, y):
    return float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))


def states(robot, n, seed):
    """``(q, qd, tau)`` inside the limits (seeded)."""
    for q, qd, _, tau in sample_states(robot, n, seed):
        yield q, qd, tau


# ----------------------------------------------------------------------------- the bundled robots


def test_bundled_names_and_limits():
    assert set(BUNDLED) == {"fara_at2", "panda", "ur5"}
    panda = tdsmc.load_robot("panda")
    assert panda.n_dof == 7 and panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    np.testing.assert_array_equal(panda.effort_limit, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(panda.velocity_limit, [2.175] * 4 + [2.61] * 3)
    assert panda.position_lower[3] == -3.0718 and panda.position_upper[3] == -0.0698
    assert panda.ee_frame == "panda_hand_tcp"
    ur5 = load_robot("ur5")
    assert ur5.n_dof == 6 and ur5.joint_names[0] == "shoulder_pan_joint"
    np.testing.assert_array_equal(ur5.effort_limit, [150, 150, 150, 28, 28, 28])
    assert ur5.ee_frame == "tool0"
    fara = load_robot("fara_at2")
    assert fara.n_dof == 3 and fara.closed_form is not None and fara.format == "closed_form"
    np.testing.assert_array_equal(fara.effort_limit, [35, 55, 30])
    for robot in (panda, ur5, fara):
        assert isinstance(robot, Arm)
        np.testing.assert_array_equal(robot.gravity_vector, [0, 0, -9.81])
        with pytest.raises(ValueError):
            robot.effort_limit[0] = 1.0  # read-only


@needs_erd
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_bundled_urdf_equals_upstream(name):
    entry = BUNDLED[name]
    ours = load_robot(name)
    upstream = load_robot(ERD / entry.upstream, locked_joints=entry.locked_joints)
    assert upstream.joint_names == ours.joint_names
    pa, pb = ours.pin_model, upstream.pin_model
    da, db = pa.createData(), pb.createData()
    worst = 0.0
    for q, qd, tau in states(ours, 1000, seed=21):
        for f in (
            lambda m, d: pin.crba(m, d, q),
            lambda m, d: pin.rnea(m, d, q, qd, tau / 10.0),
            lambda m, d: pin.aba(m, d, q, qd, tau),
            lambda m, d: pin.computeGeneralizedGravity(m, d, q),
        ):
            worst = max(worst, rel(f(pa, da).copy(), f(pb, db).copy()))
    assert worst < 1e-12
    # limits and the end-effector frame are the upstream ones
    for attr in ("position_lower", "position_upper", "velocity_limit", "effort_limit"):
        np.testing.assert_array_equal(getattr(ours, attr), getattr(upstream, attr))
    q = next(states(ours, 1, seed=2))[0]
    np.testing.assert_array_equal(ours.fk(q), upstream.fk(q, frame=entry.ee_frame))


def test_bundled_urdfs_are_mesh_free_and_attributed():
    for name, entry in BUNDLED.items():
        if entry.file is None:
            continue
        text = (loader.DATA_DIR / entry.file).read_text()
        assert "<mesh" not in text and "<visual" not in text and "<collision" not in text
        assert "example-robot-data" in text and entry.licence in text
    attribution = (loader.DATA_DIR / "ATTRIBUTION.md").read_text()
    assert "Apache License 2.0" in attribution and "BSD" in attribution
    assert "Apache License" in (loader.DATA_DIR / "LICENSE-panda.txt").read_text()
    assert "BSD 2-Clause" in (loader.DATA_DIR / "LICENSE-example-robot-data.txt").read_text()


# ------------------------------------------------------------------------------------ MuJoCo


def mujoco_dynamics(m, d, q, qd, tau):
    d.qpos[:] = q
    d.qvel[:] = qd
    d.qfrc_applied[:] = tau
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)  # recent MuJoCo: (model, data, dst)
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)  # older: (model, dst, qM)
    assert not np.any(d.qfrc_passive) and not np.any(d.qfrc_constraint)
    return M, d.qfrc_bias.copy(), d.qacc.copy()


@pytest.mark.parametrize("name", ["panda", "ur5", "fara_at2"])
def test_mujoco_matches_pinocchio_and_rbd(name):
    robot = load_robot(name)
    m = mujoco_model(robot)
    d = mujoco.MjData(m)
    model = robot.rbd
    rb, work, n = model.arrays(), rbd.make_work(model), model.n_dof
    Mr, hr, ar = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    worst = np.zeros(6)
    for q, qd, tau in states(robot, 1000, seed=31):
        Mm, hm, am = mujoco_dynamics(m, d, q, qd, tau)
        rbd.crba_into(rb, q, Mr, work)
        rbd.bias_into(rb, q, qd, hr, work)
        rbd.aba_into(rb, q, qd, tau, ar, work)
        worst = np.maximum(
            worst,
            [
                rel(Mm, robot.mass_matrix(q)),
                rel(hm, robot.bias(q, qd)),
                rel(am, robot.forward_dynamics(q, qd, tau)),
                rel(Mr, Mm),
                rel(hr, hm),
                rel(ar, am),
            ],
        )
    assert np.max(worst) < 1e-8, worst


def test_mujoco_model_options():
    robot = load_robot("panda")
    m = mujoco_model(robot, timestep=0.00025, integrator="Euler")
    assert m.opt.timestep == 0.00025 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert not np.any(m.dof_damping) and not np.any(m.jnt_limited) and not np.any(m.dof_armature)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    text = loader.mujoco_urdf(robot)
    assert 'balanceinertia="false"' in text and "<dynamics" not in text
    with pytest.raises(ValueError, match="integrator = 'rk4'"):
        mujoco_model(robot, integrator="rk4")
    with pytest.raises(ValueError, match="timestep = 0.0"):
        mujoco_model(robot, timestep=0.0)


# ---------------------------------------------------------------------------------- kinematics


@pytest.mark.parametrize("name", ["panda", "ur5", "fara_at2"])
def test_jacobian_against_finite_differences(name):
    robot = load_robot(name)
    eps = 1e-6
    for q, _, _ in states(robot, 5, seed=41):
        J = robot.jacobian(q)
        assert J.shape == (6, robot.n_dof)
        Jfd = np.column_stack(
            [
                (robot.fk(q + eps * e) - robot.fk(q - eps * e)) / (2 * eps)
                for e in np.eye(robot.n_dof)
            ]
        )
        np.testing.assert_allclose(J[:3], Jfd, atol=1e-8)


def test_fara_closed_form_equals_its_urdf_kinematics():
    robot = load_robot("fara_at2")
    for q, _, _ in states(robot, 20, seed=43):
        np.testing.assert_allclose(robot.fk(q), robot.fk(q, frame="tool"), atol=1e-14)
        np.testing.assert_allclose(robot.jacobian(q), robot.jacobian(q, frame="tool"), atol=1e-14)


def test_fk_named_frame_and_bad_frame():
    robot = load_robot("panda")
    q = np.zeros(7)
    q[3] = -1.5
    R, p = robot.fk_pose(q, frame="panda_link8")
    np.testing.assert_allclose(p, robot.fk(q, frame="panda_link8"))
    assert np.allclose(R @ R.T, np.eye(3))
    with pytest.raises(ValueError, match=r"frame = 'panda_hand_tc'.*did you mean 'panda_hand_tcp'"):
        robot.fk(q, frame="panda_hand_tc")
    with pytest.raises(ValueError, match=r"q: shape \(6,\), expected \(7,\)"):
        robot.mass_matrix(np.zeros(6))
    with pytest.raises(ValueError, match="expected finite"):
        robot.gravity(np.full(7, np.nan))


# ---------------------------------------------------------------------------- locked joints


def test_locked_joints_give_the_submatrices():
    """Locking joints keeps the dynamics of the others: M, G are sub-blocks of the full model's
    at the locked values (and MuJoCo's model of the locked robot agrees)."""
    full = load_robot("ur5")
    locks = {"elbow_joint": 0.7, "wrist_3_joint": -1.2}
    red = load_robot("ur5", locked_joints=locks)
    free = [i for i, nm in enumerate(full.joint_names) if nm not in locks]
    assert red.n_dof == 4 and red.joint_names == tuple(full.joint_names[i] for i in free)
    assert red.locked_joints == locks
    m = mujoco_model(red)
    d = mujoco.MjData(m)
    for q, qd, tau in states(red, 50, seed=51):
        qf = np.zeros(6)
        qf[free] = q
        qf[2], qf[5] = 0.7, -1.2
        np.testing.assert_allclose(
            red.mass_matrix(q), full.mass_matrix(qf)[np.ix_(free, free)], rtol=1e-12, atol=1e-14
        )
        np.testing.assert_allclose(red.gravity(q), full.gravity(qf)[free], rtol=1e-12, atol=1e-12)
        Mm, hm, am = mujoco_dynamics(m, d, q, qd, tau)
        assert rel(Mm, red.mass_matrix(q)) < 1e-8
        assert rel(am, red.forward_dynamics(q, qd, tau)) < 1e-8


def test_locked_joint_names_by_list_default_value_clipped():
    robot = load_robot("panda", locked_joints=["panda_joint4"])
    # joint 4's range is [-3.0718, -0.0698]: 0 is clipped to the upper limit
    assert robot.locked_joints["panda_joint4"] == -0.0698
    assert robot.n_dof == 6


def test_a_bundled_robots_default_locks_stay_with_the_users_own():
    """Giving locked joints for the Panda adds to its finger locks (they stay locked, closed);
    a value given for a finger replaces its default; ``default_locks=False`` frees them."""
    fingers = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    robot = load_robot("panda", locked_joints=["panda_joint7"])
    assert robot.locked_joints == {**fingers, "panda_joint7": 0.0}
    assert robot.n_dof == 6 and "panda_finger_joint1" not in robot.joint_names
    opened = load_robot("panda", locked_joints={"panda_finger_joint1": 0.03})
    assert opened.locked_joints == {"panda_finger_joint2": 0.0, "panda_finger_joint1": 0.03}
    assert opened.n_dof == 7
    free = load_robot("panda", locked_joints=["panda_joint7"], default_locks=False)
    assert free.locked_joints == {"panda_joint7": 0.0} and free.n_dof == 8
    assert load_robot("panda", default_locks=False).n_dof == 9


def test_bad_locked_joints():
    with pytest.raises(RobotError) as e:
        load_robot("ur5", locked_joints=["elbow", "wrist_9_joint"])
    msg = str(e.value)
    assert "'elbow' is not a moving joint" in msg and "'wrist_9_joint'" in msg
    assert "shoulder_pan_joint" in msg and "did you mean 'elbow_joint'" in msg
    with pytest.raises(RobotError, match="expected a number"):
        load_robot("ur5", locked_joints={"elbow_joint": "x"})
    with pytest.raises(RobotError, match="all 6 joints locked"):
        load_robot("ur5", locked_joints=list(load_robot("ur5").joint_names))
    with pytest.raises(RobotError, match="FARA AT2's closed form"):
        load_robot("fara_at2", locked_joints=["joint1"])


# ---------------------------------------------------------------------------------- MJCF files


def test_mjcf_file_matches_closed_form(tmp_path):
    path = export.write_mjcf(tmp_path / "fara.xml")
    robot = load_robot(path)
    cf = load_robot("fara_at2").closed_form
    assert robot.format == "mjcf" and robot.joint_names == ("joint1", "joint2", "joint3")
    assert robot.ee_frame == "tool"
    # the exported file carries the paper's torque limits (actuatorfrcrange)
    np.testing.assert_array_equal(robot.effort_limit, [35.0, 55.0, 30.0])
    worst = 0.0
    for q, qd, tau in states(robot, 200, seed=61):
        tau = np.clip(tau, -30, 30)
        worst = max(
            worst,
            rel(robot.mass_matrix(q), cf.mass_matrix(q)),
            rel(robot.bias(q, qd), cf.bias(q, qd)),
            rel(robot.forward_dynamics(q, qd, tau), cf.forward_dynamics(q, qd, tau)),
        )
        np.testing.assert_allclose(robot.fk(q), cf.fk(q), atol=1e-14)
    assert worst < 1e-10
    m = mujoco_model(robot)
    assert m.nv == 3


# ---------------------------------------------------------------------------------- bad input

GOOD_LINK = (
    '<link name="{n}"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
)
LIMIT = '<limit lower="-3" upper="3" effort="10" velocity="2"/>'


def joint(name, parent, child, kind="revolute", axis="0 0 1"):
    lim = LIMIT if kind in ("revolute", "prismatic") else ""
    ax = f'<axis xyz="{axis}"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.2"/>{ax}{lim}</joint>'
    )


def write(tmp_path, body, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?><robot name="arm">{body}</robot>')
    return path


def two_link(tmp_path):
    body = (
        '<link name="base"/>'
        + GOOD_LINK.format(n="l1")
        + GOOD_LINK.format(n="l2")
        + joint("j1", "base", "l1")
        + joint("j2", "l1", "l2", axis="0 1 0")
    )
    return write(tmp_path, body)


def test_small_urdf_loads(tmp_path):
    robot = load_robot(two_link(tmp_path))
    assert robot.name == "arm" and robot.n_dof == 2 and robot.joint_names == ("j1", "j2")
    assert robot.ee_frame == "l2"
    m = mujoco_model(robot)
    d = mujoco.MjData(m)
    q, qd, tau = np.array([0.3, -0.4]), np.array([0.5, 1.0]), np.array([1.0, -2.0])
    assert rel(mujoco_dynamics(m, d, q, qd, tau)[2], robot.forward_dynamics(q, qd, tau)) < 1e-8


def test_unknown_name():
    with pytest.raises(RobotError, match=r"robot = 'pandaa': unknown robot.*did you mean 'panda'"):
        load_robot("pandaa")
    with pytest.raises(RobotError, match="robot = 42"):
        load_robot(42)


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(RobotError, match="no such file"):
        load_robot(tmp_path / "nope.urdf")
    (tmp_path / "arm.sdf").write_text("<sdf/>")
    with pytest.raises(RobotError, match=r"unknown extension '.sdf', expected one of"):
        load_robot(tmp_path / "arm.sdf")
    (tmp_path / "bad.urdf").write_text("<robot><link name='a'>")
    with pytest.raises(RobotError, match="not well-formed XML"):
        load_robot(tmp_path / "bad.urdf")


def test_missing_inertia_on_moving_link(tmp_path):
    body = (
        '<link name="base"/>'
        + GOOD_LINK.format(n="l1")
        + '<link name="l2"/>'
        + joint("j1", "base", "l1")
        + joint("j2", "l1", "l2")
    )
    with pytest.raises(RobotError, match=r"link 'l2' \(moved by joint 'j2'\) has no <inertial>"):
        load_robot(write(tmp_path, body))


def test_kinematic_loop(tmp_path):
    body = (
        '<link name="base"/>'
        + GOOD_LINK.format(n="l1")
        + GOOD_LINK.format(n="l2")
        + joint("j1", "base", "l1")
        + joint("j2", "l1", "l2")
        + joint("j3", "base", "l2")
    )
    with pytest.raises(RobotError, match="kinematic loop"):
        load_robot(write(tmp_path, body))


def test_floating_base_and_unsupported_joints(tmp_path):
    body = (
        '<link name="world"/>'
        + GOOD_LINK.format(n="l1")
        + GOOD_LINK.format(n="l2")
        + joint("free", "world", "l1", kind="floating")
        + joint("j2", "l1", "l2", kind="spherical")
    )
    with pytest.raises(RobotError) as e:
        load_robot(write(tmp_path, body))
    assert "joint 'free' type = 'floating'" in str(e.value)
    assert "joint 'j2' type = 'spherical'" in str(e.value)
    mj = tmp_path / "free.xml"
    mj.write_text(
        '<mujoco><worldbody><body name="b"><freejoint name="root"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(RobotError, match=r"\['root'\] are free or ball joints"):
        load_robot(mj)


def test_zero_rank_mass_matrix(tmp_path):
    """A joint whose axis passes through a point mass with no inertia moves nothing."""
    body = (
        '<link name="base"/>'
        '<link name="l1"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
        + joint("j1", "base", "l1")
    )
    with pytest.raises(RobotError, match=r"mass matrix rank 0 .* expected 1"):
        load_robot(write(tmp_path, body))


def test_bad_ee_frame():
    with pytest.raises(RobotError, match=r"ee_frame = 'tool1'.*did you mean 'tool0'"):
        load_robot("ur5", ee_frame="tool1")


def test_docs_python_examples_run():
    """docs/robots.md's Python examples run as written."""
    import re
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "robots.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), flags=re.S)
    assert blocks
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/robots.md block {i}", "exec"), {})


def test_payload_adds_its_gravity_and_inertia():
    """A point mass m at the tool point adds J_v^T m g to G and m J_v^T J_v to M."""
    robot = load_robot("panda")
    m_pay = 1.5
    heavy = robot.with_payload(m_pay)
    rb, work = heavy.arrays(), rbd.make_work(heavy)
    g_vec = -robot.gravity_vector
    for q, _, _ in states(robot, 20, seed=71):
        Jv = robot.jacobian(q)[:3]
        G, M = np.zeros(7), np.zeros((7, 7))
        rbd.gravity_into(rb, q, G, work)
        rbd.crba_into(rb, q, M, work)
        np.testing.assert_allclose(
            G, robot.gravity(q) + m_pay * Jv.T @ g_vec, rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            M, robot.mass_matrix(q) + m_pay * Jv.T @ Jv, rtol=1e-12, atol=1e-12
        )
    # a bad payload gets one error listing every problem
    with pytest.raises(ValueError) as e:
        robot.with_payload(-1.0, com=(0, 0), inertia=-np.eye(3))
    msg = str(e.value)
    assert "payload mass = -1.0" in msg and "payload com" in msg and "positive semi-definite" in msg


def test_payload_with_inertia_matches_a_fixed_link(tmp_path):
    base = two_link(tmp_path)
    robot = load_robot(base)
    text = base.read_text().replace(
        "</robot>",
        '<link name="pay"><inertial><origin xyz="0.05 -0.02 0.1" rpy="0 0 0"/><mass value="0.7"/>'
        '<inertia ixx="0.003" ixy="0.0005" ixz="0" iyy="0.002" iyz="0.0001" izz="0.004"/>'
        "</inertial></link>" + joint("fix", "l2", "pay", kind="fixed") + "</robot>",
    )
    with_link = write(tmp_path, text.split('<robot name="arm">')[1].split("</robot>")[0], "b.urdf")
    ref = load_robot(with_link, ee_frame="l2")
    Ic = [[0.003, 0.0005, 0.0], [0.0005, 0.002, 0.0001], [0.0, 0.0001, 0.004]]
    # the fixed joint's origin is (0, 0, 0.2) in l2: the payload com is at (0.05, -0.02, 0.3)
    heavy = robot.with_payload(0.7, com=(0.05, -0.02, 0.3), inertia=Ic)
    rb, work = heavy.arrays(), rbd.make_work(heavy)
    for q, qd, tau in states(robot, 20, seed=73):
        a = np.zeros(2)
        rbd.aba_into(rb, q, qd, tau, a, work)
        np.testing.assert_allclose(a, ref.forward_dynamics(q, qd, tau), rtol=1e-12, atol=1e-12)
