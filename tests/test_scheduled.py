"""The configuration-scheduled TDE gain ``J_bar(q) = beta M0(q)`` (tdsmc.controllers.scheduled):
the law against the proposed one where they must agree, its TDE condition against the constant
law's, the pre-run check, and the accuracy it is for (docs/adaptive.md)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tdsmc
from tdsmc import gains
from tdsmc.controllers import ControllerError, ProposedParams, ScheduledTDEParams
from tdsmc.controllers.scheduled import saturate_coupled
from tdsmc.reference import make_reference
from tdsmc.scenario import Scenario


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n) * rng.uniform(0.05, 1.0)


def _run_steps(ctrl, M0, n_steps=400, tau_max=(35.0, 55.0, 30.0)):
    """Drive ``ctrl`` from plain Python along the paper's reference with perturbed measurements
    (saturation reached: the first samples saturate); the applied torques, time-major."""
    sc = Scenario()
    ref = make_reference(sc)
    rng = np.random.default_rng(3)
    state = ctrl.init(3)
    out = np.empty((n_steps, 3))
    h0 = np.zeros(3)
    for k in range(n_steps):
        q = ref.q[k] + 0.05 * np.sin(0.01 * k + np.arange(3)) + 1e-4 * rng.normal(size=3)
        qd = ref.qd[k] + 0.1 * np.cos(0.01 * k + np.arange(3))
        r = (ref.q[k], ref.qd[k], ref.qdd[k])
        out[k], state = ctrl.step(state, ref.t[k], q, qd, r, tau_max=np.asarray(tau_max), M0=M0,
                                  h0=h0)  # fmt: skip
    return out


def test_with_a_diagonal_model_it_is_the_proposed_law():
    """``M0 = diag(J_bar) / beta``: the scheduled gain is the constant J_bar, and the law is the
    proposed one (to rounding: the same terms summed in another order) while no torque is at
    its limit."""
    prop = ProposedParams()
    big = (1e6, 1e6, 1e6)
    for beta in (0.7, 1.0, 1.3):
        sched = ScheduledTDEParams(beta=beta)
        M0 = np.diag(np.asarray(prop.J_bar)) / beta
        a = _run_steps(prop, M0, tau_max=big)
        b = _run_steps(sched, M0, tau_max=big)
        assert np.abs(a).max() > 55.0  # beyond the paper's limits: the law's whole range
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * np.abs(a).max())


def test_at_the_limits_the_diagonal_law_scales_the_whole_step():
    """With the paper's limits the first samples saturate: the torque stays within the limits
    and, on the samples where the proposed law clips one joint, the scheduled one scales the
    step of every joint (it is no longer the proposed law there, and only there)."""
    prop = ProposedParams()
    M0 = np.diag(np.asarray(prop.J_bar)) / 0.7
    lim = np.array([35.0, 55.0, 30.0])
    a = _run_steps(prop, M0)
    b = _run_steps(ScheduledTDEParams(), M0)
    assert (np.abs(b) <= lim).all()
    clipped = (np.abs(a) >= lim - 1e-12).any(axis=1)
    assert clipped.any() and (~clipped).any()
    first = int(np.argmax(clipped))  # before it both laws saw the same history
    np.testing.assert_allclose(b[:first], a[:first], rtol=1e-9, atol=1e-9)
    assert np.abs(b[first] - a[first]).max() > 1e-6


def test_the_coupling_of_the_model_changes_the_torque():
    """A full ``M0`` is used as a matrix: the torque differs from the diagonal model's (a law
    that read only the diagonal would pass the test above and fail this one)."""
    prop = ProposedParams()
    D = np.diag(np.asarray(prop.J_bar)) / 0.7
    full = D.copy()
    full[0, 1] = full[1, 0] = 0.3 * np.sqrt(D[0, 0] * D[1, 1])
    sched = ScheduledTDEParams()
    a, b = _run_steps(sched, D), _run_steps(sched, full)
    assert np.max(np.abs(a - b)) > 1e-3


def _saturate(M0, beta, tau1, du, tmax):
    n = len(du)
    tau, dua = np.empty(n), np.empty(n)
    saturate_coupled(M0, beta, tau1, du, tmax, tau, dua, np.empty(n), n)
    return tau, dua


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 7), seed=st.integers(0, 2**31 - 1), beta=st.floats(0.2, 1.5),
       scale=st.floats(0.1, 100.0))  # fmt: skip
def test_coupled_saturation_scales_the_whole_step(n, seed, beta, scale):
    """Within the limits; the realised step is the commanded one scaled, ``dua = alpha du``
    with ``alpha`` in [0, 1]; the torque realises it through the same ``J`` (``tau = tau1 +
    J dua``, numpy); ``alpha`` is the largest such: below 1 only with a joint at its limit."""
    rng = np.random.default_rng(seed)
    M0 = _spd(rng, n)
    tmax = rng.uniform(1.0, 10.0, size=n)
    tau1 = rng.uniform(-1.0, 1.0, size=n) * tmax
    du = scale * rng.normal(size=n)
    tau, dua = _saturate(M0, beta, tau1, du, tmax)
    assert (np.abs(tau) <= tmax).all()
    alpha = float(dua @ du / (du @ du))
    assert -1e-15 <= alpha <= 1.0
    np.testing.assert_allclose(dua, alpha * du, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(tau, tau1 + beta * M0 @ dua, rtol=1e-9, atol=1e-9 * tmax.max())
    if alpha < 1.0:
        assert np.isclose(np.abs(tau), tmax, rtol=1e-9).any()


def test_a_joint_at_its_limit_pushed_further_is_held_and_the_others_move():
    """Joint 0 at its limit (or beyond it: ``tde_torque = "commanded"``) and pushed further:
    held at the limit with a zero step; joint 1 gets its step without joint 0's coupling."""
    M0 = np.array([[2.0, 0.5], [0.5, 1.0]])
    for t0 in (5.0, 9.0):
        tau, dua = _saturate(M0, 1.0, np.array([t0, 0.0]), np.array([0.1, 0.1]), np.full(2, 5.0))
        np.testing.assert_array_equal(dua, [0.0, 0.1])
        assert tau[0] == 5.0 and tau[1] == pytest.approx(0.1)
    # pulled back inside: not held
    tau, dua = _saturate(M0, 1.0, np.array([5.0, 0.0]), np.array([-0.1, 0.0]), np.full(2, 5.0))
    np.testing.assert_array_equal(dua, [-0.1, 0.0])
    assert tau[0] == pytest.approx(4.8)


