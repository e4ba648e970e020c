"""The scheduled TDE gain with an online adaptive scale ``J_bar = beta_hat M0(q)``
(tdsmc.controllers.adaptive_scheduled, docs/adaptive.md section 7): with its rate zero it is
``scheduled_tde`` bit for bit; the projection keeps ``beta_hat`` in its interval whatever the
inputs; the interval is derived from the robot and checked on the true plant before the run;
what the law does (and does not) converge to; bad parameters refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tdsmc
from tdsmc import gains
from tdsmc.controllers import AdaptiveScheduledParams, ControllerError, ScheduledTDEParams
from tdsmc.controllers.adaptive_scheduled import beta_update
from tdsmc.reference import make_reference
from tdsmc.resolve import controller_for
from tdsmc.scenario import Scenario

ARRAYS = ("t", "q", "qd", "e", "tau_applied")


def test_with_rate_zero_it_is_scheduled_tde_bit_for_bit():
    """The paper's scenario: every array of the Result and every internal the two share."""
    sc = Scenario()
    a = tdsmc.simulate(sc, "scheduled_tde")
    ctrl = controller_for(sc, "adaptive_scheduled").model_copy(update={"beta_rate": 0.0})
    b = tdsmc.simulate(sc, ctrl)
    assert a.ok and b.ok
    for f in ARRAYS:
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)
    for k in a.internals:
        np.testing.assert_array_equal(b.internals[k], a.internals[k], err_msg=k)
    assert (b.internals["beta"] == 0.7).all()


def test_with_rate_zero_and_sensors_on_a_tree_it_is_scheduled_tde_bit_for_bit():
    sc = Scenario.for_robot("ur5", time__duration_s=1.0,
                            metrics__rmse_window_s=[0.2, 1.0]).with_overrides({
        "sensors.encoder_counts_per_rev": 2**20, "sensors.velocity_source": "finite_difference",
        "uncertainty.link_mass_scale": 1.1})  # fmt: skip
    a = tdsmc.simulate(sc, "scheduled_tde")
    b = tdsmc.simulate(sc, controller_for(sc, "adaptive_scheduled").model_copy(
        update={"beta_rate": 0.0}))  # fmt: skip
    for f in ARRAYS:
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)


_finite = st.floats(-1e300, 1e300, allow_nan=False)


@settings(max_examples=500, deadline=None)
@given(lo=st.floats(1e-3, 1.0), width=st.floats(0.0, 1.5), u=st.floats(0.0, 1.0),
       s_norm=st.one_of(st.floats(0.0, 1e300), st.just(math.inf), st.just(math.nan)),
       rate=st.floats(0.0, 1e6), layer=st.floats(1e-12, 1e3), leak=st.floats(0.0, 1e6),
       K=st.floats(1e-6, 1e-1))  # fmt: skip
def test_the_projection_keeps_beta_in_its_interval(lo, width, u, s_norm, rate, layer, leak, K):
    """Whatever ``||S||`` (huge, inf, NaN) and rates (a step far beyond the interval), the
    updated ``beta_hat`` is finite and in ``[beta_min, beta_max]``."""
    hi = lo + width
    beta = lo + u * width
    beta0 = lo + 0.5 * width
    b = beta_update(beta, s_norm, beta0, rate, layer, leak, lo, hi, K)
    assert math.isfinite(b) and lo <= b <= hi


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(1e-4, 0.05))
def test_the_kernel_keeps_beta_in_its_interval_under_random_measurements(seed, scale):
    """The whole law driven from plain Python with random measurements and a random coupled
    ``M0``: the recorded ``beta`` stays in the interval at every sample."""
    rng = np.random.default_rng(seed)
    ctrl = AdaptiveScheduledParams(beta_max=1.2, beta_rate=50.0, beta_layer=1e-3)
    ref = make_reference(Scenario())
    state = ctrl.init(3)
    a = rng.normal(size=(3, 3))
    M0 = a @ a.T + 0.5 * np.eye(3)
    betas = []
    for k in range(60):
        q = ref.q[k] + scale * rng.normal(size=3)
        qd = ref.qd[k] + scale * rng.normal(size=3)
        _, state = ctrl.step(state, ref.t[k], q, qd, (ref.q[k], ref.qd[k], ref.qdd[k]),
                             tau_max=np.full(3, 1e9), M0=M0, h0=np.zeros(3))  # fmt: skip
        betas.append(state[-1])
    betas = np.array(betas)
    assert np.isfinite(betas).all() and (betas >= 0.7).all() and (betas <= 1.2).all()
    assert betas.max() > 0.7  # the random errors are outside the layer: it did adapt


