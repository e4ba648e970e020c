"""``adaptive_scheduled`` (docs/adaptive.md, section 7) pinned against the law written out
independently from the documented equations:

    beta_hat' =  gamma (||S||_inf / epsilon - 1)      if ||S||_inf > epsilon   (grows outside)
    beta_hat' = -sigma (beta_hat - beta)             if ||S||_inf <= epsilon  (leaks inside)
    beta_hat_(k+1) = Proj_[beta_min, beta_max]( beta_hat_k + K beta_hat'_k ),
    a non-finite step refused (beta_hat kept), frozen while a torque is at its limit.

The update function and the kernel are called as plain Python (``py_func``) on hand-chosen
inputs, so the file is fast with the JIT on and under scripts/mutate.py; the packed layout is
checked with a distinct value in every slot (a wrong offset reads a neighbour); the validators
on both sides of each bound; the search space's ranges and log flags.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tdsmc.controllers import AdaptiveScheduledParams, ControllerError, ScheduledTDEParams
from tdsmc.controllers import adaptive_scheduled as AS
from tdsmc.controllers.proposed import N_SCALAR, N_VEC
from test_pinned_controllers import down, py, up  # noqa: E402  (the helpers of the other controllers' pins)


def r_update(beta_hat, s_norm, beta0, gamma, eps, sigma, lo, hi, K):
    """Section 7's law, transcribed (not from the kernel)."""
    if s_norm > eps:
        rate = gamma * (s_norm / eps - 1.0)
    else:
        rate = -sigma * (beta_hat - beta0)
    nxt = beta_hat + K * rate
    if math.isnan(nxt) or math.isinf(nxt):
        nxt = beta_hat
    return float(np.clip(nxt, lo, hi))


update = py(AS.beta_update)


# ------------------------------------------------------------------ the update, one step


def test_growth_outside_the_layer_is_the_documented_step():
    # ||S|| = 3 layers: beta' = 2 (3 - 1) = 4/s, one step of 1e-3 s: + 4e-3
    assert update(0.8, 0.3, 0.7, 2.0, 0.1, 1.0, 0.5, 1.5, 1e-3) == pytest.approx(0.804, rel=1e-13)
    for args in [(0.8, 0.3, 0.7, 2.0, 0.1, 1.0, 0.5, 1.5, 1e-3),
                 (0.61, 0.05, 0.6, 7.0, 0.02, 3.0, 0.6, 0.9, 4e-3),
                 (1.0, 2.5e-3, 1.1, 0.5, 1e-3, 9.0, 0.2, 1.9, 0.25)]:  # fmt: skip
        assert update(*args) == pytest.approx(r_update(*args), rel=1e-13), args


def test_leak_inside_the_layer_is_the_documented_step():
    # beta' = -5 (0.9 - 0.7) = -1/s, one step of 2e-3 s: - 2e-3
    assert update(0.9, 0.05, 0.7, 2.0, 0.1, 5.0, 0.5, 1.5, 2e-3) == pytest.approx(0.898, rel=1e-13)
    # on the layer itself (||S|| = epsilon) it leaks: the growth is for ||S|| > epsilon only
    assert update(0.9, 0.1, 0.7, 2.0, 0.1, 5.0, 0.5, 1.5, 2e-3) == pytest.approx(0.898, rel=1e-13)
    # one ulp outside it grows (beta_hat at beta: no leak; tiny, so the step shows)
    assert update(1e-18, 0.1, 1e-18, 2.0, 0.1, 5.0, 1e-20, 1.5, 2e-3) == 1e-18
    assert update(1e-18, up(0.1), 1e-18, 2.0, 0.1, 5.0, 1e-20, 1.5, 2e-3) > 1e-18
    # below beta it leaks up
    assert update(0.6, 0.0, 0.7, 2.0, 0.1, 5.0, 0.5, 1.5, 2e-3) == pytest.approx(0.601, rel=1e-13)


def test_the_step_is_projected_onto_the_interval():
    # growth past beta_max, leak overshooting past beta_min (K sigma = 2)
    assert update(0.89, 1.0, 0.8, 3.0, 0.1, 1.0, 0.75, 0.9, 1e-3) == 0.9
    assert update(0.9, 0.0, 0.8, 3.0, 0.1, 1000.0, 0.75, 0.9, 2e-3) == 0.75
    assert r_update(0.9, 0.0, 0.8, 3.0, 0.1, 1000.0, 0.75, 0.9, 2e-3) == 0.75