def test_without_saturation_the_torque_is_the_law():
    M0 = np.array([[2.0, 0.5], [0.5, 1.0]])
    tau, dua = _saturate(M0, 0.7, np.array([1.0, -1.0]), np.array([0.3, 0.2]), np.full(2, 50.0))
    np.testing.assert_array_equal(dua, [0.3, 0.2])
    np.testing.assert_allclose(tau, [1.0, -1.0] + 0.7 * M0 @ [0.3, 0.2], rtol=1e-15)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 2**31 - 1), beta=st.floats(0.05, 1.9))
def test_the_scheduled_condition_of_a_constant_model_is_the_tde_condition(n, seed, beta):
    """With ``M0(q) = diag(J)`` for every q, ``beta M0`` is the constant J_bar ``beta J``: the
    two conditions are one (computed by different means: Cholesky here, scaling there)."""
    rng = np.random.default_rng(seed)
    Ms = np.array([_spd(rng, n) for _ in range(5)])
    J = rng.uniform(0.1, 2.0, size=n)
    worst, k = gains.scheduled_condition(Ms, np.broadcast_to(np.diag(J), Ms.shape), beta)
    ref_worst, ref_k = gains.tde_condition(Ms, beta * J)
    assert worst == pytest.approx(ref_worst, rel=1e-9, abs=1e-12)


