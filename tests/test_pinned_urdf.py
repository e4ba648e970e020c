"""URDF handling (``tdsmc.robots.urdf``) and the IK's small linear algebra
(``tdsmc.robots._linalg``) pinned against independent constructions.

* roll-pitch-yaw of a joint origin against ``scipy.spatial.transform.Rotation`` (URDF's rpy is
  the extrinsic x-y-z rotation ``Rz(yaw) Ry(pitch) Rx(roll)``), for random angles all non-zero;
* a locked joint rewritten as fixed against Pinocchio's own parse of the unlocked file, with the
  joint at the locked value;
* the tree checks: every problem, each at once, and the fixed-joint mass rule on both sides;
* LU, the 3x3 solve, ``J J^T + mu^2 I`` and the smallest eigenvalue against numpy / scipy.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from tdsmc.robots import _linalg
from tdsmc.robots.robot import RobotError
from tdsmc.robots.urdf import (
    _axis_angle,
    _check_urdf_tree,
    _lock_urdf_joints,
    _matrix_to_rpy,
    _rpy_to_matrix,
    strip_urdf,
)

RNG_SEED = 20261222


def _random_rpy(rng, n):
    """Angles all non-zero, of both signs, pitch away from +-pi/2."""
    out = []
    while len(out) < n:
        r, y = rng.uniform(-math.pi, math.pi, 2)
        p = rng.uniform(-1.4, 1.4)
        if min(abs(r), abs(p), abs(y)) > 0.05:
            out.append((r, p, y))
    return out


# ------------------------------------------------------------------------------ rpy and axes


def test_rpy_to_matrix_is_scipys_extrinsic_xyz():
    rng = np.random.default_rng(RNG_SEED)
    for rpy in _random_rpy(rng, 25):
        ours = _rpy_to_matrix(np.array(rpy))
        ref = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic: Rz(y) Ry(p) Rx(r)
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-14)


def test_rpy_to_matrix_single_axes_by_hand():
    a = 0.7
    c, s = math.cos(a), math.sin(a)
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(_rpy_to_matrix([a, 0, 0]), Rx, atol=1e-15)
    np.testing.assert_allclose(_rpy_to_matrix([0, a, 0]), Ry, atol=1e-15)
    np.testing.assert_allclose(_rpy_to_matrix([0, 0, a]), Rz, atol=1e-15)
    composed = _rpy_to_matrix([0, 0, 0.5]) @ _rpy_to_matrix([0, -0.4, 0]) @ _rpy_to_matrix([0.3, 0, 0])
    np.testing.assert_allclose(_rpy_to_matrix([0.3, -0.4, 0.5]), composed, atol=1e-15)


def test_matrix_to_rpy_inverts_and_matches_scipy():
    rng = np.random.default_rng(RNG_SEED + 1)
    for rpy in _random_rpy(rng, 25):
        R = Rotation.from_euler("xyz", rpy).as_matrix()
        ours = _matrix_to_rpy(R)
        np.testing.assert_allclose(ours, rpy, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours, Rotation.from_matrix(R).as_euler("xyz"), atol=1e-12)
    # pitch beyond +-pi/2 is folded back: the same rotation with |pitch| <= pi/2
    R = Rotation.from_euler("xyz", [0.4, 2.0, -0.3]).as_matrix()
    rpy = _matrix_to_rpy(R)
    assert abs(rpy[1]) <= math.pi / 2
    np.testing.assert_allclose(_rpy_to_matrix(rpy), R, atol=1e-13)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_matrix_to_rpy_at_gimbal_lock_puts_everything_in_yaw(pitch):
    R = Rotation.from_euler("xyz", [0.3, pitch, 0.9]).as_matrix()
    rpy = _matrix_to_rpy(R)
    assert rpy[0] == 0.0
    assert rpy[1] == pytest.approx(pitch, abs=1e-7)
    np.testing.assert_allclose(_rpy_to_matrix(rpy), R, atol=1e-7)


def test_matrix_to_rpy_just_off_gimbal_lock_keeps_roll():
    # cos(pitch) ~ 1e-6: far above the 1e-12 gimbal-lock threshold, the roll stays separate
    rpy = np.array([0.3, math.pi / 2 - 1e-6, 0.9])
    R = _rpy_to_matrix(rpy)
    back = _matrix_to_rpy(R)
    assert back[0] != 0.0
    np.testing.assert_allclose(_rpy_to_matrix(back), R, atol=1e-12)


def test_axis_angle_is_scipys_rotation_vector():
    rng = np.random.default_rng(RNG_SEED + 2)
    for _ in range(20):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        t = rng.uniform(-3.0, 3.0)
        np.testing.assert_allclose(
            _axis_angle(a, t), Rotation.from_rotvec(a * t).as_matrix(), rtol=0, atol=1e-14
        )


# ------------------------------------------------------------------- locking against Pinocchio

_LOCK_URDF = """<?xml version="1.0"?>
<robot name="lockme">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.4 -0.7 1.1"/><axis xyz="0.2 -0.5 0.8"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="l1"><inertial><mass value="1.5"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.025"/></inertial></link>
  <joint name="j2" type="prismatic">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.25 0.05 -0.1" rpy="-0.9 0.35 -1.3"/><axis xyz="0 0 2"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
  <link name="l2"><inertial><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j3" type="continuous">
    <parent link="l2"/><child link="l3"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="l3"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.0 0.15 0.05" rpy="1.2 0.6 -0.4"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <link name="l4"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="tip_joint" type="fixed">
    <parent link="l4"/><child link="tip"/><origin xyz="0.1 0.2 0.3" rpy="0.5 0.6 0.7"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def _pin_q(model, values):
    q = pin.neutral(model)
    for name, v in values.items():
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = math.cos(v), math.sin(v)
        else:
            q[j.idx_q] = v
    return q