def test_a_non_finite_step_is_refused_and_beta_hat_kept():
    # ||S|| = inf, and a finite ||S|| whose ratio to the layer overflows: the step is inf
    assert update(0.8, math.inf, 0.7, 2.0, 0.1, 1.0, 0.5, 1.5, 1e-3) == 0.8
    assert update(0.8, 1e308, 0.7, 2.0, 1e-10, 1.0, 0.5, 1.5, 1e-3) == 0.8
    # an infinite leak at beta_hat = beta: inf * 0 = nan
    assert update(0.7, 0.0, 0.7, 2.0, 0.1, math.inf, 0.5, 1.5, 1e-3) == 0.7
    # a NaN ||S|| is not outside the layer: it leaks (finite)
    assert update(0.9, math.nan, 0.7, 2.0, 0.1, 5.0, 0.5, 1.5, 2e-3) == pytest.approx(0.898)
    # kept, then projected: a beta_hat outside the interval comes back to it
    assert update(2.0, math.inf, 0.7, 2.0, 0.1, 1.0, 0.5, 1.5, 1e-3) == 1.5


# ------------------------------------------------------------------ the packed layout


def _ctrl(**kw):
    base = dict(beta=0.8, beta_min=0.75, beta_max=0.9, beta_rate=3.0, beta_layer=0.02,
                beta_leak=5.0)  # fmt: skip
    base.update(kw)
    return AdaptiveScheduledParams(**base)


def test_pack_layout_has_a_distinct_value_in_each_slot():
    n, K = 3, 2e-3
    p = _ctrl().pack(n, K, np.array([50.0, 60.0, 70.0]))
    o = N_VEC * n + N_SCALAR
    assert p.shape == (o + 1 + 5,)
    assert p[o] == 0.8  # beta, after scheduled_tde's layout
    np.testing.assert_array_equal(p[o + 1 :], [3.0, 0.02, 5.0, 0.75, 0.9])
    np.testing.assert_array_equal(
        p[: o + 1], ScheduledTDEParams(beta=0.8).pack(n, K, np.array([50.0, 60.0, 70.0]))
    )
    assert (AS.B_RATE, AS.B_LAYER, AS.B_LEAK, AS.B_MIN, AS.B_MAX, AS.N_BSCALAR) == (
        0,
        1,
        2,
        3,
        4,
        5,
    )
    # bounds left as None are beta
    assert AdaptiveScheduledParams(beta=0.8).bounds() == (0.8, 0.8)
    assert AdaptiveScheduledParams(beta=0.8, beta_max=1.1).bounds() == (0.8, 1.1)
    assert AdaptiveScheduledParams(beta=0.8, beta_min=0.6, beta_max=1.1).bounds() == (0.6, 1.1)


def test_state_holds_beta_hat_last():
    ctrl = _ctrl()
    st = ctrl.init(3)
    assert st.shape == (ctrl.state_size(3),) and ctrl.state_size(3) == 6 * 3 + 1 + 6 * 3 + 1
    assert st[-1] == 0.8 and not st[:-1].any()


