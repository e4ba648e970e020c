"""Closed-form FARA AT2 (``tdsmc.robots.fara_at2``) against docs/model.md and against itself.

Reference values, structural properties of the dynamics (Christoffel skew-symmetry, SPD
inertia), analytic derivatives against finite differences, energy conservation of the RK4
plant, and the inverse kinematics along the paper's path. Cross-checks against independent
engines (Pinocchio, MuJoCo) are in ``test_crosscheck.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tdsmc.plant import rk4_step
from tdsmc.robots import fara_at2 as fa
from tdsmc.robots.base import RobotModel
from tdsmc.robots.fara_at2 import FaraAT2, FaraAT2Params

ROBOT = FaraAT2()
P = ROBOT.params
NO_D_JOINT = np.zeros(0, dtype=np.int64)
NO_D = np.zeros(0)
ZERO3 = np.zeros(3)


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)


def paper_path(t):
    """The paper's reference path (section 4), shape (len(t), 3)."""
    t = np.asarray(t, dtype=float)
    return np.stack([0.43 + 0.02 * np.sin(t), 0.1 * np.sin(t), 0.26 + 0.1 * np.cos(0.5 * t)], -1)


def test_is_robot_model():
    assert isinstance(ROBOT, RobotModel)
    assert ROBOT.n_dof == 3


# ------------------------------------------------------------------------ reference values

# docs/model.md, "Reference values of the model" (printed to 10 decimals: rounding <= 5e-11).
REFERENCE = [
    (
        [0.2, -0.1, -0.5],
        [0.3, -0.2, 0.4],
        [[2.8048031132, 0, 0], [0, 2.4663549201, 0.6233170401], [0, 0.6233170401, 0.4991458]],
        [0.1795009357, 0.1401906354, -0.0141456664],
        [0, 21.7866717250, 16.6764428116],
    ),
    (
        [-1.0, 0.8, -1.2],
        [1.0, 0.5, -0.7],
        [[1.4348591309, 0, 0], [0, 1.8626851031, 0.3214821316], [0, 0.3214821316, 0.4991458]],
        [-0.0829961844, 0.0287787926, -0.0790944155],
        [0, -29.9874599940, 15.7226461997],
    ),
]


@pytest.mark.parametrize("q, qd, M_ref, Cqd_ref, G_ref", REFERENCE)
def test_reference_values(q, qd, M_ref, Cqd_ref, G_ref):
    q, qd = np.array(q), np.array(qd)
    np.testing.assert_allclose(ROBOT.mass_matrix(q), M_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ROBOT.coriolis_matrix(q, qd) @ qd, Cqd_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ROBOT.gravity(q), G_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ROBOT.bias(q, qd), np.add(Cqd_ref, G_ref), rtol=0, atol=1e-9)
    # C qd without forming C is the same Christoffel sum
    np.testing.assert_allclose(
        fa.coriolis_times_qd(q, qd, ROBOT.rp), ROBOT.coriolis_matrix(q, qd) @ qd, atol=1e-13
    )


def test_param_packing_and_validation():
    rp = P.packed()
    assert rp.shape == (len(fa.PARAM_NAMES),)
    for i, name in enumerate(fa.PARAM_NAMES):
        assert rp[i] == getattr(P, name)
    with pytest.raises(ValueError, match="m2"):
        FaraAT2Params(m2=-1.0)
    with pytest.raises(ValueError, match="finite"):
        FaraAT2Params(a1=float("nan"))
    with pytest.raises(ValueError, match="elbow"):
        FaraAT2(elbow=0)


# ------------------------------------------------------------------ structure of the dynamics


def mdot_fd(q, qd, eps=1e-6):
    """dM/dt along qd by central differences (error ~ eps^2 |M'''| + 1e-16 |M| / eps)."""
    return (ROBOT.mass_matrix(q + eps * qd) - ROBOT.mass_matrix(q - eps * qd)) / (2 * eps)


def skew_residual(q, qd):
    N = mdot_fd(q, qd) - 2.0 * ROBOT.coriolis_matrix(q, qd)
    return np.abs(N + N.T).max()


def test_skew_symmetry_random_states():
    for q, qd in random_states(200, seed=1):
        assert skew_residual(q, qd) < 1e-7


