"""The simulator: zero-order hold, saturation, status on failure, reproducibility, results."""

from __future__ import annotations

import json

import numpy as np
import pytest

import tdsmc
from tdsmc import CTCParams, ProposedParams, Result, Scenario, simulate
from tdsmc.metrics import convergence_time, rmse


@pytest.fixture(scope="module")
def short():
    return Scenario().with_overrides({"time.duration_s": 1.0, "metrics.rmse_window_s": [0.5, 1.0]})


def test_result_shapes_and_grid(short):
    r = simulate(short, "proposed")
    n = short.n_steps
    assert r.status == "ok" and r.t_stop is None
    assert n == 1001
    for name in ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_cmd", "tau_applied"):
        assert getattr(r, name).shape == (n, 3), name
    assert np.array_equal(r.t, np.arange(n) * 1e-3)
    assert set(r.internals) == {"S", "gamma", "W_hat", "Psi"}
    assert r.internals["S"].shape == (n, 3)


def test_initial_state_and_saturation(short):
    r = simulate(short, "proposed")
    np.testing.assert_allclose(r.q[0] - r.q_ref[0], [0.15, -0.08, 0.10], atol=1e-15)
    np.testing.assert_array_equal(r.qd[0], 0.0)
    lim = short.tau_max_array()
    assert np.all(np.abs(r.tau_applied) <= lim)
    sat = np.abs(r.tau_cmd) > lim
    assert sat.any(), "the paper scenario saturates at the start"
    np.testing.assert_array_equal(r.tau_applied[sat], (np.sign(r.tau_cmd) * lim)[sat])
    np.testing.assert_array_equal(r.tau_applied[~sat], r.tau_cmd[~sat])


def test_zero_order_hold_matches_manual_loop(short):
    """The compiled loop equals a plain-Python loop of step() + rk4_step with the torque held."""
    from tdsmc.plant import rk4_step
    from tdsmc.reference import make_reference

    sc = short.with_overrides({"time.duration_s": 0.2, "metrics.rmse_window_s": [0.0, 0.2]})
    r = simulate(sc, "proposed")
    ref = make_reference(sc)
    robot = sc.robot_model()
    params = ProposedParams()
    step = params.make_step(3, sample_time=1e-3, tau_max=sc.tau_max_array(), returns="commanded")
    state = params.init(3)
    q, qd = r.q[0].copy(), r.qd[0].copy()
    vis, cou = sc.friction_arrays()
    dj, da, dw, dp = sc.disturbance_arrays()
    h = 1e-3 / sc.time.substeps
    for k in range(len(r.t)):
        np.testing.assert_array_equal(q, r.q[k])
        tau, state = step(state, k * 1e-3, q, qd, (ref.q[k], ref.qd[k], ref.qdd[k]))
        np.testing.assert_array_equal(tau, r.tau_cmd[k])
        tau_app = np.clip(tau, -sc.tau_max_array(), sc.tau_max_array())
        for j in range(sc.time.substeps):
            q, qd = rk4_step(
                k * 1e-3 + j * h, q, qd, tau_app, h, robot.rp, vis, cou, dj, da, dw, dp
            )


def test_bit_identical_reruns(short):
    a, b = simulate(short, "gntsmc"), simulate(short, "gntsmc")
    for name in ("q", "qd", "tau_cmd", "tau_applied"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def test_divergence_stops_with_status_and_time(short):
    sc = short.replace("divergence.max_abs_qd_rad_s", 0.05)
    r = simulate(sc, "proposed")
    assert r.status == "diverged"
    assert r.t_stop is not None and 0.0 < r.t_stop < 1.0
    assert f"t = {r.t_stop:.6g} s" in r.message
    assert len(r.t) == round(r.t_stop / 1e-3)
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.tau_cmd))


def test_nonfinite_controller_stops_with_status(short):
    # the literal TDE reading (commanded torque) runs away (docs/ambiguities.md item 1)
    sc = short.with_overrides({"divergence.max_abs_qd_rad_s": 1e300})
    r = simulate(sc, ProposedParams(tde_torque="commanded"))
    assert r.status == "nonfinite"
    assert "non-finite" in r.message and r.t_stop is not None
    assert np.all(np.isfinite(r.tau_cmd))


def test_ctc_tracks_with_exact_model(short):
    r = simulate(short, CTCParams(Kp=2500.0, Kd=100.0))
    assert r.ok and np.all(r.rmse < 5e-3)


def test_result_save_load_roundtrip(tmp_path, short):
    r = simulate(short, "proposed")
    p = r.save(tmp_path / "r.npz")
    assert not list(tmp_path.glob(".*tmp")), "no temp file left behind"
    s = Result.load(p)
    for name in ("t", "q", "qd", "q_ref", "tau_cmd", "tau_applied"):
        assert np.array_equal(getattr(s, name), getattr(r, name))
    assert np.array_equal(s.internals["gamma"], r.internals["gamma"])
    assert s.status == r.status and s.controller == "proposed"
    assert s.scenario == short
    np.testing.assert_array_equal(s.rmse, r.rmse)
    json.dumps(s.metrics())  # JSON-serialisable


def test_metrics_definitions():
    t = np.arange(0, 10.001, 0.001)
    e = np.column_stack([np.exp(-t), 0.5 * np.ones_like(t)])
    ct = convergence_time(t, e, 1e-3)
    assert ct[0] == pytest.approx(np.log(1e3), abs=2e-3)
    assert np.isnan(ct[1])
    np.testing.assert_allclose(rmse(t, e, 5.0, 10.0)[1], 0.5)


def test_bad_inputs_rejected():
    with pytest.raises(tdsmc.controllers.ControllerError, match="controller: got 'pid'"):
        simulate("paper", "pid")
    with pytest.raises(ValueError, match="plant: got 'gazebo'"):
        simulate("paper", "ctc", plant="gazebo")
    with pytest.raises(tdsmc.ScenarioError, match="no such file"):
        simulate("/nonexistent/x.toml", "ctc")


def test_mujoco_plant_agrees_with_closed_form(short):
    a = simulate(short, "proposed")
    b = simulate(short, "proposed", plant="mujoco")
    assert b.ok and b.plant == "mujoco"
    # different integration of friction (docs/model.md) but the same physics
    assert np.max(np.abs(a.q - b.q)) < 1e-4