def _tip_pose(model, values):
    d = model.createData()
    pin.framesForwardKinematics(model, d, _pin_q(model, values))
    M = d.oMf[model.getFrameId("tip")]
    return M.rotation.copy(), M.translation.copy()


@pytest.mark.parametrize(
    "locked",
    [
        {"j1": 0.83},
        {"j2": -0.37},
        {"j3": 2.1},  # no <origin>: one is added
        {"j4": -1.4},  # no <axis>: URDF's default x axis
        {"j1": -2.2, "j2": 0.61, "j4": 0.9},
    ],
)
def test_locked_joint_places_the_child_where_pinocchio_puts_it(locked):
    full = pin.buildModelFromXML(_LOCK_URDF)
    free = {"j1": 0.3, "j2": 0.2, "j3": -0.6, "j4": 0.45}
    root = ET.fromstring(_LOCK_URDF)
    _lock_urdf_joints(root, locked)
    for j in root.findall("joint"):
        if j.get("name") in locked:
            assert j.get("type") == "fixed"
            assert j.find("axis") is None and j.find("limit") is None
            assert j.find("dynamics") is None and j.find("origin") is not None
        elif j.get("name") != "tip_joint":
            assert j.get("type") != "fixed"
    reduced = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    assert reduced.nv == full.nv - len(locked)
    R_ref, p_ref = _tip_pose(full, {**free, **locked})
    R, p = _tip_pose(reduced, {k: v for k, v in free.items() if k not in locked})
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(R, R_ref, rtol=0, atol=1e-12)


def test_locking_nothing_changes_nothing():
    root = ET.fromstring(_LOCK_URDF)
    before = ET.tostring(root, encoding="unicode")
    _lock_urdf_joints(root, {})
    assert ET.tostring(root, encoding="unicode") == before


# ---------------------------------------------------------------------------------- stripping


