"""The closed-form FARA AT2 against two independent rigid-body engines.

Pinocchio (CRBA / RNEA / ABA) reads :func:`tdsmc.robots.export.to_urdf`, MuJoCo reads
:func:`tdsmc.robots.export.to_mjcf`. Both files are generated from ``FaraAT2Params``; the
engines compute M, C qd + G and qdd from the kinematic tree alone, so agreement at random states
tests the hand-derived formulas of ``fara_at2.py`` (and the export) end to end. The
negative controls at the end show that a change of any single parameter is detected.

Error measure: ``||a - b|| <= 1e-10 * max(||b||, 1)`` (Frobenius / Euclidean norms). All
quantities are O(1)-O(100) in SI units, evaluated in double precision by both sides; measured
errors are ~1e-15.
"""

from __future__ import annotations

import dataclasses
import os

import mujoco
import numpy as np
import pytest

from tdsmc.plant import disturbance, friction, rk4_step
from tdsmc.robots import export
from tdsmc.robots.fara_at2 import FaraAT2, FaraAT2Params
from tdsmc.robots.mujoco_plant import MujocoPlant

TOL = 1e-10
N_STATES = 1000
ZERO3 = np.zeros(3)
NO_D_JOINT = np.zeros(0, dtype=np.int64)
NO_D = np.zeros(0)

#: A variant arm with every parameter changed (and p2 of the other sign), to show the export
#: follows the dataclass fields rather than the default numbers.
VARIANT = FaraAT2Params(
    a1=0.21, a2=0.31, a3=-0.05, d4=0.27, I1=1.7,
    m2=12.5, s2=0.18, p2=0.013, I2_arm=0.031, I2_pitch=0.11, I2_third=0.12,
    m3=7.25, s3=0.09, p3=0.16, I3_arm=0.045, I3_pitch=0.17, I3_third=0.18,
    g=9.80665,
)  # fmt: skip


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1.0)


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3), rng.uniform(-50, 50, 3)


# ----------------------------------------------------------------------------- Pinocchio


@pytest.fixture(scope="module")
def pin():
    return pytest.importorskip("pinocchio")


def pin_model(pin, params):
    model = pin.buildModelFromXML(export.to_urdf(params))
    model.gravity.linear = np.array([0.0, 0.0, -params.g])  # URDF carries no gravity
    return model, model.createData(), model.getFrameId("tool")


def pin_mass(pin, model, data, q):
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle


def pin_dynamics_errors(pin, params, n, seed):
    robot = FaraAT2(params)
    model, data, _ = pin_model(pin, params)
    assert (model.nq, model.nv) == (3, 3)
    worst = dict(M=0.0, bias=0.0, G=0.0, qdd=0.0)
    for q, qd, tau in random_states(n, seed):
        worst["M"] = max(worst["M"], rel(pin_mass(pin, model, data, q), robot.mass_matrix(q)))
        worst["bias"] = max(
            worst["bias"], rel(pin.rnea(model, data, q, qd, ZERO3), robot.bias(q, qd))
        )
        worst["G"] = max(worst["G"], rel(pin.rnea(model, data, q, ZERO3, ZERO3), robot.gravity(q)))
        worst["qdd"] = max(
            worst["qdd"],
            rel(pin.aba(model, data, q, qd, tau), robot.forward_dynamics(q, qd, tau)),
        )
    return worst


def pin_kinematics_errors(pin, params, n, seed):
    robot = FaraAT2(params)
    model, data, fid = pin_model(pin, params)
    worst = dict(fk=0.0, J=0.0)
    for q, _, _ in random_states(n, seed):
        pin.framesForwardKinematics(model, data, q)
        worst["fk"] = max(worst["fk"], rel(data.oMf[fid].translation, robot.fk(q)))
        pin.computeJointJacobians(model, data, q)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        worst["J"] = max(worst["J"], rel(J, robot.jacobian(q)))
    return worst


def test_pinocchio_dynamics(pin):
    worst = pin_dynamics_errors(pin, FaraAT2Params(), N_STATES, seed=11)
    assert max(worst.values()) <= TOL, worst


