"""Compiled rigid-body dynamics (``tdsmc.robots.rbd``) against Pinocchio and the FARA closed form.

Every bundled robot (Panda with its fingers locked, UR5, the FARA AT2's exported URDF) on 1000
seeded random states inside its limits: CRBA, RNEA (full, bias, gravity), ABA and the
CRBA + Cholesky forward dynamics agree with Pinocchio's ``crba``, ``rnea``,
``nonLinearEffects``, ``computeGeneralizedGravity`` and ``aba`` to 1e-10 relative; the FARA AT2
also with its closed form. Models exercising the other code paths (prismatic joints, unaligned
axes, a branching tree, armature, continuous joints) are checked the same way.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest

from tdsmc.robots import load_robot, rbd
from tdsmc.robots.loader import DATA_DIR, sample_states

N_STATES = 1000
RTOL = 1e-10


def rel(x, y):
    """Max-norm relative error of ``x`` against the reference ``y``."""
    return float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))


random_states = sample_states


def compiled(model):
    rb = model.arrays()
    work = rbd.make_work(model)
    n = model.n_dof
    M, h, g, t, a, a2 = (np.zeros((n, n)),) + tuple(np.zeros(n) for _ in range(5))

    def run(q, qd, qdd, tau):
        rbd.crba_into(rb, q, M, work)
        rbd.bias_into(rb, q, qd, h, work)
        rbd.gravity_into(rb, q, g, work)
        rbd.rnea_into(rb, q, qd, qdd, t, work)
        rbd.aba_into(rb, q, qd, tau, a, work)
        rbd.fd_crba_into(rb, q, qd, tau, a2, work)
        return M.copy(), h.copy(), g.copy(), t.copy(), a.copy(), a2.copy()

    return run


def pinocchio_reference(pm, pq, qd, qdd, tau):
    d = pm.createData()
    M = pin.crba(pm, d, pq)
    M = np.triu(M) + np.triu(M, 1).T
    return (
        M,
        pin.nonLinearEffects(pm, d, pq, qd).copy(),
        pin.computeGeneralizedGravity(pm, d, pq).copy(),
        pin.rnea(pm, d, pq, qd, qdd).copy(),
        pin.aba(pm, d, pq, qd, tau).copy(),
    )


def max_errors(robot, pm, n_states, seed, to_pin=None):
    run = compiled(robot.rbd if pm is robot.pin_model else rbd.from_pinocchio(pm))
    worst = np.zeros(6)
    for q, qd, qdd, tau in random_states(robot, n_states, seed):
        pq = robot.pin_q(q) if to_pin is None else to_pin(q)
        ours = run(q, qd, qdd, tau)
        ref = pinocchio_reference(pm, pq, qd, qdd, tau)
        ref = ref + (ref[4],)  # fd_crba against aba too
        worst = np.maximum(worst, [rel(x, y) for x, y in zip(ours, ref, strict=True)])
    return dict(zip(("crba", "bias", "gravity", "rnea", "aba", "fd_crba"), worst, strict=True))


@pytest.mark.parametrize("name", ["panda", "ur5", "fara_at2"])
def test_bundled_robots_match_pinocchio(name):
    robot = load_robot(name)
    errs = max_errors(
        robot, robot.pin_model, N_STATES, seed={"panda": 1, "ur5": 2, "fara_at2": 3}[name]
    )
    print(name, {k: f"{v:.1e}" for k, v in errs.items()})
    assert max(errs.values()) < RTOL, errs


def test_fara_rbd_matches_closed_form():
    robot = load_robot("fara_at2")
    cf = robot.closed_form
    run = compiled(robot.rbd)
    worst = np.zeros(4)
    for q, qd, qdd, tau in random_states(robot, N_STATES, seed=7):
        M, h, g, t, a, _ = run(q, qd, qdd, tau)
        worst = np.maximum(
            worst,
            [
                rel(M, cf.mass_matrix(q)),
                rel(h, cf.bias(q, qd)),
                rel(g, cf.gravity(q)) if np.any(cf.gravity(q)) else 0.0,
                rel(a, cf.forward_dynamics(q, qd, tau)),
            ],
        )
    assert np.max(worst) < RTOL, worst


def panda_with_fingers(armature_seed=None):
    pm = pin.buildModelFromUrdf(str(DATA_DIR / "panda.urdf"))
    if armature_seed is not None:
        pm.armature[:] = np.random.default_rng(armature_seed).uniform(0.0, 0.2, pm.nv)
    return pm


def test_prismatic_unaligned_branching_and_armature():
    """The Panda with its two finger joints free: prismatic joints (one along -y, an unaligned
    axis for Pinocchio), two bodies sharing a parent, and a random armature on every joint."""
    pm = panda_with_fingers(armature_seed=3)
    kinds = [pm.joints[i].shortname() for i in range(1, pm.njoints)]
    assert "JointModelPrismaticUnaligned" in kinds and pm.parents[8] == pm.parents[9]
    model = rbd.from_pinocchio(pm)
    assert list(model.jtype[-2:]) == [rbd.PRISMATIC, rbd.PRISMATIC]

    class Limits:
        n_dof = pm.nv
        position_lower = pm.lowerPositionLimit
        position_upper = pm.upperPositionLimit
        velocity_limit = pm.velocityLimit
        effort_limit = pm.effortLimit

    run = compiled(model)
    worst = 0.0
    for q, qd, qdd, tau in random_states(Limits, 300, seed=11):
        ours = run(q, qd, qdd, tau)
        ref = pinocchio_reference(pm, q, qd, qdd, tau)
        ref = ref + (ref[4],)
        worst = max(worst, *(rel(x, y) for x, y in zip(ours, ref, strict=True)))
    assert worst < RTOL


CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="cont2">
  <link name="base"/>
  <joint name="j1" type="continuous">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.3 0.4 0.866"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0.1 0.02 0.0" rpy="0.3 0 0.1"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0.0" iyy="0.03" iyz="0.002" izz="0.015"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="0 0.5 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="3"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>
"""