def test_strip_urdf_removes_geometry_at_every_depth_and_keeps_the_rest():
    text = """<robot name="s"><!-- a comment -->
      <gazebo reference="l1"><material>x</material></gazebo>
      <link name="l1"><visual><geometry><box size="1 1 1"/></geometry></visual>
        <collision><geometry><box size="1 1 1"/></geometry></collision>
        <inertial><mass value="1.25"/></inertial></link>
      <transmission name="t"/>
      <joint name="j" type="fixed"><parent link="l1"/><child link="l2"/></joint>
      <link name="l2"><visual/><visual/></link></robot>"""
    out = strip_urdf(text, header="made by a test")
    assert out.startswith('<?xml version="1.0"?>\n<!-- made by a test -->\n')
    assert out.endswith("\n")
    root = ET.fromstring(out.split("-->\n", 1)[1])
    for tag in ("visual", "collision", "gazebo", "transmission"):
        assert root.find(f".//{tag}") is None, tag
    assert "a comment" not in out
    assert root.find("link/inertial/mass").get("value") == "1.25"
    assert [j.get("name") for j in root.findall("joint")] == ["j"]
    plain = strip_urdf(text)
    assert plain.startswith('<?xml version="1.0"?>\n<robot')


# ------------------------------------------------------------------------------- tree checks


def _link(name, mass=None):
    if mass is None:
        return f'<link name="{name}"/>'
    return (f'<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="0.01" ixy="0" '
            'ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')  # fmt: skip


def _joint(name, parent, child, jtype="revolute"):
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/></joint>')  # fmt: skip


def _check(body, tag="robot"):
    _check_urdf_tree(ET.fromstring(f'<{tag} name="t">{body}</{tag}>'), "t.urdf")


def test_tree_check_accepts_a_good_tree():
    _check(_link("b") + _link("a", 1) + _joint("j", "b", "a") + _link("c", 2)
           + _joint("k", "a", "c", "prismatic") + _link("d", 1) + _joint("m", "b", "d", "continuous")
           + _link("e") + _joint("f", "d", "e", "fixed"))  # fmt: skip
    _check("")  # no links at all: nothing to check


def test_tree_check_root_element():
    with pytest.raises(RobotError, match=r"root element <mujoco>, expected <robot>"):
        _check(_link("b"), tag="mujoco")


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (_link("b") + _link("a", 1) + '<joint name="j" type="revolute"><parent link="b"/></joint>',
         "joint 'j' lacks <parent> or <child>"),
        (_link("b") + _link("a", 1) + _joint("j", "b", "a", "floating"), "a floating base"),
        (_link("b") + _link("a", 1) + _joint("j", "b", "a", "planar"), "planar joint"),
        (_link("b") + _link("a", 1) + _joint("j", "b", "a", "ball"), "type = 'ball'"),
        (_link("b") + _link("a", 1) + _joint("j", "b", "x"), "refers to link 'x'"),
        (_link("b") + _link("a", 1) + _joint("j", "y", "a"), "refers to link 'y'"),
        (_link("b") + _link("c") + _link("a", 1) + _joint("j", "b", "a") + _joint("k", "c", "a"),
         "child of joints 'j' and 'k'"),
        (_link("b") + _link("c") + _link("a", 1) + _joint("j", "b", "a"), "2 root links ['b', 'c']"),
        (_link("a", 1) + _link("b", 1) + _joint("j", "a", "b") + _joint("k", "b", "a"),
         "every link has a parent joint"),
        (_link("r") + _link("a", 1) + _link("b", 1) + _joint("j", "a", "b") + _joint("k", "b", "a"),
         "is on a kinematic loop"),
    ],
)
def test_tree_check_refuses(body, needle):
    with pytest.raises(RobotError) as e:
        _check(body)
    assert needle in str(e.value)
    assert "URDF 't.urdf'" in str(e.value)


def test_tree_check_names_every_structural_problem_at_once():
    body = (_link("b") + _link("a", 1) + _joint("j", "b", "a", "planar")
            + _joint("k", "b", "nowhere") + _link("z"))  # fmt: skip
    with pytest.raises(RobotError) as e:
        _check(body)
    msg = str(e.value)
    assert "planar" in msg and "'nowhere'" in msg and "root links" in msg
    assert msg.count("URDF 't.urdf': ") == 3