def test_pinocchio_kinematics(pin):
    worst = pin_kinematics_errors(pin, FaraAT2Params(), N_STATES, seed=12)
    assert max(worst.values()) <= TOL, worst


def test_pinocchio_variant_params(pin):
    worst = pin_dynamics_errors(pin, VARIANT, 200, seed=13)
    worst |= pin_kinematics_errors(pin, VARIANT, 200, seed=14)
    assert max(worst.values()) <= TOL, worst


# --------------------------------------------------------------------------------- MuJoCo


def mujoco_errors(params, n, seed):
    robot = FaraAT2(params)
    plant = MujocoPlant(params, dt_engine=1e-3)
    worst = dict(M=0.0, bias=0.0, qdd=0.0, fk=0.0, J=0.0)
    for q, qd, tau in random_states(n, seed):
        worst["M"] = max(worst["M"], rel(plant.mass_matrix(q), robot.mass_matrix(q)))
        worst["bias"] = max(worst["bias"], rel(plant.bias(q, qd), robot.bias(q, qd)))
        worst["qdd"] = max(
            worst["qdd"],
            rel(plant.forward_dynamics(q, qd, tau), robot.forward_dynamics(q, qd, tau)),
        )
        worst["fk"] = max(worst["fk"], rel(plant.tool_position(q), robot.fk(q)))
        worst["J"] = max(worst["J"], rel(plant.tool_jacobian(q), robot.jacobian(q)))
    return worst


def test_mujoco_dynamics_and_kinematics():
    worst = mujoco_errors(FaraAT2Params(), N_STATES, seed=21)
    assert max(worst.values()) <= TOL, worst


def test_mujoco_variant_params():
    worst = mujoco_errors(VARIANT, 200, seed=22)
    assert max(worst.values()) <= TOL, worst


def test_mjcf_has_nothing_but_rigid_bodies():
    p = FaraAT2Params()
    m = MujocoPlant(p).model
    assert (m.nq, m.nv, m.nu) == (3, 3, 0)
    assert np.all(m.dof_damping == 0) and np.all(m.dof_armature == 0)
    assert np.all(m.dof_frictionloss == 0) and np.all(m.jnt_stiffness == 0)
    assert not np.any(m.jnt_limited)
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    np.testing.assert_array_equal(m.body_mass, [0.0, export.LINK1_MASS, p.m2, p.m3])
    np.testing.assert_array_equal(m.body_ipos[2], [p.p2, 0.0, p.s2])
    np.testing.assert_array_equal(m.body_ipos[3], [p.p3, 0.0, p.s3])
    np.testing.assert_array_equal(m.body_inertia[2], [p.I2_third, p.I2_pitch, p.I2_arm])
    np.testing.assert_array_equal(m.body_inertia[3], [p.I3_arm, p.I3_pitch, p.I3_third])
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -p.g])
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


# --------------------------------------------------------------------------- trajectories


@pytest.mark.parametrize("gain", [1.0, 0.9])
def test_rk4_trajectory_matches_mujoco(gain):
    """Closed-form RK4 plant vs MujocoPlant (RK4, same 1 ms step), 1 s, no friction/disturbance.

    tau = gain * G(q0) + [2, 0, 0] held constant: gain 1 gives a slow drift, gain 0.9 lets the
    arm fall through (joint speeds ~15 rad/s). Both integrate the same ODE with the same RK4
    tableau and a constant qfrc_applied, so they differ only by round-off in the accelerations
    (~1e-15 relative) amplified over 1000 steps; measured differences are <= 1e-13. The bound
    1e-9 leaves ample margin and is still far below the effect of any model error (a relative
    parameter error of 1e-6 moves this trajectory by ~1e-6).
    """
    robot = FaraAT2()
    q0 = np.array([0.0, 0.065827, -0.033817]) + np.array([0.15, -0.08, 0.10])
    tau = gain * robot.gravity(q0) + np.array([2.0, 0.0, 0.0])
    h = 1e-3
    plant = MujocoPlant(dt_engine=h)
    plant.reset(q0, ZERO3)
    q, qd = q0.copy(), ZERO3.copy()
    worst_q = worst_qd = 0.0
    for k in range(1000):
        q, qd = rk4_step(k * h, q, qd, tau, h, robot.rp, ZERO3, ZERO3, NO_D_JOINT, NO_D, NO_D, NO_D)
        qm, qdm = plant.step(k * h, tau, 1, ZERO3, ZERO3, NO_D_JOINT, NO_D, NO_D, NO_D)
        worst_q = max(worst_q, np.abs(qm - q).max())
        worst_qd = max(worst_qd, np.abs(qdm - qd).max() / max(np.abs(qd).max(), 1.0))
    assert np.abs(q - q0).max() > 0.1  # the arm really moved
    assert worst_q <= 1e-9 and worst_qd <= 1e-9, (worst_q, worst_qd)


