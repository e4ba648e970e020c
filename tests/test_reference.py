"""Reference trajectory: analytic Cartesian path and its IK/Jacobian image in joint space."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdsmc.reference import Reference, cartesian_path, initial_state, make_reference
from tdsmc.scenario import Scenario

PAPER = Scenario()


@pytest.fixture(scope="module")
def ref() -> Reference:
    return make_reference(PAPER)


@pytest.fixture(scope="module")
def robot():
    return PAPER.robot_model()


def test_shapes_and_grid(ref):
    n = PAPER.n_steps
    assert ref.t.shape == (n,) and len(ref) == ref.n_samples == n
    for a in (ref.x, ref.xd, ref.xdd, ref.q, ref.qd, ref.qdd):
        assert a.shape == (n, 3) and a.dtype == np.float64
        assert np.all(np.isfinite(a))
        assert not a.flags.writeable
    np.testing.assert_array_equal(ref.t, PAPER.time_grid())


def test_cartesian_path_is_the_papers(ref):
    t = ref.t
    np.testing.assert_allclose(ref.x[:, 0], 0.43 + 0.02 * np.sin(t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref.x[:, 1], 0.1 * np.sin(t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref.x[:, 2], 0.26 + 0.1 * np.cos(0.5 * t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref.xd[:, 2], -0.05 * np.sin(0.5 * t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref.xdd[:, 0], -0.02 * np.sin(t), rtol=0, atol=1e-15)
    x, xd, xdd = cartesian_path(1.234, PAPER.reference)
    assert x.shape == xd.shape == xdd.shape == (3,)


def test_cartesian_derivatives_match_finite_differences():
    spec = PAPER.reference
    t = np.linspace(0.0, 20.0, 101)
    h = 1e-4
    xp, xdp, _ = cartesian_path(t + h, spec)
    xm, xdm, _ = cartesian_path(t - h, spec)
    _, xd, xdd = cartesian_path(t, spec)
    # central difference error h^2/6 |x'''| <= 1e-8 / 6 * 0.1
    np.testing.assert_allclose((xp - xm) / (2 * h), xd, rtol=0, atol=1e-9)
    np.testing.assert_allclose((xdp - xdm) / (2 * h), xdd, rtol=0, atol=1e-9)


def test_fk_of_joint_reference_is_the_path(ref, robot):
    err = max(np.abs(robot.fk(q) - x).max() for q, x in zip(ref.q, ref.x))
    assert err < 1e-12


def test_velocity_and_acceleration_identities(ref, robot):
    # Jv qd = xd and Jv qdd + Jvdot qd = xdd at every 50th sample, to rounding
    for k in range(0, ref.n_samples, 50):
        J = robot.jacobian(ref.q[k])[:3]
        Jd = robot.jacobian_dot(ref.q[k], ref.qd[k])[:3]
        np.testing.assert_allclose(J @ ref.qd[k], ref.xd[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(J @ ref.qdd[k] + Jd @ ref.qd[k], ref.xdd[k], rtol=0, atol=1e-13)


def test_joint_derivatives_match_finite_differences(ref):
    # Central differences at the sample time K = 1 ms have truncation error K^2/6 |q'''| with
    # |q'''| of order 1 rad/s^3 on this slow path (< 2e-7), plus rounding eps |q| / K ~ 2e-13:
    # 1e-6 leaves a wide margin while still catching any O(K) inconsistency (~1e-4).
    K = PAPER.time.sample_time_s
    fd_qd = (ref.q[2:] - ref.q[:-2]) / (2 * K)
    fd_qdd = (ref.qd[2:] - ref.qd[:-2]) / (2 * K)
    assert np.abs(fd_qd - ref.qd[1:-1]).max() < 1e-6
    assert np.abs(fd_qdd - ref.qdd[1:-1]).max() < 1e-6


def test_initial_joint_reference_and_state(ref):
    # docs/model.md: q_d(0) = [0, 0.065827, -0.033817] rad
    np.testing.assert_allclose(ref.q[0], [0.0, 0.065827, -0.033817], rtol=0, atol=1e-6)
    q0, qd0 = initial_state(PAPER, ref)
    np.testing.assert_allclose(q0, ref.q[0] + [0.15, -0.08, 0.10], rtol=0, atol=1e-15)
    assert qd0.tolist() == [0.0, 0.0, 0.0]


def test_joint_ranges_along_the_path(ref):
    # docs/model.md: q1 in [-0.24, 0.24], q2 in [-0.02, 0.17], q3 in [-0.71, 0.01] rad (rounded)
    margin = 0.01
    lo = np.array([-0.24, -0.02, -0.71]) - margin
    hi = np.array([0.24, 0.17, 0.01]) + margin
    assert np.all(ref.q.min(axis=0) >= lo), ref.q.min(axis=0)
    assert np.all(ref.q.max(axis=0) <= hi), ref.q.max(axis=0)
    # ... and the extremes are actually reached (not a different branch squeezed inside)
    assert ref.q[:, 0].min() < -0.2 and ref.q[:, 0].max() > 0.2
    assert ref.q[:, 2].min() < -0.69 and ref.q[:, 1].max() > 0.15


def test_other_elbow_branch_is_consistent(robot):
    s = PAPER.with_overrides(
        {"robot.elbow": 1, "time.duration_s": 2.0, "metrics.rmse_window_s": [0, 2]}
    )
    r = make_reference(s)
    assert not np.allclose(r.q[0], [0.0, 0.065827, -0.033817], atol=1e-3)
    rob = s.robot_model()
    assert max(np.abs(rob.fk(q) - x).max() for q, x in zip(r.q, r.x)) < 1e-12


def test_path_out_of_reach_names_the_time():
    # Z = 0.26 + 0.5 sin(0.5 t) exceeds the reach a2 + hypot(a3, d4) ~ 0.57 m from the
    # shoulder (the planar distance is 0.28 m in X) once sin(0.5 t) > ~0.47, at t ~ 0.98 s
    s = PAPER.with_overrides(
        {"reference.amplitude_m": [0.0, 0.0, 0.5], "reference.phase_rad": [0.0, 0.0, 0.0]}
    )
    with pytest.raises(ValueError, match=r"leaves the FARA AT2 workspace at t = 0\.9\d+ s"):
        make_reference(s)


def _through_axis(phase: float) -> Scenario:
    # X = 0.2 sin(0.5 t + phase), Y = 0: the path crosses the joint-1 axis, where the reach
    # r = 0 makes Jv singular (det Jv = -r a2 L3 sin(elbow angle)) and q1 flips by pi
    return PAPER.with_overrides(
        {
            "reference.offset_m": [0.0, 0.0, 0.26],
            "reference.amplitude_m": [0.2, 0.0, 0.0],
            "reference.phase_rad": [phase, 0.0, 0.0],
            "reference.omega_rad_s": [0.5, 0.0, 0.0],
        }
    )


def test_path_on_a_singularity_names_the_time():
    # on the axis exactly at the sample t = 0
    with pytest.raises(ValueError, match=r"singularity at t = 0 s \(sample 0\)") as info:
        make_reference(_through_axis(0.0))
    assert "|det Jv| = " in str(info.value)


def test_path_through_singularity_between_samples_names_the_time():
    # cos(0.5 t): on the axis at t = pi, which is no sample; caught by the continuity check
    with pytest.raises(ValueError, match=r"singularity between t = 3\.141 s and t = 3\.142 s"):
        make_reference(_through_axis(math.pi / 2))


def test_cached_and_shared(ref):
    # Not `is ref`: another test may clear the cache after the module fixture was built.
    first = make_reference(Scenario())
    np.testing.assert_array_equal(first.q, ref.q)
    assert make_reference(Scenario()) is first
    assert make_reference(PAPER.replace("seed", 5)) is first  # only time/path/robot matter