def test_pack_warns_without_beta_max_only_when_the_law_adapts():
    with pytest.warns(UserWarning, match="beta_max not given"):
        AdaptiveScheduledParams().pack(3, 1e-3, 10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        AdaptiveScheduledParams(beta_rate=0.0).pack(3, 1e-3, 10.0)
        AdaptiveScheduledParams(beta_max=1.1).pack(3, 1e-3, 10.0)


# ------------------------------------------------------------------ the kernel


Q = np.array([0.31, -0.52, 0.23])
QD = np.array([0.4, -0.9, 0.1])
QR, QDR, QDDR = np.array([0.3, -0.5, 0.2]), np.array([0.2, 0.1, -0.3]), np.array([1.0, -1.0, 0.5])
M0 = np.array([[1.2, 0.1, 0.0], [0.1, 0.8, 0.05], [0.0, 0.05, 0.4]])


def _run(ctrl, beta_hat, tau_max=1e9, K=2e-3):
    n = 3
    p = ctrl.pack(n, K, np.full(n, tau_max))
    st = ctrl.init(n)
    st[-1] = beta_hat
    tau, io = np.zeros(n), np.zeros((len(ctrl.internals), n))
    py(AS.adaptive_scheduled_kernel)(p, st, 0.0, Q, QD, QR, QDR, QDDR, M0, np.zeros(n), tau, io)
    return st, io, tau


def _s_norm():
    _, io, _ = _run(_ctrl(beta_rate=0.0), 0.8)
    return float(np.abs(io[0]).max())


@pytest.mark.parametrize("case", ["grow", "grow_to_max", "leak", "leak_to_min"])
def test_kernel_updates_beta_hat_by_the_law_with_its_packed_parameters(case):
    """Distinct rate, layer, leak, bounds and K: a wrong offset reads another slot."""
    K = 2e-3
    s = _s_norm()
    assert s > 0.0
    layer, leak, bh = {
        "grow": (s / 1.5, 5.0, 0.8),  # + K 3 (1.5 - 1) = + 3e-3
        "grow_to_max": (s / 1.5, 5.0, 0.899),
        "leak": (2.0 * s, 5.0, 0.85),  # - K 5 (0.05) = - 5e-4
        "leak_to_min": (2.0 * s, 1000.0, 0.9),  # K sigma = 2: overshoots below beta_min
    }[case]
    ctrl = _ctrl(beta_layer=layer, beta_leak=leak)
    st, io, tau = _run(ctrl, bh, K=K)
    S = io[0]
    assert float(np.abs(S).max()) == s
    assert (io[4] == bh).all()  # the value used at this sample, on every joint
    assert (np.abs(tau) < 1e9).all()
    want = r_update(bh, s, 0.8, 3.0, layer, leak, 0.75, 0.9, K)
    assert st[-1] == pytest.approx(want, rel=1e-13, abs=0.0)
    expect = {"grow": 0.803, "grow_to_max": 0.9, "leak": 0.8495, "leak_to_min": 0.75}[case]
    assert st[-1] == pytest.approx(expect, rel=1e-12)


def test_kernel_uses_the_largest_sliding_magnitude_over_the_joints():
    s = _s_norm()
    _, io, _ = _run(_ctrl(beta_rate=0.0), 0.8)
    mags = np.abs(io[0])
    assert np.count_nonzero(mags == s) == 1 and int(np.argmax(mags)) != 0  # not the first joint
    # a layer just below the largest |S| grows, at it leaks
    grow, _, _ = _run(_ctrl(beta_layer=s * (1.0 - 1e-6)), 0.8)
    leak, _, _ = _run(_ctrl(beta_layer=s), 0.85)
    assert grow[-1] > 0.8 and leak[-1] == pytest.approx(r_update(0.85, s, 0.8, 3.0, s, 5.0,
                                                                 0.75, 0.9, 2e-3))  # fmt: skip


def test_kernel_is_frozen_at_a_torque_limit_and_with_rate_zero():
    st, _, tau = _run(_ctrl(beta_layer=1e-6), 0.82, tau_max=1e-3)
    assert (np.abs(tau) <= 1e-3).all() and st[-1] == 0.82
    st, _, _ = _run(_ctrl(beta_layer=1e-6, beta_rate=0.0), 0.82)
    assert st[-1] == 0.82
    # rate 0 skips the update altogether: no leak inside the layer either (scheduled_tde)
    st, _, _ = _run(_ctrl(beta_layer=10.0, beta_rate=0.0, beta_leak=50.0), 0.85)
    assert st[-1] == 0.85
    st, _, _ = _run(_ctrl(beta_layer=10.0, beta_leak=50.0), 0.85)
    assert st[-1] == pytest.approx(0.85 - 2e-3 * 50.0 * 0.05, rel=1e-13)
    st, _, _ = _run(_ctrl(beta_layer=1e-6), 0.82)
    assert st[-1] == 0.9


# ------------------------------------------------------------------ validators, both sides


def _refused(**kw):
    try:
        AdaptiveScheduledParams(**kw)
    except ControllerError as e:
        return str(e)
    return None


def test_validators_on_both_sides_of_each_bound():
    for f in ("beta_rate", "beta_leak"):  # >= 0
        assert _refused(**{f: 0.0}) is None
        assert f in _refused(**{f: -5e-324})
        assert f in _refused(**{f: math.inf})
    assert _refused(beta_layer=5e-324) is None
    assert "beta_layer" in _refused(beta_layer=0.0)
    for r in (5e-324, 1.0, down(2.0)):
        assert _refused(beta_max_ratio=r) is None
    for r in (0.0, 2.0):
        assert "beta_max_ratio" in _refused(beta_max_ratio=r)
    # beta_min <= beta <= beta_max, equal ends allowed
    assert _refused(beta=0.8, beta_min=0.8, beta_max=0.8) is None
    assert "beta_min: got " in _refused(beta=0.8, beta_min=up(0.8))
    assert "beta_max: got " in _refused(beta=0.8, beta_max=down(0.8))
    assert "> beta_max = 0.8" in _refused(beta=0.8, beta_min=up(0.8), beta_max=0.8)
    assert _refused(beta=0.8, beta_min=down(0.8), beta_max=up(0.8)) is None


# ------------------------------------------------------------------ the search space


def test_search_space_is_scheduled_tde_s_plus_the_three_rates():
    space = AdaptiveScheduledParams.search_space
    base = ScheduledTDEParams.search_space
    assert space.dims[: len(base.dims)] == base.dims
    tail = [(d["name"], d["kind"], d["low"], d["high"]) for d in space.describe()[len(base.dims) :]]
    assert tail == [("beta_rate", "log-uniform", 0.01, 100.0),
                    ("beta_layer", "log-uniform", 1e-4, 1.0),
                    ("beta_leak", "log-uniform", 0.01, 100.0)]  # fmt: skip
    assert space.not_tuned.startswith(base.not_tuned)
    assert space.not_tuned.endswith(
        "; beta_min, beta_max (the robot's interval, from beta_max_ratio)"
    )