FRICTION = (np.array([2.0, 2.0, 2.0]), np.array([0.01, 0.01, 0.01]))
DIST = (
    np.array([0, 1, 2, 1], dtype=np.int64),
    np.array([1.0, 2.0, 0.5, 0.7]),
    np.array([3.0, 1.0, 5.0, 7.0]),
    np.array([0.1, 0.0, -0.4, 1.2]),
)


def test_mujoco_plant_applies_friction_and_disturbance_per_engine_step():
    """MujocoPlant.step == a hand-written loop over mj_step with tdsmc.plant's tau_F and tau_d."""
    h, n_sub, t0 = 2.5e-4, 4, 0.37
    q0, qd0 = np.array([0.2, 0.1, -0.3]), np.array([0.5, -0.4, 0.3])
    tau = np.array([3.0, 20.0, 10.0])
    plant = MujocoPlant(dt_engine=h)
    plant.reset(q0, qd0)
    ref = MujocoPlant(dt_engine=h)
    ref.reset(q0, qd0)
    m, d = ref.model, ref.data
    for period in range(5):
        t = t0 + period * n_sub * h
        q, qd = plant.step(t, tau, n_sub, *FRICTION, *DIST)
        for k in range(n_sub):
            d.qfrc_applied[:] = (
                tau - disturbance(t + k * h, 3, *DIST) - friction(d.qvel.copy(), *FRICTION)
            )
            mujoco.mj_step(m, d)
        np.testing.assert_array_equal(q, d.qpos)
        np.testing.assert_array_equal(qd, d.qvel)
        np.testing.assert_array_equal(plant.data.qfrc_applied, d.qfrc_applied)
    # the returned arrays are copies, not views of the engine state
    q[:] = 99.0
    assert not np.any(plant.data.qpos == 99.0)


def test_mujoco_plant_converges_to_closed_form_plant_with_friction():
    """With friction and disturbance the two plants differ at first order in h.

    MujocoPlant holds tau_F(qd_k) and tau_d(t_k) over each engine step; rk4_step re-evaluates
    them at every RK4 stage. Both converge to the same solution, the difference being O(h).
    Here the arm tumbles (q2 travels ~4 rad in 1 s): measured max |q_mujoco - q_rk4| is
    2.8e-3 rad at h = 2e-4 and 1.4e-3 at h = 1e-4 (ratio 2.00). Omitting friction or flipping
    the sign of tau_d changes q by O(1) rad instead.
    """
    robot = FaraAT2()
    q0 = np.array([0.15, -0.014, 0.066])
    tau = robot.gravity(q0) + np.array([1.5, -3.0, 2.0])

    def max_diff(h, n_steps):
        plant = MujocoPlant(dt_engine=h)
        plant.reset(q0, ZERO3)
        q, qd = q0.copy(), ZERO3.copy()
        worst = 0.0
        for k in range(n_steps):
            q, qd = rk4_step(k * h, q, qd, tau, h, robot.rp, *FRICTION, *DIST)
            qm, _ = plant.step(k * h, tau, 1, *FRICTION, *DIST)
            worst = max(worst, np.abs(qm - q).max())
        return worst, q

    e1, q_end = max_diff(2e-4, 5000)
    e2, _ = max_diff(1e-4, 10000)
    assert np.abs(q_end - q0).max() > 0.5
    assert e2 < 3e-3, e2
    assert 1.8 < e1 / e2 < 2.2, (e1, e2)