angles = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
rates = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(q=st.tuples(angles, angles, angles), qd=st.tuples(rates, rates, rates))
def test_skew_symmetry_property(q, qd):
    q, qd = np.array(q), np.array(qd)
    assert skew_residual(q, qd) < 1e-7
    # and the Christoffel C satisfies Mdot = C + C^T exactly in terms of the analytic partials
    C = ROBOT.coriolis_matrix(q, qd)
    mdot = np.tensordot(qd, fa.mass_matrix_partials(q, ROBOT.rp), axes=1)
    np.testing.assert_allclose(C + C.T, mdot, rtol=0, atol=1e-12)


def test_coriolis_vanishes_at_rest():
    for q, _ in random_states(50, seed=2):
        assert np.array_equal(ROBOT.coriolis_matrix(q, ZERO3), np.zeros((3, 3)))
        assert np.array_equal(ROBOT.bias(q, ZERO3), ROBOT.gravity(q))


def test_coriolis_is_linear_in_qd():
    for q, qd in random_states(20, seed=3):
        np.testing.assert_allclose(
            ROBOT.coriolis_matrix(q, 2.5 * qd), 2.5 * ROBOT.coriolis_matrix(q, qd), atol=1e-12
        )


def test_mass_matrix_partials_vs_fd():
    eps = 1e-6
    for q, _ in random_states(100, seed=4):
        dM = fa.mass_matrix_partials(q, ROBOT.rp)
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            fd = (ROBOT.mass_matrix(q + e) - ROBOT.mass_matrix(q - e)) / (2 * eps)
            np.testing.assert_allclose(dM[k], fd, rtol=0, atol=1e-8)
        # M does not depend on q1
        assert np.array_equal(dM[0], np.zeros((3, 3)))


def test_gravity_is_gradient_of_potential():
    eps = 1e-6
    for q, _ in random_states(100, seed=5):
        fd = np.empty(3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            fd[k] = (ROBOT.potential_energy(q + e) - ROBOT.potential_energy(q - e)) / (2 * eps)
        np.testing.assert_allclose(ROBOT.gravity(q), fd, rtol=0, atol=1e-7)


def test_mass_matrix_symmetric_positive_definite():
    for q, _ in random_states(500, seed=6):
        M = ROBOT.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-3  # smallest pitch-block eigenvalue ~ 0.1


def test_forward_dynamics_inverts_mass_matrix():
    rng = np.random.default_rng(7)
    for q, qd in random_states(200, seed=7):
        tau = rng.uniform(-50, 50, 3)
        qdd = ROBOT.forward_dynamics(q, qd, tau)
        M = ROBOT.mass_matrix(q)
        np.testing.assert_allclose(M @ qdd + ROBOT.bias(q, qd), tau, rtol=0, atol=1e-10)
        np.testing.assert_allclose(qdd, np.linalg.solve(M, tau - ROBOT.bias(q, qd)), atol=1e-10)


# ------------------------------------------------------------------------------ kinematics


def dh(theta, d, a, alpha):
    ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st_ * ca, st_ * sa, a * ct],
            [st_, ct * ca, -ct * sa, a * st_],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def test_fk_matches_dh_table():
    """docs/model.md's standard DH table gives the same tool point as the closed-form FK."""
    for q, _ in random_states(200, seed=8):
        T = (
            dh(q[0], 0.0, P.a1, np.pi / 2)
            @ dh(q[1] + np.pi / 2, 0.0, P.a2, 0.0)
            @ dh(q[2], 0.0, P.a3, np.pi / 2)
        )
        x = T @ np.array([0.0, 0.0, P.d4, 1.0])
        np.testing.assert_allclose(ROBOT.fk(q), x[:3], rtol=0, atol=1e-14)


def rot_tool(q):
    """World orientation of links 3 / tool: Rz(q1) then a turn of q2 + q3 about -y."""
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    a = -(q[1] + q[2])  # rotation about -y by q23 = rotation about +y by -q23
    ca, sa = np.cos(a), np.sin(a)
    Rz = np.array([[c1, -s1, 0], [s1, c1, 0], [0, 0, 1]])
    Ry = np.array([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])
    return Rz @ Ry