def test_it_does_not_adapt_while_a_torque_is_at_its_limit():
    """Conditional adaptation: with every sample saturated (a 0.01 N·m limit) ``beta_hat``
    stays where it is however far ``||S||`` is outside the layer; with the limits far away the
    same samples move it."""
    ctrl = AdaptiveScheduledParams(beta_max=1.2, beta_rate=50.0, beta_layer=1e-3)
    ref = make_reference(Scenario())
    M0 = np.diag([1.0, 1.0, 0.5])
    for tau_max, moved in ((0.01, False), (1e9, True)):
        state = ctrl.init(3)
        for k in range(20):
            q = ref.q[k] + 0.05
            _, state = ctrl.step(state, ref.t[k], q, ref.qd[k], (ref.q[k], ref.qd[k], ref.qdd[k]),
                                 tau_max=np.full(3, tau_max), M0=M0, h0=np.zeros(3))  # fmt: skip
        assert bool(state[-1] > 0.7) == moved


def test_outside_the_layer_it_grows_to_its_bound_inside_it_leaks_back():
    """The law's two regimes, exactly (it does not identify the plant's beta: it moves up while
    ``||S||`` is outside the layer, whatever the plant, and back to ``beta`` inside)."""
    K, lo, hi, b0 = 1e-3, 0.7, 1.176, 0.7
    b = b0
    path = []
    for _ in range(2000):  # ||S|| = 2 layers: beta' = rate (2 - 1) = 1/s
        b = beta_update(b, 0.2, b0, 1.0, 0.1, 1.0, lo, hi, K)
        path.append(b)
    path = np.array(path)
    assert (np.diff(path) >= 0).all()
    assert path[99] == pytest.approx(0.8, rel=1e-9)  # 100 samples at 1/s
    assert path[-1] == hi
    for k in range(1, 3001):  # inside: beta - b0 = (1 - K leak)^k (hi - b0)
        b = beta_update(b, 0.05, b0, 1.0, 0.1, 1.0, lo, hi, K)
        if k in (1000, 3000):
            assert b - b0 == pytest.approx((1 - K) ** k * (hi - b0), rel=1e-9)


def test_in_a_run_it_rises_during_the_transient_and_returns_to_the_schedule():
    """The paper's scenario: the initial offset puts ``||S||`` outside the default layer, so
    ``beta_hat`` rises above 0.7 on the samples where no torque is at its limit (the start-up
    saturates: measured peak 0.705; 1.05 when it also adapted at the limits), not above its
    bound, and leaks back once the error is in the layer; the interval is the robot's
    (``1 / inertia_scale`` at ratio 1)."""
    sc = Scenario()
    ctrl = controller_for(sc, "adaptive_scheduled")
    assert ctrl.bounds() == (0.7, 1.176)
    r = tdsmc.simulate(sc, ctrl)
    be = r.internals["beta"]
    assert r.ok and be.shape == r.q.shape and (be == be[:, :1]).all()
    assert 0.7 < be.max() <= 1.176
    assert be[-1, 0] == pytest.approx(0.7, abs=1e-6)


def test_the_interval_is_derived_from_the_robot():
    """``beta_max = ratio / lambda_max(M_d^-1 M0)``: with ``M0 = s M_d``, ``ratio / s``; rounded
    down to 4 digits; never below beta; the condition of the interval on ``M_d``."""
    rng = np.random.default_rng(1)
    Ms = []
    for _ in range(4):
        a = rng.normal(size=(3, 3))
        Ms.append(a @ a.T + np.eye(3))
    Ms = np.array(Ms)
    hi, worst = gains.scheduled_bounds(Ms, 0.85 * Ms, 0.7, 1.0)
    assert hi == 1.176 and worst == pytest.approx(max(abs(1 - 0.85 * 0.7), abs(1 - 0.85 * hi)))
    assert gains.scheduled_bounds(Ms, 2.0 * Ms, 0.7, 1.0)[0] == 0.7


