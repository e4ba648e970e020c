"""The exported URDF / MJCF carry the real robot: limits, friction, link 1's inertia.

Loaded by Pinocchio (``buildModelFromXML``) and MuJoCo (``MjModel.from_xml_string``), the files
must give back the paper scenario's torque limits (35, 55, 30 N·m), its friction
(2 qd + 0.01 sign qd), the task's joint range, and dynamics equal to the closed form of
``tdsmc.robots.fara_at2`` (M, C qd + G, forward dynamics with friction) to 1e-10 relative at
seeded random states. The MuJoCo plant must keep building the rigid model (friction and
saturation are applied outside the engine): its paper-scenario RMSEs are pinned.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from tdsmc.cli import app
from tdsmc.plant import friction
from tdsmc.robots import export
from tdsmc.robots.export import JointProperties
from tdsmc.robots.fara_at2 import FaraAT2, FaraAT2Params
from tdsmc.scenario import Scenario

TOL = 1e-10
TAU_MAX = np.array([35.0, 55.0, 30.0])  # the paper, section 4 (N·m)
VISCOUS, COULOMB = np.full(3, 2.0), np.full(3, 0.01)  # the paper, section 4
ZERO3 = np.zeros(3)


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1.0)


@pytest.fixture(scope="module")
def pin():
    return pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def joints():
    return JointProperties.paper()


def random_states(n, seed, jp):
    """States inside the joint range (so MuJoCo's limit constraints stay inactive), speeds that
    are not near 0 (so MuJoCo's friction loss is at its Coulomb level), |tau| < tau_max."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(jp.q_min), np.array(jp.q_max)
    for _ in range(n):
        q = lo + (hi - lo) * rng.uniform(0.01, 0.99, 3)
        qd = rng.choice([-1.0, 1.0], 3) * rng.uniform(0.05, 3.0, 3)
        tau = rng.uniform(-0.95, 0.95, 3) * TAU_MAX
        yield q, qd, tau


# ------------------------------------------------------------------------------ the range


def test_joint_range_is_the_tasks_range(joints):
    """Path extrema over the run plus q(0), checked independently of the exporter's search."""
    sc = Scenario()
    # joint 1 = atan2(Y, X) with X = 0.43 + 0.02 s, Y = 0.1 s, s = sin t in [-1, 1]: exact
    assert joints.q_min[0] == pytest.approx(math.atan2(-0.1, 0.41), abs=1e-12)
    assert joints.q_max[0] == pytest.approx(math.atan2(0.1, 0.45), abs=1e-12)
    # joints 2, 3: a 0.1 ms grid over the path's period 4 pi s (inside the 20 s run)
    robot = FaraAT2()
    from tdsmc.reference import cartesian_path

    t = np.arange(0.0, 4 * math.pi, 1e-4)
    q = np.array([robot.ik(x) for x in cartesian_path(t, sc.reference)[0]])
    q0 = q[0] + np.array(sc.initial.q_offset_rad)
    for j in (1, 2):
        lo, hi = min(q[:, j].min(), q0[j]), max(q[:, j].max(), q0[j])
        assert joints.q_min[j] <= lo + 1e-15 and joints.q_min[j] == pytest.approx(lo, abs=1e-8)
        assert joints.q_max[j] >= hi - 1e-15 and joints.q_max[j] == pytest.approx(hi, abs=1e-8)
    # q3's upper end is the initial state (outside the path): q_d3(0) + 0.10
    assert joints.q_max[2] == pytest.approx(-0.033817 + 0.10, abs=1e-6)
    # the values docs/model.md prints
    np.testing.assert_allclose(joints.q_min, [-0.239, -0.0242, -0.7129], atol=5e-4)
    assert joints.tau_max == (35.0, 55.0, 30.0)
    assert joints.viscous == (2.0, 2.0, 2.0) and joints.coulomb == (0.01, 0.01, 0.01)
    assert joints.qd_max == (sc.divergence.max_abs_qd_rad_s,) * 3
    assert joints.armature == (0.0, 0.0, 0.0)


def test_joint_properties_follow_the_scenario():
    sc = Scenario().replace("limits.tau_max", [10.0, 20.0, 5.0])
    sc = sc.replace("friction.viscous", [0.5, 1.0, 1.5]).replace("friction.coulomb", [0, 0.2, 0])
    jp = JointProperties.from_scenario(sc)
    assert jp.tau_max == (10.0, 20.0, 5.0)
    assert jp.viscous == (0.5, 1.0, 1.5) and jp.coulomb == (0.0, 0.2, 0.0)
    m = mujoco.MjModel.from_xml_string(export.to_mjcf(joints=jp))
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], [10.0, 20.0, 5.0])
    np.testing.assert_array_equal(m.dof_frictionloss, [0.0, 0.2, 0.0])


