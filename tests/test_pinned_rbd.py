"""The compiled rigid-body dynamics (``tdsmc.robots.rbd``) on one small tree that takes every
code path, against Pinocchio, and the model's validators on both sides of each bound.

Few states on purpose: the mutation run (``scripts/mutate.py``) executes these kernels as plain
Python. The tree: revolute joints about +x, -x, +y, -y, +z, -z of their frames and about an
unaligned axis, a continuous joint, prismatic joints along a frame axis and an unaligned (and
negative) one, two branches from one body, a random armature, gravity off the z axis.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from tdsmc.robots import rbd

_JOINTS = [
    # name, parent link, type, axis, origin xyz, origin rpy
    ("rx", "base", "revolute", "1 0 0", "0.02 0.01 0.1", "0.3 -0.2 0.1"),
    ("rmy", "l_rx", "revolute", "0 -1 0", "0.15 0.02 0.03", "-0.4 0.25 0.6"),
    ("rz", "l_rmy", "revolute", "0 0 1", "0.1 -0.03 0.12", "0.2 0.5 -0.3"),
    ("pun", "l_rz", "prismatic", "0.3 -0.5 0.81", "0.05 0.1 0.0", "0.1 0.2 0.3"),
    ("rua", "l_pun", "revolute", "0.6 0.48 -0.64", "0.0 0.12 0.05", "-0.3 0.1 0.7"),
    # a second branch from l_rz
    ("rmx", "l_rz", "revolute", "-1 0 0", "-0.05 0.08 0.1", "0.6 -0.1 0.2"),
    ("ry", "l_rmx", "continuous", "0 1 0", "0.1 0.0 -0.05", "0.0 0.3 -0.5"),
    ("pz", "l_ry", "prismatic", "0 0 -1", "0.02 0.03 0.1", "-0.2 0.4 0.1"),
    ("rmz", "l_pz", "revolute", "0 0 -1", "0.07 -0.02 0.04", "0.5 0.5 0.5"),
]


def _tree_urdf() -> str:
    parts = ['<?xml version="1.0"?><robot name="tree"><link name="base"/>']
    for k, (name, parent, jt, axis, xyz, rpy) in enumerate(_JOINTS):
        lim = '<limit lower="-0.2" upper="0.3" effort="10" velocity="2"/>' if jt == "prismatic" else (
            '<limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>' if jt == "revolute" else "")
        parts.append(
            f'<joint name="{name}" type="{jt}"><parent link="{parent}"/><child link="l_{name}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{lim}</joint>'
            f'<link name="l_{name}"><inertial><origin xyz="{0.03 + 0.01 * k} -0.01 {0.02 * k}" '
            f'rpy="0.2 {0.1 * k} 0.3"/><mass value="{0.8 + 0.3 * k}"/>'
            f'<inertia ixx="{0.011 + 0.001 * k}" ixy="0.001" ixz="-0.002" iyy="0.013" '
            f'iyz="0.0015" izz="{0.009 + 0.0005 * k}"/></inertial></link>'
        )  # fmt: skip
    parts.append("</robot>")
    return "".join(parts)


@pytest.fixture(scope="module")
def tree():
    pm = pin.buildModelFromXML(_tree_urdf())
    pm.armature[:] = np.random.default_rng(5).uniform(0.0, 0.3, pm.nv)
    pm.gravity.linear = np.array([0.7, -1.3, -9.6])
    model = rbd.from_pinocchio(pm, name="tree")
    return pm, model


def _pin_q(pm, q):
    out = np.zeros(pm.nq)
    for i in range(1, pm.njoints):
        j = pm.joints[i]
        if j.nq == 2:
            out[j.idx_q], out[j.idx_q + 1] = math.cos(q[i - 1]), math.sin(q[i - 1])
        else:
            out[j.idx_q] = q[i - 1]
    return out


def _states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.uniform(-2.0, 2.0, 9) * np.array([1, 1, 1, 0.1, 1, 1, 1.5, 0.1, 1]),
               rng.uniform(-2.0, 2.0, 9), rng.uniform(-3.0, 3.0, 9), rng.uniform(-5.0, 5.0, 9))  # fmt: skip


def test_the_tree_takes_every_kind(tree):
    pm, model = tree
    table = model.arrays()
    assert table[:, rbd.KIND_COL].tolist() == [rbd._RX, rbd._RY, rbd._RZ, rbd._PR, rbd._RA,
                                               rbd._RX, rbd._RY, rbd._PR, rbd._RZ]  # fmt: skip
    assert table[:, rbd.SIGN_COL].tolist() == [1.0, -1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 1.0, -1.0]
    assert model.parent.tolist() == [-1, 0, 1, 2, 3, 2, 5, 6, 7]
    assert model.jtype.tolist() == [0, 0, 0, 1, 0, 0, 0, 1, 0]
    assert model.name == "tree" and model.joint_names == tuple(j[0] for j in _JOINTS)
    shortnames = {pm.joints[i].shortname() for i in range(1, pm.njoints)}
    assert {"JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned",
            "JointModelRUBY"} <= shortnames  # fmt: skip
    # the table's columns hold the fields
    np.testing.assert_array_equal(table[:, rbd.MASS_COL], model.mass)
    np.testing.assert_array_equal(table[:, rbd.ARMATURE_COL], model.armature)
    np.testing.assert_array_equal(table[0, rbd.GRAVITY_COL:rbd.GRAVITY_COL + 3], [0.7, -1.3, -9.6])
    np.testing.assert_array_equal(table[:, rbd.PARENT_COL], model.parent)
    I = model.inertia[4]
    np.testing.assert_array_equal(table[4, rbd.INERTIA_COL:rbd.INERTIA_COL + 6],
                                  [I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])  # fmt: skip
    # inertia about the frame origin: I_c + m (c.c 1 - c c^T), the parallel-axis theorem
    Y = pm.inertias[5]
    c = np.array(Y.lever)
    np.testing.assert_allclose(model.inertia[4], Y.inertia + Y.mass * (c @ c * np.eye(3)
                               - np.outer(c, c)), rtol=1e-15)  # fmt: skip
    np.testing.assert_allclose(model.lever[4], Y.mass * c, rtol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(model.axis, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(model.axis[3], np.array([0.3, -0.5, 0.81]) / np.linalg.norm(
        [0.3, -0.5, 0.81]), atol=1e-15)  # fmt: skip


def _run_all(model, q, qd, qdd, tau):
    rb, work, n = model.arrays(), rbd.make_work(model), model.n_dof
    M, h, g, t, a, a2 = (np.zeros((n, n)),) + tuple(np.zeros(n) for _ in range(5))
    rbd.crba_into(rb, q, M, work)
    rbd.bias_into(rb, q, qd, h, work)
    rbd.gravity_into(rb, q, g, work)
    rbd.rnea_into(rb, q, qd, qdd, t, work)
    rbd.aba_into(rb, q, qd, tau, a, work)
    rbd.fd_crba_into(rb, q, qd, tau, a2, work)
    return M, h, g, t, a, a2


def test_every_function_against_pinocchio(tree):
    pm, model = tree
    d = pm.createData()
    for q, qd, qdd, tau in _states(3, seed=1):
        pq = _pin_q(pm, q)
        M, h, g, t, a, a2 = _run_all(model, q, qd, qdd, tau)
        Mp = pin.crba(pm, d, pq)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        scale = np.abs(Mp).max()
        np.testing.assert_allclose(M, Mp, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(M, M.T)
        for ours, ref in ((h, pin.nonLinearEffects(pm, d, pq, qd)),
                          (g, pin.computeGeneralizedGravity(pm, d, pq)),
                          (t, pin.rnea(pm, d, pq, qd, qdd)),
                          (a, pin.aba(pm, d, pq, qd, tau)),
                          (a2, pin.aba(pm, d, pq, qd, tau))):  # fmt: skip
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-11 * max(1.0, np.abs(ref).max()))


def test_in_work_functions_and_their_flags(tree):
    pm, model = tree
    d = pm.createData()
    rb, work, n = model.arrays(), rbd.make_work(model), model.n_dof
    q, qd, qdd, tau = next(_states(1, seed=2))
    pq = _pin_q(pm, q)
    work[:, rbd.WORK_Q] = q
    work[:, rbd.WORK_QD] = qd
    work[:, rbd.WORK_IN] = qdd
    z = np.zeros(n)
    for use_qd, use_qdd, ref in ((True, True, pin.rnea(pm, d, pq, qd, qdd)),
                                 (False, True, pin.rnea(pm, d, pq, z, qdd)),
                                 (True, False, pin.rnea(pm, d, pq, qd, z)),
                                 (False, False, pin.rnea(pm, d, pq, z, z))):  # fmt: skip
        rbd.rnea_in_work(rb, work, use_qd, use_qdd)
        np.testing.assert_allclose(work[:, rbd.WORK_OUT], ref, atol=1e-11 * np.abs(ref).max())
    work[:, rbd.WORK_IN] = tau
    rbd.aba_in_work(rb, work)
    ref = pin.aba(pm, d, pq, qd, tau)
    np.testing.assert_allclose(work[:, rbd.WORK_OUT], ref, atol=1e-11 * np.abs(ref).max())
    M = np.zeros((n, n))
    rbd.crba_in_work(rb, work, M)
    Mp = pin.crba(pm, d, pq)
    np.testing.assert_allclose(M, np.triu(Mp) + np.triu(Mp, 1).T, atol=1e-12 * np.abs(Mp).max())


def test_outputs_may_alias_inputs_and_dirty_work_is_harmless(tree):
    pm, model = tree
    rb, n = model.arrays(), model.n_dof
    q, qd, qdd, tau = next(_states(1, seed=3))
    ref = _run_all(model, q, qd, qdd, tau)
    work = np.full((n, rbd.WORK_COLS + n + 1), 1e3)  # garbage from an earlier call
    x = tau.copy()
    rbd.aba_into(rb, q, qd, x, x, work)
    np.testing.assert_allclose(x, ref[4], rtol=1e-13, atol=1e-13)
    x = qdd.copy()
    rbd.rnea_into(rb, q, qd, x, x, work)
    np.testing.assert_allclose(x, ref[3], rtol=1e-13, atol=1e-13)
    x = tau.copy()
    rbd.fd_crba_into(rb, q, qd, x, x, work)
    np.testing.assert_allclose(x, ref[5], rtol=1e-12, atol=1e-12)
    M = np.full((n, n), 7.0)
    rbd.crba_into(rb, q, M, work)
    np.testing.assert_allclose(M, ref[0], rtol=1e-13, atol=1e-14)


def test_single_joint_by_hand():
    """One revolute joint about z, a point mass m at distance l on x, armature a, gravity
    along -y: M = m l^2 + a, G = m g l cos q, no Coriolis term."""
    m, l, a, gy = 2.0, 0.3, 0.05, 9.81
    model = rbd.RBDModel(name="one", joint_names=("j",), parent=[-1], jtype=[rbd.REVOLUTE],
                         axis=[[0.0, 0.0, 1.0]], rot=[np.eye(3)], trans=[[0.1, 0.2, 0.3]],
                         mass=[m], lever=[[m * l, 0.0, 0.0]],
                         inertia=[np.diag([0.0, m * l * l, m * l * l])], armature=[a],
                         gravity=[0.0, -gy, 0.0])  # fmt: skip
    for qv, qdv, tv in ((0.4, 1.3, 2.0), (-2.0, -0.7, -1.0)):
        q, qd, qdd, tau = np.array([qv]), np.array([qdv]), np.array([0.9]), np.array([tv])
        M, h, g, t, acc, acc2 = _run_all(model, q, qd, qdd, tau)
        G = m * gy * l * math.cos(qv)
        assert M[0, 0] == pytest.approx(m * l * l + a, rel=1e-14)
        assert g[0] == pytest.approx(G, rel=1e-13)
        assert h[0] == pytest.approx(G, rel=1e-13)
        assert t[0] == pytest.approx((m * l * l + a) * 0.9 + G, rel=1e-13)
        assert acc[0] == pytest.approx((tv - G) / (m * l * l + a), rel=1e-13)
        assert acc2[0] == pytest.approx(acc[0], rel=1e-13)
    # a slider along x of its frame, gravity along -x: M = m + a, G = m g
    slide = model.replace(jtype=[rbd.PRISMATIC], axis=[[1.0, 0.0, 0.0]], gravity=[-gy, 0.0, 0.0])
    M, h, g, t, acc, _ = _run_all(slide, np.array([0.2]), np.array([0.5]), np.array([1.0]),
                                  np.array([3.0]))  # fmt: skip
    assert M[0, 0] == pytest.approx(m + a, rel=1e-14)
    assert g[0] == pytest.approx(m * gy, rel=1e-14) and h[0] == pytest.approx(m * gy, rel=1e-14)
    assert acc[0] == pytest.approx((3.0 - m * gy) / (m + a), rel=1e-14)


def _one_joint(**kw):
    base = dict(name="one", joint_names=("j",), parent=[-1], jtype=[rbd.REVOLUTE],
                axis=[[0.0, 0.0, 1.0]], rot=[np.eye(3)], trans=[[0.0, 0.0, 0.0]], mass=[1.0],
                lever=[[0.0, 0.0, 0.0]], inertia=[np.eye(3)], armature=[0.0],
                gravity=[0.0, 0.0, -9.81])  # fmt: skip
    return rbd.RBDModel(**(base | kw))


def test_model_validators_both_sides(tree):
    _, model = tree
    assert _one_joint().n_dof == 1
    # parent: -1 <= parent < i
    two = model.replace(parent=[-1, -1, 1, 2, 3, 2, 5, 6, 7])  # a second root: fine
    assert two.parent[1] == -1
    for bad, i in (([-1, 1, 1, 2, 3, 2, 5, 6, 7], 1), ([-2, 0, 1, 2, 3, 2, 5, 6, 7], 0),
                   ([-1, 0, 1, 2, 3, 2, 5, 6, 8], 8)):  # fmt: skip
        with pytest.raises(ValueError, match=rf"RBDModel.parent\[{i}\] = "):
            model.replace(parent=bad)
    for t in (2, -1):
        with pytest.raises(ValueError, match=rf"RBDModel.jtype\[0\] = {t}: expected 0 or 1"):
            _one_joint(jtype=[t])
    _one_joint(jtype=[rbd.PRISMATIC])
    # axis norms within 1e-9 of 1
    _one_joint(axis=[[0.0, 0.0, 1.0 + 0.9e-9]])
    _one_joint(axis=[[0.0, 0.0, 1.0 - 0.9e-9]])
    for z in (1.0 + 1.1e-9, 1.0 - 1.1e-9, 0.0):
        with pytest.raises(ValueError, match=r"RBDModel.axis\[0\] has norm"):
            _one_joint(axis=[[0.0, 0.0, z]])
    with pytest.raises(ValueError, match=r"RBDModel.gravity: shape \(2,\), expected \(3,\)"):
        _one_joint(gravity=[0.0, 0.0])
    for field in ("mass", "armature"):
        with pytest.raises(ValueError, match=rf"RBDModel.{field}: non-finite"):
            _one_joint(**{field: [math.inf]})
    with pytest.raises(ValueError) as e:
        _one_joint(mass=[1.0, 2.0], lever=[[math.nan, 0, 0]], parent=[3])
    msg = str(e.value)
    assert "RBDModel.mass: shape (2,)" in msg and "RBDModel.lever: non-finite" in msg
    assert "parent" not in msg  # the tree is checked once the arrays are well formed
    # copies, read-only
    src = np.array([2.0])
    m = _one_joint(mass=src)
    src[0] = 5.0
    assert m.mass[0] == 2.0 and not m.mass.flags.writeable
    assert m.arrays() is m.arrays() and not m.arrays().flags.writeable


def test_make_work_and_check_arrays_boundaries(tree):
    _, model = tree
    n = model.n_dof
    work = rbd.make_work(model)
    assert work.shape == (n, rbd.WORK_COLS + n + 1) and not np.any(work)
    v, M = np.zeros(n), np.zeros((n, n))
    rbd.check_arrays(model, work, v, v, matrix=M)
    rbd.check_arrays(model, work)
    cases = [
        ((work[:, :-1], v), "work: got (dtype('float64'), (9, 99))"),
        ((work, np.zeros(n + 1)), "vector argument 0: got"),
        ((work, v, np.zeros(n, np.float32)), "vector argument 1: got (dtype('float32'), (9,))"),
        ((work, [0.0] * n), "vector argument 0: got list, expected a float64 array of shape (9,)"),
        ((work, np.zeros(2 * n)[::2]), "vector argument 0: expected a C-contiguous array"),
    ]
    for args, needle in cases:
        with pytest.raises(ValueError) as e:
            rbd.check_arrays(model, *args)
        assert needle in str(e.value)
    with pytest.raises(ValueError, match="matrix argument: expected a C-contiguous"):
        rbd.check_arrays(model, work, matrix=np.asfortranarray(np.ones((n, n))))
    with pytest.raises(ValueError) as e:
        rbd.check_arrays(model, work[:, :3], v[:2], matrix=np.zeros((n, n + 1)))
    assert str(e.value).count("; ") == 2


def test_joint_kind_and_unsupported_joints():
    pm = pin.Model()
    names = []
    for jm, name in ((pin.JointModelRX(), "rx"), (pin.JointModelRUBZ(), "rubz"),
                     (pin.JointModelPY(), "py"), (pin.JointModelSpherical(), "ball"),
                     (pin.JointModelRevoluteUnaligned(0.0, 0.6, 0.8), "rua"),
                     (pin.JointModelPrismaticUnaligned(0.6, 0.8, 0.0), "pua")):  # fmt: skip
        jid = pm.addJoint(0, jm, pin.SE3.Identity(), name)
        pm.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
        names.append(name)
    kinds = [rbd.joint_kind(pm.joints[i]) for i in range(1, pm.njoints)]
    assert kinds == [(rbd.REVOLUTE, False), (rbd.REVOLUTE, True), (rbd.PRISMATIC, False), None,
                     (rbd.REVOLUTE, False), (rbd.PRISMATIC, False)]  # fmt: skip
    with pytest.raises(ValueError, match=r"joints ball \(JointModelSpherical\): unsupported"):
        rbd.from_pinocchio(pm)