def test_moving_link_mass_rules_on_both_sides():
    # a moving link without <inertial> but a fixed child carrying mass: accepted, however light
    for m in (0.5, 0.01, 1e-300):
        _check(_link("b") + _link("a") + _joint("j", "b", "a") + _link("c", m)
               + _joint("f", "a", "c", "fixed"))  # fmt: skip
    # ... a moving child of it does not count
    with pytest.raises(RobotError, match=r"link 'a' \(moved by joint 'j'\) has no <inertial>"):
        _check(_link("b") + _link("a") + _joint("j", "b", "a") + _link("c", 0.5)
               + _joint("f", "a", "c", "revolute"))  # fmt: skip
    with pytest.raises(RobotError, match=r"has mass 0.0: expected > 0"):
        _check(_link("b") + _link("a", 0) + _joint("j", "b", "a"))
    with pytest.raises(RobotError, match=r"has mass -1.0: expected > 0"):
        _check(_link("b") + _link("a", -1) + _joint("j", "b", "a"))
    _check(_link("b") + _link("a", 1e-300) + _joint("j", "b", "a"))  # just above zero: accepted
    # masses of a fixed group add up: -1 + 1.5 > 0
    _check(_link("b") + _link("a", -1) + _joint("j", "b", "a") + _link("c", 1.5)
           + _joint("f", "a", "c", "fixed"))  # fmt: skip
    with pytest.raises(RobotError, match=r"<mass value> is not a number"):
        _check(_link("b") + '<link name="a"><inertial><mass value="x"/></inertial></link>'
               + _joint("j", "b", "a"))  # fmt: skip
    # an inertial without a mass element: mass 0
    with pytest.raises(RobotError, match=r"has mass 0.0"):
        _check(_link("b") + '<link name="a"><inertial/></link>' + _joint("j", "b", "a"))
    # a fixed joint's child needs nothing
    _check(_link("b") + _link("a") + _joint("j", "b", "a", "fixed") + _link("c", 1)
           + _joint("k", "a", "c"))  # fmt: skip


def test_mass_problems_of_several_links_at_once():
    with pytest.raises(RobotError) as e:
        _check(_link("b") + _link("a") + _joint("j", "b", "a") + _link("c", 0)
               + _joint("k", "a", "c"))  # fmt: skip
    assert "link 'a'" in str(e.value) and "link 'c'" in str(e.value)


# ----------------------------------------------------------------------------- linear algebra


def test_lu_and_solve_against_scipy():
    rng = np.random.default_rng(RNG_SEED + 3)
    for m in (1, 2, 3, 5, 6):
        for _ in range(3):
            A = rng.normal(size=(m, m)) * rng.uniform(0.1, 10.0)
            b = rng.normal(size=m)
            F = A.copy()
            perm = np.empty(m, dtype=np.int64)
            piv = _linalg._lu(F, perm, m)
            y = np.empty(m)
            _linalg._lu_solve(F, perm, b, y, m)
            np.testing.assert_allclose(A @ y, b, rtol=0, atol=1e-10 * max(1, np.abs(b).max()))
            U = scipy.linalg.lu(A)[2]
            assert piv == pytest.approx(np.min(np.abs(np.diag(U))) / np.abs(A).max(), rel=1e-10)
            assert sorted(perm.tolist()) == list(range(m))


def test_lu_uses_only_the_leading_block_and_pivots():
    # a zero leading entry needs the row swap
    A = np.array([[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 4.0]])
    big = np.full((5, 5), 7.0)
    big[:3, :3] = A
    perm = np.full(5, -1, dtype=np.int64)
    piv = _linalg._lu(big, perm, 3)
    assert piv > 0
    assert perm[3] == -1 and np.all(big[3:, :] == 7.0) and np.all(big[:, 3:] == 7.0)
    y = np.empty(3)
    b = np.array([1.0, -2.0, 0.5])
    b_copy = b.copy()
    _linalg._lu_solve(big, perm, b, y, 3)
    np.testing.assert_allclose(y, np.linalg.solve(A, b), rtol=1e-13)
    np.testing.assert_array_equal(b, b_copy)