def test_the_scheduled_condition_of_an_exact_model():
    """``M0 = M``: the eigenvalues are all ``beta``, the value ``|1 - beta|``."""
    rng = np.random.default_rng(0)
    Ms = np.array([_spd(rng, 4) for _ in range(3)])
    for beta in (0.3, 1.0, 1.6):
        assert gains.scheduled_condition(Ms, Ms, beta)[0] == pytest.approx(abs(1 - beta))


def test_a_beta_that_breaks_the_condition_is_refused_before_the_run():
    """A nominal model twice the true inertia with beta = 1.5: ``beta M0 = 3 M``, value 2."""
    sc = Scenario().with_overrides({"uncertainty.inertia_scale": 2.0})
    with pytest.raises(ControllerError) as exc:
        tdsmc.simulate(sc, ScheduledTDEParams(beta=1.5))
    msg = str(exc.value)
    assert "ScheduledTDEParams.beta: got 1.5" in msg and "M0 = 2 M" in msg
    worst, _ = gains.check_scheduled(sc, 0.4)  # 0.8 M: allowed, value 0.2
    assert worst == pytest.approx(0.2, rel=1e-6)


@pytest.mark.parametrize("bad", [0.0, -1.0, 2.0, float("nan")])
def test_beta_out_of_range_is_named(bad):
    with pytest.raises(ValueError, match="beta"):
        ScheduledTDEParams(beta=bad)


def test_on_a_coupled_arm_with_a_heavier_plant_it_is_ten_times_more_accurate():
    """The UR5's default 20 s task, 10 % heavier links (benchmarks/bench_adaptive.py's case):
    the constant J_bar's TDE error is amplified ~1 / (1 - 0.95) times, the scheduled gain's is
    not (measured 16x; the Panda, 43x, is left to the benchmark: its compile is slower)."""
    sc = Scenario.for_robot("ur5").with_overrides({
        "uncertainty.link_mass_scale": 1.1, "uncertainty.link_inertia_scale": 1.1})  # fmt: skip
    base = tdsmc.simulate(sc, "proposed")
    sched = tdsmc.simulate(sc, "scheduled_tde")
    assert base.ok and sched.ok
    assert sched.controller_params["J_bar"] == base.controller_params["J_bar"]  # same gains
    assert np.max(sched.rmse) * 10.0 < np.max(base.rmse)


def test_the_documented_measurements_are_the_benchmarks():
    """docs/adaptive.md section 6 is written from benchmarks/results/bench_scheduled.json."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    rc = subprocess.run([sys.executable, str(root / "scripts" / "scheduled_doc.py"), "--check"],
                        check=False).returncode  # fmt: skip
    assert rc == 0, "run python scripts/scheduled_doc.py"


def test_saturation_is_counted_for_a_law_that_applies_the_limits_itself():
    """scheduled_tde's torque is within the limits when it leaves the law (coupled
    saturation), so the saturation metric counts its torque before them, the internal
    ``tau_demand``: on the paper's start, where the proposed law saturates joint 1 on 6.7 % of
    the samples, so does this one (it read 0 % before), in ``Result.metrics()`` and in a
    study's stored row alike."""
    from tdsmc.studies.store import result_row

    sc = Scenario().with_overrides({"time.duration_s": 1.0, "metrics.rmse_window_s": [0.5, 1.0]})
    tmax = sc.tau_max_array()
    prop = tdsmc.simulate(sc, "proposed")
    for name in ("scheduled_tde", "adaptive_scheduled"):
        r = tdsmc.simulate(sc, name)
        assert (np.abs(r.tau_cmd) <= tmax).all()  # the law's output: within the limits
        share = r.metrics()["saturation_share"]
        want = np.mean(np.abs(r.internals["tau_demand"]) > tmax, axis=0)
        np.testing.assert_array_equal(share, want)
        assert share[0] == prop.metrics()["saturation_share"][0] > 0.05
        at_limit = np.abs(r.tau_applied[:, 0]) >= tmax[0] * (1 - 1e-12)
        assert at_limit.mean() == share[0]
        row = result_row(r, 3, sc)
        np.testing.assert_array_equal([row[f"saturation_share_{i + 1}"] for i in range(3)], share)