def test_joint_properties_validation():
    good = dataclasses.asdict(JointProperties.paper())
    with pytest.raises(ValueError, match=r"tau_max = \[-1.0, 55.0, 30.0\].*> 0"):
        JointProperties(**(good | {"tau_max": (-1.0, 55.0, 30.0)}))
    with pytest.raises(ValueError, match="coulomb.*expected 3 numbers, got 2"):
        JointProperties(**(good | {"coulomb": (0.1, 0.1)}))
    with pytest.raises(ValueError, match="viscous.*>= 0"):
        JointProperties(**(good | {"viscous": (1.0, math.nan, 1.0)}))
    with pytest.raises(ValueError, match=r"q_min < q_max.*joint\(s\) \[2\]"):
        JointProperties(**(good | {"q_min": (-1.0, 1.0, -1.0), "q_max": (1.0, 0.5, 1.0)}))
    with pytest.raises(TypeError, match="joints: expected JointProperties"):
        export.to_urdf(joints={"tau_max": 1})


# ------------------------------------------------------------------------------ Pinocchio


def pin_model(pin, text, g):
    model = pin.buildModelFromXML(text)
    model.gravity.linear = np.array([0.0, 0.0, -g])  # URDF carries no gravity
    return model, model.createData()


def test_urdf_limits_and_friction_in_pinocchio(pin, joints):
    model, _ = pin_model(pin, export.to_urdf(), 9.81)
    np.testing.assert_array_equal(model.effortLimit, TAU_MAX)
    np.testing.assert_array_equal(model.lowerPositionLimit, joints.q_min)
    np.testing.assert_array_equal(model.upperPositionLimit, joints.q_max)
    np.testing.assert_array_equal(model.velocityLimit, joints.qd_max)
    np.testing.assert_array_equal(model.damping, VISCOUS)
    np.testing.assert_array_equal(model.friction, COULOMB)
    # link 1: its yaw inertia is the model's I1 (about its axis, centre of mass on the axis)
    link1 = model.inertias[1]
    assert link1.inertia[2, 2] == FaraAT2Params().I1
    np.testing.assert_array_equal(link1.lever, ZERO3)


def test_urdf_dynamics_in_pinocchio(pin, joints):
    """M (CRBA), C qd + G (RNEA), and ABA with the friction read back from the file."""
    robot = FaraAT2()
    model, data = pin_model(pin, export.to_urdf(), robot.params.g)
    worst = dict(M=0.0, bias=0.0, qdd=0.0)
    for q, qd, tau in random_states(300, 41, joints):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        worst["M"] = max(worst["M"], rel(M, robot.mass_matrix(q)))
        worst["bias"] = max(
            worst["bias"], rel(pin.rnea(model, data, q, qd, ZERO3), robot.bias(q, qd))
        )
        tau_F = model.damping * qd + model.friction * np.sign(qd)  # from the file
        qdd = pin.aba(model, data, q, qd, tau - tau_F)
        ref = robot.forward_dynamics(q, qd, tau - friction(qd, VISCOUS, COULOMB))
        worst["qdd"] = max(worst["qdd"], rel(qdd, ref))
    assert max(worst.values()) <= TOL, worst


# ------------------------------------------------------------------------------ MuJoCo


