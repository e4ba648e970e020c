"""A payload added mid-run (``uncertainty.payload_added_at_s``): the plant really changes at the
sample the scenario names, checked by independent means (Pinocchio's own ABA on a model with
the payload appended by Pinocchio, integrated by a plain RK4 here), and bad input is refused
before the run with the field named."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tdsmc
from tdsmc.resolve import preflight
from tdsmc.resolve.tables import change_step
from tdsmc.scenario import Scenario, ScenarioError

T_CHANGE = 0.3
PAYLOAD = {"uncertainty.payload_kg": 2.0, "uncertainty.payload_com_m": [0.0, 0.0, 0.05],
           "uncertainty.payload_inertia_kgm2": [0.01, 0.02, 0.005]}  # fmt: skip


def _scenario(robot="ur5", t_change=T_CHANGE, **extra):
    sc = Scenario.for_robot(robot) if robot != "fara_at2" else Scenario()
    n = sc.n_dof
    return sc.with_overrides({
        "time.duration_s": 0.6, "metrics.rmse_window_s": [0.0, 0.6],
        "friction.viscous": [0.0] * n, "friction.coulomb": [0.0] * n, "disturbance.terms": [],
        **PAYLOAD, "uncertainty.payload_added_at_s": t_change, **extra,
    })  # fmt: skip


def _pin_model(sc, with_payload: bool):
    """Pinocchio's model of the plant, the payload appended by Pinocchio (not tdsmc.plant)."""
    robot = sc.robot_info()
    pm = robot.pin_model.copy()
    if with_payload:
        u = sc.uncertainty
        f = pm.frames[robot.frame_id()]
        Y = pin.Inertia(u.payload_kg, np.array(u.payload_com_m), np.diag(u.payload_inertia_kgm2))
        pm.inertias[f.parentJoint] = pm.inertias[f.parentJoint] + f.placement.act(Y)
    return pm


def _one_sample(pm, q, qd, tau, K, substeps):
    """One sample of the zero-order-hold plant by classical RK4 with Pinocchio's ABA."""
    data = pm.createData()
    h = K / substeps

    def acc(x, v):
        return pin.aba(pm, data, x, v, tau)

    for _ in range(substeps):
        k1q, k1v = qd, acc(q, qd)
        k2q, k2v = qd + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, qd + 0.5 * h * k1v)
        k3q, k3v = qd + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, qd + 0.5 * h * k2v)
        k4q, k4v = qd + h * k3v, acc(q + h * k3q, qd + h * k3v)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, qd


@pytest.mark.parametrize("robot", ["ur5", "fara_at2"])
def test_the_plant_changes_at_the_named_sample(robot):
    sc = _scenario(robot)
    r = tdsmc.simulate(sc, "proposed")
    assert r.status == "ok"
    K, sub = sc.time.sample_time_s, sc.time.substeps
    k_c = change_step(T_CHANGE, K)
    assert k_c == 300
    light, heavy = _pin_model(sc, False), _pin_model(sc, True)

    def miss(pm, k):  # how far Pinocchio's step from sample k lands from the recorded k + 1
        q, qd = _one_sample(pm, r.q[k], r.qd[k], r.tau_applied[k], K, sub)
        return max(np.abs(q - r.q[k + 1]).max(), np.abs(qd - r.qd[k + 1]).max())

    for k in (10, k_c - 2, k_c - 1):  # before: the plant without the payload
        assert miss(light, k) < 1e-9
        assert miss(heavy, k) > 1e3 * miss(light, k)
    for k in (k_c, k_c + 1, 500):  # from t_k >= t_change on: the plant with it
        assert miss(heavy, k) < 1e-9
        assert miss(light, k) > 1e3 * miss(heavy, k)
    # before the change the run is the run without any payload: bit for bit on a tree robot;
    # the FARA AT2 without a payload runs on its closed form, with a changing one on its tree
    bare = tdsmc.simulate(sc.with_overrides({"uncertainty.payload_added_at_s": 0.0,
                                             "uncertainty.payload_kg": 0.0}), "proposed")  # fmt: skip
    if robot == "fara_at2":
        assert np.abs(r.q[: k_c + 1] - bare.q[: k_c + 1]).max() < 1e-12
    else:
        assert np.array_equal(r.q[: k_c + 1], bare.q[: k_c + 1])
    assert not np.array_equal(r.q[k_c + 1], bare.q[k_c + 1])


def test_sensed_loop_changes_too():
    sc = _scenario("ur5", **{"sensors.encoder_counts_per_rev": 1 << 20})
    r = tdsmc.simulate(sc, "proposed")
    k_c = change_step(T_CHANGE, sc.time.sample_time_s)
    K, sub = sc.time.sample_time_s, sc.time.substeps
    q, qd = _one_sample(_pin_model(sc, True), r.q[k_c], r.qd[k_c], r.tau_applied[k_c], K, sub)
    assert np.abs(q - r.q[k_c + 1]).max() < 1e-9
    q, qd = _one_sample(_pin_model(sc, False), r.q[k_c - 1], r.qd[k_c - 1],
                        r.tau_applied[k_c - 1], K, sub)  # fmt: skip
    assert np.abs(q - r.q[k_c]).max() < 1e-9


def test_change_step_on_the_grid():
    assert change_step(0.0, 1e-3) == 0
    assert change_step(0.3, 1e-3) == 300  # 0.3 / 1e-3 = 299.99999999999994
    assert change_step(0.3004, 1e-3) == 301


def test_bad_change_is_refused_before_the_run():
    with pytest.raises(ScenarioError, match=r"uncertainty.payload_added_at_s: got 1.0; expected 0 "
                       r"when there is no payload"):  # fmt: skip
        Scenario().replace("uncertainty.payload_added_at_s", 1.0)
    with pytest.raises(ScenarioError, match=r"payload_added_at_s: got 0.6; expected a time inside "
                       r"the run, 0 < t <= time.duration_s - time.sample_time_s = 0.599 s$"):  # fmt: skip
        preflight(_scenario("ur5", t_change=0.6), "proposed")
    preflight(_scenario("ur5", t_change=0.599), "proposed")  # the bound itself is inside
    with pytest.raises(ScenarioError, match=r"payload_added_at_s: got 0.3; expected 0 with the "
                       r"MuJoCo plant"):  # fmt: skip
        preflight(_scenario("ur5"), "proposed", plant="mujoco")
    with pytest.raises(ScenarioError, match=r"got -1.0; expected a number >= 0"):
        _scenario("ur5", t_change=-1.0)