def test_jacobian_vs_fd():
    eps = 1e-6
    for q, _ in random_states(200, seed=9):
        J = ROBOT.jacobian(q)
        assert J.shape == (6, 3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            lin = (ROBOT.fk(q + e) - ROBOT.fk(q - e)) / (2 * eps)
            np.testing.assert_allclose(J[:3, k], lin, rtol=0, atol=1e-9)
            S = (rot_tool(q + e) - rot_tool(q - e)) / (2 * eps) @ rot_tool(q).T
            np.testing.assert_allclose(S + S.T, 0.0, atol=1e-9)  # dR R^T is skew
            np.testing.assert_allclose(J[3:, k], [S[2, 1], S[0, 2], S[1, 0]], rtol=0, atol=1e-9)


def test_jacobian_dot_vs_fd():
    eps = 1e-6
    for q, qd in random_states(200, seed=10):
        fd = (ROBOT.jacobian(q + eps * qd) - ROBOT.jacobian(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(ROBOT.jacobian_dot(q, qd), fd, rtol=0, atol=1e-8)


def test_ik_along_paper_path():
    t = np.linspace(0.0, 20.0, 20001)  # 1 ms sampling
    X = paper_path(t)
    Q = np.array([ROBOT.ik(x) for x in X])
    # FK(IK(x)) = x
    err = max(np.abs(ROBOT.fk(q) - x).max() for q, x in zip(Q, X))
    assert err < 1e-12
    # continuous: the joints move < 0.3 rad/s along this path, so < 1e-3 rad per 1 ms sample;
    # a branch flip or a 2 pi wrap would jump by > 0.1 rad
    assert np.abs(np.diff(Q, axis=0)).max() < 1e-3
    # docs/model.md's ranges are printed to 2 decimals; allow half a unit of the last digit
    # (the exact extrema are q2 = -0.0242 and q3 = -0.7129, which round to the printed -0.02
    # and -0.71)
    half = 0.005
    for i, (lo, hi) in enumerate([(-0.24, 0.24), (-0.02, 0.17), (-0.71, 0.01)]):
        assert lo - half <= Q[:, i].min() and Q[:, i].max() <= hi + half, (
            i,
            Q[:, i].min(),
            Q[:, i].max(),
        )
    # q1 = atan2(Y, X) exactly (spec)
    np.testing.assert_allclose(Q[:, 0], np.arctan2(X[:, 1], X[:, 0]), rtol=0, atol=1e-15)


def test_ik_initial_point():
    q0 = ROBOT.ik(paper_path(0.0))
    np.testing.assert_allclose(q0, [0.0, 0.065827, -0.033817], rtol=0, atol=1e-6)


def test_ik_other_branch_also_solves():
    other = FaraAT2(elbow=+1)
    for t in np.linspace(0, 20, 41):
        x = paper_path(t)
        q = other.ik(x)
        np.testing.assert_allclose(other.fk(q), x, rtol=0, atol=1e-12)
        assert np.abs(q - ROBOT.ik(x)).max() > 0.1  # a genuinely different posture


@pytest.mark.parametrize(
    "x", [[2.0, 0.0, 0.0], [0.0, 0.0, 1.5], [0.15, 0.0, 0.0], [0.15, 0.0, 0.03]]
)
def test_ik_unreachable_raises(x):
    with pytest.raises(ValueError, match="out of reach"):
        ROBOT.ik(np.array(x))


# ------------------------------------------------------------------------ energy conservation


def test_rk4_conserves_energy():
    """tau = 0, no friction or disturbance: RK4 at 1 ms for 10 s keeps KE + PE constant.

    The arm falls and swings through its whole workspace (joint speeds up to ~35 rad/s,
    PE range ~150 J). RK4's energy error grows like h^4 T; measured drift is ~6e-7 J, i.e.
    ~1e-8 of the scale |KE0| + |PE0| (~68 J, the energy a model error would act on). The bound
    1e-6 leaves a 100x margin, while a C or G inconsistent with M and V breaks conservation at
    order one.
    """
    q = np.array([0.3, 0.4, -0.6])
    qd = np.array([1.0, 0.5, -0.5])
    h = 1e-3
    e0 = ROBOT.kinetic_energy(q, qd) + ROBOT.potential_energy(q)
    scale = abs(ROBOT.kinetic_energy(q, qd)) + abs(ROBOT.potential_energy(q))
    worst = 0.0
    pe = []
    for k in range(10_000):
        q, qd = rk4_step(
            k * h, q, qd, ZERO3, h, ROBOT.rp, ZERO3, ZERO3, NO_D_JOINT, NO_D, NO_D, NO_D
        )
        pe.append(ROBOT.potential_energy(q))
        e = ROBOT.kinetic_energy(q, qd) + pe[-1]
        worst = max(worst, abs(e - e0))
    assert np.ptp(pe) > 100.0  # the test really exchanges energy between KE and PE
    assert worst <= 1e-6 * scale, worst / scale