def test_an_interval_that_breaks_the_condition_on_the_true_plant_is_refused_before_the_run():
    sc = Scenario().with_overrides({"uncertainty.inertia_scale": 1.2})
    with pytest.raises(ControllerError) as exc:
        tdsmc.simulate(sc, AdaptiveScheduledParams(beta_max=1.9))
    msg = str(exc.value)
    assert "AdaptiveScheduledParams.beta_max (the adaptive beta's interval): got 1.9" in msg
    ok = controller_for(sc, AdaptiveScheduledParams())  # the robot's interval: 1 / 1.2
    assert ok.bounds() == (0.7, 0.8333)


def test_a_robot_whose_interval_ends_below_beta_is_refused_not_silently_frozen():
    """With the nominal model 2.5 times the robot as described, ``beta_max M0 <= M`` needs
    ``beta_max <= 0.4`` < beta = 0.7: beta_hat could never move, so the run is refused before
    it starts (it would be scheduled_tde under another name); given explicitly, or with the
    adaptation off, it runs."""
    sc = Scenario().with_overrides({"uncertainty.inertia_scale": 2.5, "time.duration_s": 0.2,
                                    "metrics.rmse_window_s": [0.1, 0.2]})  # fmt: skip
    with pytest.raises(ControllerError) as exc:
        controller_for(sc, AdaptiveScheduledParams())
    msg = str(exc.value)
    assert msg.startswith("AdaptiveScheduledParams.beta_max: got none from the robot above beta = 0.7")
    assert "beta_max <= 0.3999" in msg and "inertia_scale = 2.5" in msg and "beta_rate = 0" in msg
    assert controller_for(sc, AdaptiveScheduledParams(beta=0.35)).bounds() == (0.35, pytest.approx(0.3999))
    assert controller_for(sc, AdaptiveScheduledParams(beta_rate=0.0)).bounds() == (0.7, 0.7)
    assert controller_for(sc, AdaptiveScheduledParams(beta_max=0.75)).bounds() == (0.7, 0.75)


@pytest.mark.parametrize("field, bad", [
    ("beta_rate", -1.0), ("beta_rate", math.nan), ("beta_layer", 0.0), ("beta_layer", -1e-3),
    ("beta_leak", -0.5), ("beta_max_ratio", 2.0), ("beta_max_ratio", 0.0), ("beta_max", 0.5),
    ("beta_min", 0.9), ("beta_max", math.inf),
])  # fmt: skip
def test_a_bad_parameter_is_refused_with_its_name(field, bad):
    with pytest.raises(ControllerError, match=field if "beta_m" not in field else "beta"):
        AdaptiveScheduledParams(**{field: bad})


def test_it_is_registered_with_a_search_space_and_the_schedules_gains():
    ctrl = tdsmc.controllers.resolve("adaptive_scheduled")
    assert isinstance(ctrl, ScheduledTDEParams) and ctrl.beta == 0.7
    names = [d.name for d in type(ctrl).search_space.dims]
    assert {"beta", "beta_rate", "beta_layer", "beta_leak"} <= set(names)
    assert gains.TORQUE_GAINS["adaptive_scheduled"] == gains.TORQUE_GAINS["scheduled_tde"]


def test_the_overview_figure_plots_beta(tmp_path):
    from tdsmc.report.figures import overview_figure, save_figure

    sc = Scenario().with_overrides({"time.duration_s": 0.5, "metrics.rmse_window_s": [0.1, 0.5]})
    r = tdsmc.simulate(sc, "adaptive_scheduled")
    fig = overview_figure(r)
    titles = [ax.get_title() for ax in fig.axes]
    assert any("adaptive TDE scale" in t for t in titles)
    save_figure(fig, tmp_path / "o.png")