# ------------------------------------------------------------------------ negative controls


def perturbed(name, factor=1.1):
    p = FaraAT2Params()
    return dataclasses.replace(p, **{name: getattr(p, name) * factor})


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(FaraAT2Params)])
def test_mujoco_crosscheck_detects_each_parameter(name):
    """Export with one parameter 10% off vs the default closed form: the check must fail."""
    robot = FaraAT2()
    plant = MujocoPlant(perturbed(name))
    worst = 0.0
    for q, qd, tau in random_states(20, seed=31):
        worst = max(
            worst,
            rel(plant.mass_matrix(q), robot.mass_matrix(q)),
            rel(plant.bias(q, qd), robot.bias(q, qd)),
            rel(plant.tool_position(q), robot.fk(q)),
        )
    assert worst > 1e3 * TOL, (name, worst)


@pytest.mark.parametrize(
    "name", [f.name for f in dataclasses.fields(FaraAT2Params) if f.name != "g"]
)
def test_pinocchio_crosscheck_detects_each_parameter(pin, name):
    robot = FaraAT2()
    model = pin.buildModelFromXML(export.to_urdf(perturbed(name)))
    model.gravity.linear = np.array([0.0, 0.0, -robot.params.g])
    data = model.createData()
    fid = model.getFrameId("tool")
    worst = 0.0
    for q, qd, _ in random_states(20, seed=32):
        pin.framesForwardKinematics(model, data, q)
        worst = max(
            worst,
            rel(pin_mass(pin, model, data, q), robot.mass_matrix(q)),
            rel(pin.rnea(model, data, q, qd, ZERO3), robot.bias(q, qd)),
            rel(data.oMf[fid].translation, robot.fk(q)),
        )
    assert worst > 1e3 * TOL, (name, worst)


# ------------------------------------------------------------------------------ export I/O


def test_export_is_deterministic_and_full_precision():
    assert export.to_urdf() == export.to_urdf(FaraAT2Params())
    assert export.to_mjcf() == export.to_mjcf(FaraAT2Params())
    p = dataclasses.replace(FaraAT2Params(), s2=0.1 + 0.2)  # 0.30000000000000004
    assert repr(p.s2) in export.to_urdf(p) and repr(p.s2) in export.to_mjcf(p)


def test_to_mjcf_options_and_validation():
    m = mujoco.MjModel.from_xml_string(export.to_mjcf(timestep=2.5e-4, integrator="Euler"))
    assert m.opt.timestep == 2.5e-4
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    with pytest.raises(ValueError, match="integrator"):
        export.to_mjcf(integrator="rk4")
    with pytest.raises(ValueError, match="timestep"):
        export.to_mjcf(timestep=0.0)
    with pytest.raises(TypeError, match="FaraAT2Params"):
        export.to_urdf({"a1": 0.1})


def test_write_files_atomically(tmp_path):
    urdf, mjcf = tmp_path / "fara.urdf", tmp_path / "fara.xml"
    urdf.write_text("old")
    assert export.write_urdf(urdf) == urdf
    export.write_mjcf(mjcf, VARIANT, timestep=5e-4)
    assert urdf.read_text() == export.to_urdf()
    assert mjcf.read_text() == export.to_mjcf(VARIANT, timestep=5e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fara.urdf", "fara.xml"]
    assert mujoco.MjModel.from_xml_path(str(mjcf)).body_mass[3] == VARIANT.m3


def test_written_urdf_loads_in_pinocchio(tmp_path, pin):
    path = export.write_urdf(tmp_path / "variant.urdf", VARIANT)
    model = pin.buildModelFromUrdf(str(path))
    assert (model.nq, model.nv) == (3, 3)
    assert model.inertias[3].mass == VARIANT.m3


def test_write_failure_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "fara.urdf"
    target.write_text("old")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        export.write_urdf(target)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["fara.urdf"]