def test_lu_pivot_is_relative_to_the_largest_entry_however_small():
    for scale in (1e-3, 0.2, 1.0, 1e4):
        A = scale * np.array([[2.0, 1.0, 0.5], [1.0, 3.0, 1.0], [0.5, 1.0, 4.0]])
        perm = np.empty(3, dtype=np.int64)
        piv = _linalg._lu(A.copy(), perm, 3)
        U = scipy.linalg.lu(A)[2]
        assert piv == pytest.approx(np.min(np.abs(np.diag(U))) / np.abs(A).max(), rel=1e-12)


def test_lu_eliminates_every_nonzero_multiplier():
    # multipliers exactly 0.25 and 0.5 (and 0: nothing to eliminate in that row)
    A = np.array([[4.0, 1.0, 2.0], [1.0, 3.0, 0.5], [0.0, 2.0, 5.0]])
    b = np.array([1.0, 2.0, 3.0])
    for M in (A, A[[1, 0, 2]], np.array([[4.0, 2.0], [2.0, 3.0]])):
        m = M.shape[0]
        F = M.copy()
        perm = np.empty(m, dtype=np.int64)
        assert _linalg._lu(F, perm, m) > 0.0
        y = np.empty(m)
        _linalg._lu_solve(F, perm, b[:m], y, m)
        np.testing.assert_allclose(M @ y, b[:m], rtol=0, atol=1e-14)


def test_lu_reports_singular_matrices():
    perm = np.empty(3, dtype=np.int64)
    assert _linalg._lu(np.zeros((3, 3)), perm, 3) == 0.0
    S = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]])
    assert _linalg._lu(S.copy(), perm, 3) == 0.0
    # rank 2 with an exact zero pivot after elimination
    S2 = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert _linalg._lu(S2.copy(), perm, 3) == 0.0


def test_solve3_returns_the_solution_and_the_determinant():
    rng = np.random.default_rng(RNG_SEED + 4)
    for _ in range(10):
        B = rng.normal(size=(3, 3))
        G = B @ B.T + 0.1 * np.eye(3)
        b = rng.normal(size=3)
        y = np.empty(3)
        det = _linalg._solve3(G, b, y)
        assert det == pytest.approx(np.linalg.det(G), rel=1e-12)
        np.testing.assert_allclose(y, np.linalg.solve(G, b), rtol=1e-10)


def test_jjt_is_j_j_transposed_plus_mu2():
    rng = np.random.default_rng(RNG_SEED + 5)
    for n in (1, 3, 7):
        J = rng.normal(size=(3, n))
        G = np.empty((3, 3))
        _linalg._jjt(J, 0.37, G)
        np.testing.assert_allclose(G, J @ J.T + 0.37 * np.eye(3), rtol=1e-14, atol=1e-15)


def test_smallest_eigenvalue_against_numpy():
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(30):
        B = rng.normal(size=(3, 3))
        G = B @ B.T + rng.uniform(-1, 1) * np.eye(3)
        assert _linalg._sym3_min_eig(G) == pytest.approx(np.linalg.eigvalsh(G)[0], abs=1e-12)
    # diagonal (the closed form's special case), in every order
    for d in ([3.0, 1.0, 2.0], [1.0, 2.0, 3.0], [2.0, 3.0, -1.0]):
        assert _linalg._sym3_min_eig(np.diag(d)) == min(d)
    # a repeated eigenvalue (r at the clip): 2, 2, 5
    Q = Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_matrix()
    G = Q @ np.diag([2.0, 2.0, 5.0]) @ Q.T
    assert _linalg._sym3_min_eig(G) == pytest.approx(2.0, abs=1e-12)
    G = Q @ np.diag([1.0, 4.0, 4.0]) @ Q.T
    assert _linalg._sym3_min_eig(G) == pytest.approx(1.0, abs=1e-12)