def test_mjcf_limits_and_friction_in_mujoco(joints):
    m = mujoco.MjModel.from_xml_string(export.to_mjcf())
    assert (m.nq, m.nv, m.nu) == (3, 3, 3)
    assert np.all(m.jnt_limited == 1)
    np.testing.assert_array_equal(m.jnt_range, np.column_stack([joints.q_min, joints.q_max]))
    np.testing.assert_array_equal(m.dof_damping, VISCOUS)
    np.testing.assert_array_equal(m.dof_frictionloss, COULOMB)
    np.testing.assert_array_equal(m.dof_armature, ZERO3)
    assert np.all(m.jnt_actfrclimited == 1)
    np.testing.assert_array_equal(m.jnt_actfrcrange, np.column_stack([-TAU_MAX, TAU_MAX]))
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], [0, 1, 2])  # motor k drives joint k
    np.testing.assert_array_equal(m.actuator_gear[:, 0], [1.0, 1.0, 1.0])
    assert np.all(m.actuator_ctrllimited == 1) and np.all(m.actuator_forcelimited == 1)
    np.testing.assert_array_equal(m.actuator_ctrlrange, np.column_stack([-TAU_MAX, TAU_MAX]))
    np.testing.assert_array_equal(m.actuator_forcerange, np.column_stack([-TAU_MAX, TAU_MAX]))
    p = FaraAT2Params()
    assert m.body_inertia[1][2] == p.I1 and np.all(m.body_ipos[1] == 0)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_mjcf_dynamics_in_mujoco(joints):
    """M, C qd + G, and qacc with the torque through the motors and the engine's own damping
    (the friction-loss constraint disabled here; see the next test)."""
    robot = FaraAT2()
    m = mujoco.MjModel.from_xml_string(export.to_mjcf())
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    d = mujoco.MjData(m)
    M = np.zeros((3, 3))
    worst = dict(M=0.0, bias=0.0, qdd=0.0)
    for q, qd, tau in random_states(300, 42, joints):
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, qd, tau
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        worst["M"] = max(worst["M"], rel(M, robot.mass_matrix(q)))
        worst["bias"] = max(worst["bias"], rel(d.qfrc_bias, robot.bias(q, qd)))
        ref = robot.forward_dynamics(q, qd, tau - friction(qd, VISCOUS, ZERO3))
        worst["qdd"] = max(worst["qdd"], rel(d.qacc, ref))
    assert not np.any(d.qfrc_constraint) and max(worst.values()) <= TOL, worst


def test_mjcf_friction_loss_is_the_coulomb_level(joints):
    """MuJoCo's friction loss is a constraint force bounded by ``coulomb``. When the torque
    balances the rest of the dynamics (tau = C qd + G + viscous qd, so that only friction loss
    decelerates the joint) it is exactly ``-coulomb sign(qd)`` and qacc is the closed form's with
    the paper's full friction. (When other torques accelerate a joint against its motion faster
    than the constraint's reference deceleration, MuJoCo's force can oppose the acceleration
    rather than the velocity: it is not ``sign(qd)`` in general; docs/model.md says so.)"""
    robot = FaraAT2()
    m = mujoco.MjModel.from_xml_string(export.to_mjcf())
    d = mujoco.MjData(m)
    worst = dict(friction=0.0, qdd=0.0)
    bound = 0.0
    for q, qd, tau in random_states(300, 44, joints):
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, qd, tau
        mujoco.mj_forward(m, d)
        bound = max(bound, np.abs(d.qfrc_constraint).max())
        tau = robot.bias(q, qd) + VISCOUS * qd
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        tau_F = friction(qd, VISCOUS, COULOMB)
        worst["friction"] = max(
            worst["friction"], rel(-(d.qfrc_passive + d.qfrc_constraint), tau_F)
        )
        worst["qdd"] = max(worst["qdd"], rel(d.qacc, robot.forward_dynamics(q, qd, tau - tau_F)))
    assert bound <= COULOMB.max() * (1 + 1e-12), bound
    assert max(worst.values()) <= TOL, worst


def test_mjcf_saturates_the_commanded_torque():
    m = mujoco.MjModel.from_xml_string(export.to_mjcf())
    d = mujoco.MjData(m)
    d.qpos[:] = [0.0, 0.065827, -0.033817]
    d.ctrl[:] = [100.0, -100.0, 31.0]
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qfrc_actuator, [35.0, -55.0, 30.0])