def test_continuous_joint(tmp_path):
    path = tmp_path / "cont2.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = load_robot(path)
    assert robot.pin_model.nq == 3 and robot.n_dof == 2
    assert robot.position_lower[0] == -math.inf and robot.position_upper[0] == math.inf
    errs = max_errors(robot, robot.pin_model, 300, seed=5)
    assert max(errs.values()) < RTOL, errs


def test_model_is_frozen_and_picklable():
    robot = load_robot("ur5")
    model = robot.rbd
    with pytest.raises(AttributeError):
        model.mass = np.ones(6)  # frozen dataclass
    with pytest.raises(ValueError):
        model.mass[0] = 1.0  # read-only arrays
    clone = pickle.loads(pickle.dumps(model))
    q, qd, qdd, tau = next(random_states(robot, 1, seed=1))
    for a, b in zip(
        compiled(model)(q, qd, qdd, tau), compiled(clone)(q, qd, qdd, tau), strict=True
    ):
        np.testing.assert_array_equal(a, b)


def test_replace_scales_mass():
    model = load_robot("ur5").rbd
    heavy = model.replace(mass=2 * model.mass, lever=2 * model.lever, inertia=2 * model.inertia)
    q = np.linspace(-1, 1, 6)
    M1, M2 = np.zeros((6, 6)), np.zeros((6, 6))
    rbd.crba_into(model.arrays(), q, M1, rbd.make_work(model))
    rbd.crba_into(heavy.arrays(), q, M2, rbd.make_work(heavy))
    np.testing.assert_allclose(M2, 2 * M1, rtol=1e-14)


def test_model_validation_lists_every_problem():
    model = load_robot("ur5").rbd
    with pytest.raises(ValueError) as e:
        model.replace(parent=np.array([-1, 0, 5, 2, 3, 4]), axis=np.ones((6, 3)))
    msg = str(e.value)
    assert "RBDModel.parent[2] = 5" in msg and "RBDModel.axis[0] has norm" in msg
    with pytest.raises(ValueError, match=r"RBDModel.mass: shape \(5,\), expected \(6,\)"):
        model.replace(mass=np.ones(5))
    with pytest.raises(ValueError, match="RBDModel.trans: non-finite"):
        model.replace(trans=np.full((6, 3), np.nan))


def test_check_arrays():
    model = load_robot("ur5").rbd
    work = rbd.make_work(model)
    assert work.shape == (6, rbd.WORK_COLS + 7)
    rbd.check_arrays(model, work, np.zeros(6), np.zeros(6), matrix=np.zeros((6, 6)))
    with pytest.raises(ValueError) as e:
        rbd.check_arrays(model, work[:, :10], np.zeros(5), matrix=np.zeros((6, 6), np.float32))
    msg = str(e.value)
    assert "work" in msg and "vector argument 0" in msg and "matrix argument" in msg


def test_unsupported_joint_rejected():
    pm = pin.buildModelFromUrdf(str(DATA_DIR / "ur5.urdf"), pin.JointModelFreeFlyer())
    with pytest.raises(ValueError, match="unsupported joint type"):
        rbd.from_pinocchio(pm)


def _axes_urdf(axes) -> str:
    """A serial arm with one revolute joint about each of ``axes`` and rotated placements."""
    links = ['<link name="base"/>']
    for k, ax in enumerate(axes):
        parent = "base" if k == 0 else f"l{k - 1}"
        links.append(
            f'<joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="l{k}"/>'
            f'<origin xyz="0.05 0.02 0.2" rpy="{0.3 * k} {-0.2 * k} {0.1 + 0.4 * k}"/>'
            f'<axis xyz="{ax}"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>'
            f"</joint>"
            f'<link name="l{k}"><inertial><origin xyz="0.03 -0.01 0.08" rpy="0.2 0.1 0.3"/>'
            f'<mass value="{1.0 + 0.3 * k}"/><inertia ixx="0.011" ixy="0.001" ixz="-0.002" '
            f'iyy="0.013" iyz="0.0015" izz="0.009"/></inertial></link>'
        )
    return f'<?xml version="1.0"?><robot name="axes">{"".join(links)}</robot>'


def test_every_axis_aligned_joint_kind(tmp_path):
    """Joints about +x, -x, +y, -y, +z, -z of their frames (the table's specialised kinds, a
    negative axis turning by -q about the positive one) agree with Pinocchio."""
    axes = ["1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1"]
    path = tmp_path / "axes.urdf"
    path.write_text(_axes_urdf(axes))
    robot = load_robot(path)
    table = robot.rbd.arrays()
    kinds = table[:, rbd.KIND_COL].tolist()
    signs = table[:, rbd.SIGN_COL].tolist()
    assert kinds == [rbd._RX, rbd._RX, rbd._RY, rbd._RY, rbd._RZ, rbd._RZ]
    assert signs == [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    assert not table.flags.writeable and table is robot.rbd.arrays()
    errs = max_errors(robot, robot.pin_model, 300, seed=9)
    assert max(errs.values()) < RTOL, errs