def test_link1_tilt_inertia_and_mass_do_not_enter_the_dynamics(monkeypatch):
    """The placeholders (link 1's mass and horizontal moments) are irrelevant: changing them
    leaves M and C qd + G unchanged; changing I1 does not (negative control)."""

    def model(params=None):
        m = mujoco.MjModel.from_xml_string(export.to_mjcf(params, rigid_only=True))
        return m, mujoco.MjData(m)

    base = model()
    monkeypatch.setattr(export, "LINK1_MASS", 7.0)
    monkeypatch.setattr(export, "LINK1_TILT_INERTIA_FRACTION", 3.0)
    changed = model()
    assert changed[0].body_mass[1] == 7.0 and changed[0].body_inertia[1][0] == 3.0
    heavier_I1 = model(dataclasses.replace(FaraAT2Params(), I1=1.2))
    M = np.zeros((3, 3))
    worst_same = worst_other = 0.0
    rng = np.random.default_rng(43)
    for _ in range(50):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3)
        out = []
        for m, d in (base, changed, heavier_I1):
            d.qpos[:], d.qvel[:] = q, qd
            mujoco.mj_forward(m, d)
            mujoco.mj_fullM(m, d, M)
            out.append(np.concatenate([M.ravel(), d.qfrc_bias]))
        worst_same = max(worst_same, rel(out[1], out[0]))
        worst_other = max(worst_other, rel(out[2], out[0]))
    assert worst_same <= TOL < 1e3 * TOL < worst_other, (worst_same, worst_other)


# ------------------------------------------------------------------------------ the plant


def test_mujoco_plant_builds_the_rigid_model_only():
    """The plant applies friction and saturation itself: its model must carry neither."""
    from tdsmc.robots.mujoco_plant import MujocoPlant

    m = MujocoPlant().model
    assert m.nu == 0 and not np.any(m.jnt_limited) and not np.any(m.jnt_actfrclimited)
    assert np.all(m.dof_damping == 0) and np.all(m.dof_frictionloss == 0)
    assert np.all(m.dof_armature == 0)


#: MuJoCo-plant RMSEs (rad, 2-20 s) of the paper scenario, measured before the exported model
#: carried friction and limits (the rigid-body MJCF of tdsmc 5c4ae1f). Friction counted twice
#: (engine + plant) moves them by several per cent; the tolerance only absorbs platform round-off.
MUJOCO_RMSE_BEFORE = {
    "ntsmc": (4.090749028478989e-05, 4.9717431603686044e-05, 0.0002776416833102791),
    "gntsmc": (1.6712706488005821e-06, 6.040141908518699e-06, 6.903222202081437e-05),
    "proposed": (3.639720552998707e-08, 1.0439500888061298e-07, 8.31132845762264e-08),
}


@pytest.mark.parametrize("controller", sorted(MUJOCO_RMSE_BEFORE))
def test_mujoco_plant_rmse_unchanged(controller):
    from tdsmc.sim import simulate

    r = simulate(Scenario(), controller, plant="mujoco")
    np.testing.assert_allclose(r.rmse, MUJOCO_RMSE_BEFORE[controller], rtol=1e-6)


# ------------------------------------------------------------------------------ the CLI


def test_cli_export_writes_the_real_robot(tmp_path, pin):
    runner = CliRunner()
    urdf, mjcf = tmp_path / "fara.urdf", tmp_path / "fara.xml"
    for fmt, path in (("urdf", urdf), ("mjcf", mjcf)):
        res = runner.invoke(app, ["export", fmt, "--out", str(path)])
        assert res.exit_code == 0, res.output
    model = pin.buildModelFromUrdf(str(urdf))
    np.testing.assert_array_equal(model.effortLimit, TAU_MAX)
    np.testing.assert_array_equal(model.damping, VISCOUS)
    m = mujoco.MjModel.from_xml_path(str(mjcf))
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], TAU_MAX)
    np.testing.assert_array_equal(m.dof_frictionloss, COULOMB)
    for text in (urdf.read_text(), mjcf.read_text()):
        assert "1000000" not in text and "1000.0" not in text  # no placeholder limits left


def test_default_joint_range_needs_a_reachable_path():
    short_arm = dataclasses.replace(FaraAT2Params(), a2=0.05, d4=0.05, a3=0.01)
    with pytest.raises(ValueError, match="out of reach of this arm; pass JointProperties"):
        export.to_urdf(short_arm)
    jp = dataclasses.replace(JointProperties.paper(), q_min=(-1.0,) * 3, q_max=(1.0,) * 3)
    m = mujoco.MjModel.from_xml_string(export.to_mjcf(short_arm, joints=jp))
    np.testing.assert_array_equal(m.jnt_range, [[-1.0, 1.0]] * 3)
    # the rigid-body model ignores the joint properties altogether
    assert export.to_mjcf(rigid_only=True, joints=jp) == export.to_mjcf(rigid_only=True)
