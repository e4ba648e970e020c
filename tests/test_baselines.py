"""Tests of the baselines of section 4: NTSMC (eqs. 58-61), NFTSMC (62-64), GNTSMC (65-71).

Each law is checked by what it is built to do: with the exact model (M0 = M, h0 = the true
bias) the torque makes the sliding variable obey its designed reaching dynamics. The expected
values are the paper's formulas written out here, independent of ``tdsmc.controllers.common``.
Readings: docs/ambiguities.md items 10-14.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _helpers import rk4_hold
from tdsmc.controllers import GNTSMCParams, NFTSMCParams, NTSMCParams
from tdsmc.controllers import gntsmc as GN
from tdsmc.sim import simulate

PROPS = settings(derandomize=True, deadline=None, max_examples=60)


def spow_ref(x, a):
    x = float(x)
    return math.copysign(abs(x) ** a, x) if x != 0.0 else 0.0


def sign_ref(x):
    x = float(x)
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def kernel_call(ctrl, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, K=1e-3):
    """One sample of ``ctrl``'s compiled kernel (what make_step wraps), with its internals."""
    n = len(q)
    p = ctrl.pack(n, K, np.full(n, np.inf))
    tau = np.empty(n)
    io = np.zeros((max(len(ctrl.internals), 1), n))
    args = [np.asarray(v, dtype=np.float64) for v in (q, qd, q_ref, qd_ref, qdd_ref, M0, h0)]
    type(ctrl).kernel(p, state, float(t), *args, tau, io)
    return tau, io


spd3 = st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9).map(
    lambda a: np.asarray(a).reshape(3, 3) @ np.asarray(a).reshape(3, 3).T + 0.2 * np.eye(3)
)
vec3 = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.asarray)
# a per-joint error that is not too close to 0 (the laws are fine at 0; the identities are
# then trivially 0 = 0) -- plus exact zeros occasionally
err3 = st.lists(st.one_of(st.floats(-1.5, 1.5), st.just(0.0)), min_size=3, max_size=3).map(
    np.asarray
)


def _closed_loop_edd(tau, M, h, qdd_ref):
    """Exact model: M qdd + h = tau, so e'' = M^-1 (tau - h) - qdd_d."""
    return np.linalg.solve(M, tau - h) - qdd_ref


# ------------------------------------------------------------------------------------------
# 9. NTSMC / NFTSMC: s' = -(ds/de') (kappa1 sign s + kappa2 s) with the exact model
# ------------------------------------------------------------------------------------------

NT = NTSMCParams(H=(0.3, 0.5, 0.2), kappa1=(14.0, 9.0, 4.0), kappa2=(5.0, 2.0, 7.0))
NF = NFTSMCParams(
    K=(5.0, 3.0, 1.0), T=(0.3, 0.6, 0.2), kappa1=(14.0, 9.0, 4.0), kappa2=(5.0, 2.0, 7.0)
)


@PROPS
@given(M=spd3, h=vec3, e=err3, ed=err3, qdd_ref=vec3)
def test_ntsmc_sliding_dynamics(M, h, e, ed, qdd_ref):
    """Eqs. (58)-(61), per-joint gains differing (catches packing/indexing slips), 3-DOF with a
    coupled inertia: s' = d l/de e' + H rho |e'|^(rho-1) e'' equals
    -H rho |e'|^(rho-1) (kappa1 sign s + kappa2 s), rho = zeta1/zeta2 = 7/5 (|e'|^(2/5))."""
    rho = 7 / 5
    q_ref, qd_ref = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.4])
    tau, io = kernel_call(NT, NT.init(3), 0.7, q_ref + e, qd_ref + ed, q_ref, qd_ref, qdd_ref, M, h)
    edd = _closed_loop_edd(tau, M, h, qdd_ref)
    for i in range(3):
        H, k1, k2 = NT.H[i], NT.kappa1[i], NT.kappa2[i]
        s = (1 + e[i] ** 2) ** rho * math.atan(e[i]) + H * spow_ref(ed[i], rho)
        assert io[0, i] == pytest.approx(s, rel=1e-12, abs=1e-15)
        dl = (1 + e[i] ** 2) ** (rho - 1) * (1 + 2 * rho * e[i] * math.atan(e[i]))
        gain = H * rho * abs(ed[i]) ** (rho - 1)
        s_dot = dl * ed[i] + gain * edd[i]
        expected = -gain * (k1 * sign_ref(s) + k2 * s)
        scale = 1.0 + abs(dl * ed[i]) + abs(expected)
        assert s_dot == pytest.approx(expected, abs=1e-9 * scale * np.linalg.cond(M))


@PROPS
@given(M=spd3, h=vec3, e=err3, ed=err3, qdd_ref=vec3)
def test_nftsmc_sliding_dynamics(M, h, e, ed, qdd_ref):
    """Eqs. (62)-(64) with P carrying the factor h1 (ambiguity 10):
    s' = e' (1 + K h1 |e|^(h1-1)) + T h2 |e'|^(h2-1) e''
       = -T h2 |e'|^(h2-1) (kappa1 sign(s) + kappa2 s)."""
    h1, h2 = 1.61, 1.4
    q_ref, qd_ref = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.4])
    tau, io = kernel_call(NF, NF.init(3), 0.7, q_ref + e, qd_ref + ed, q_ref, qd_ref, qdd_ref, M, h)
    edd = _closed_loop_edd(tau, M, h, qdd_ref)
    for i in range(3):
        Kg, T, k1, k2 = NF.K[i], NF.T[i], NF.kappa1[i], NF.kappa2[i]
        s = e[i] + Kg * spow_ref(e[i], h1) + T * spow_ref(ed[i], h2)
        assert io[0, i] == pytest.approx(s, rel=1e-12, abs=1e-15)
        gain = T * h2 * abs(ed[i]) ** (h2 - 1)
        drift = ed[i] * (1 + Kg * h1 * abs(e[i]) ** (h1 - 1))
        s_dot = drift + gain * edd[i]
        expected = -gain * (k1 * sign_ref(s) + k2 * s)
        scale = 1.0 + abs(drift) + abs(expected)
        assert s_dot == pytest.approx(expected, abs=1e-9 * scale * np.linalg.cond(M))


def test_nftsmc_printed_p_misses_h1():
    """The printed eq. (64) (no factor h1) leaves e' K (h1 - 1) |e|^(h1-1) uncancelled in s'."""
    e, ed, J = 0.3, 0.5, 0.7
    res = {}
    for form in ("derived", "printed"):
        c = NFTSMCParams(p_form=form)
        tau, io = kernel_call(c, c.init(1), 0.0, [e], [ed], [0.0], [0.0], [0.0], [[J]], [0.0])
        s = io[0, 0]
        gain = 0.3 * 1.4 * ed**0.4
        s_dot = ed * (1 + 5 * 1.61 * e**0.61) + gain * tau[0] / J
        res[form] = s_dot + gain * (14 * sign_ref(s) + 5 * s)
    assert abs(res["derived"]) < 1e-12
    assert res["printed"] == pytest.approx(ed * 5 * 0.61 * e**0.61, rel=1e-9)


def _pendulum_run(ctrl, K, T, q0=0.2, J=0.5, mgl=2.0):
    """1-DOF pendulum J q'' + mgl sin q = tau with the exact model, q_d = 0.5 sin t; ZOH, RK4."""

    def acc(q, tau):
        return (tau - mgl * math.sin(q)) / J

    state = ctrl.init(1)
    q, qd = q0, 0.0
    s_hist = []
    for k in range(int(round(T / K))):
        t = k * K
        tau, io = kernel_call(
            ctrl,
            state,
            t,
            [q],
            [qd],
            [0.5 * math.sin(t)],
            [0.5 * math.cos(t)],
            [-0.5 * math.sin(t)],
            [[J]],
            [mgl * math.sin(q)],
            K=K,
        )
        s_hist.append(io[0, 0])
        q, qd = rk4_hold(q, qd, tau[0], acc, K)
    return np.asarray(s_hist)


@pytest.mark.parametrize("ctrl", [NTSMCParams(), NFTSMCParams()], ids=["ntsmc", "nftsmc"])
def test_reaching_phase_s_decreases(ctrl):
    """Closed loop on an exactly modelled pendulum: |s| decreases at every sample until s first
    changes sign (measured at 0.02 s (NTSMC), 0.08 s (NFTSMC)); from then on the sampled
    sign(s) switching keeps s in a band of width O(K) (measured 4.1e-3, 5.2e-3 at K = 1 ms,
    shrinking as |e'| does; test_controllers.py checks the band and its K-scaling)."""
    s = _pendulum_run(ctrl, 1e-3, 1.0)
    assert abs(s[0]) > 0.05
    k_cross = int(np.argmax(np.sign(s) != np.sign(s[0])))
    assert 0 < k_cross < 200
    assert np.all(np.diff(np.abs(s[:k_cross])) < 0)
    assert np.abs(s[k_cross:]).max() < 1e-2


# ------------------------------------------------------------------------------------------
# GNTSMC, eqs. (65)-(71)
# ------------------------------------------------------------------------------------------


def g_cubic_ref(t, g1, g2, tb):
    """Eq. (66) with ambiguity 11's coefficients."""
    if t > tb:
        return 0.0, 0.0
    c2, c3 = -(3 * g1 / tb**2 + 2 * g2 / tb), 2 * g1 / tb**3 + g2 / tb**2
    return g1 + g2 * t + c2 * t**2 + c3 * t**3, g2 + 2 * c2 * t + 3 * c3 * t**2


@PROPS
@given(g1=st.floats(-10, 10), g2=st.floats(-50, 50), tb=st.floats(0.01, 2.0))
def test_g_shape_boundary_conditions(g1, g2, tb):
    """Corrected eq. (66): g(0) = g1, g'(0) = g2, g(t_bar) = g'(t_bar) = 0, g = 0 after: s is
    C1 in time across t_bar. The printed coefficients give g(t_bar) = g2 (t_bar - 1) instead."""
    scale = abs(g1) / tb + abs(g2) + 1e-300
    assert GN.g_shape(0.0, g1, g2, tb, True) == pytest.approx(
        (g1, g2), rel=1e-12, abs=1e-12 * scale
    )
    g, gd = GN.g_shape(tb, g1, g2, tb, True)
    assert abs(g) <= 1e-12 * scale * tb and abs(gd) <= 1e-11 * scale
    assert GN.g_shape(tb * (1 + 1e-12), g1, g2, tb, True) == (0.0, 0.0)
    for t in (0.1 * tb, 0.5 * tb, 0.9 * tb):
        assert GN.g_shape(t, g1, g2, tb, True) == pytest.approx(
            g_cubic_ref(t, g1, g2, tb), rel=1e-9, abs=1e-11 * scale
        )
    g_pr, _ = GN.g_shape(tb, g1, g2, tb, False)
    assert g_pr == pytest.approx(g2 * (tb - 1.0), rel=1e-9, abs=1e-10 * scale)


def test_z2_schedule_eq68():
    tb, Xi = 0.05, 0.5
    assert GN.z2_schedule(0.0, tb, Xi) == (1.0, 0.0)
    assert GN.z2_schedule(tb, tb, Xi) == (1.0, 0.0)
    assert GN.z2_schedule(0.3, tb, Xi) == pytest.approx((1.25, 1.0))
    assert GN.z2_schedule(tb + Xi, tb, Xi) == pytest.approx((1.5, 1.0))
    assert GN.z2_schedule(2.0, tb, Xi) == (1.5, 0.0)


GNT = GNTSMCParams(
    rho1=(5.0, 3.0, 1.0),
    rho2=(0.1, 0.2, 0.05),
    kappa3_bar=(20.0, 10.0, 30.0),
    L=(5000.0, 2000.0, 800.0),
)


@PROPS
@given(
    M=spd3,
    h=vec3,
    e=err3,
    ed=st.lists(st.floats(0.01, 2.0), min_size=3, max_size=3).map(np.asarray),
    ed_sign=st.sampled_from([1.0, -1.0]),
    qdd_ref=vec3,
    g12=st.tuples(st.floats(-1, 1), st.floats(-5, 5)),
    integral=st.floats(-3, 3),
    t=st.sampled_from([0.02, 0.3, 1.0]),
)
def test_gntsmc_sliding_dynamics(M, h, e, ed, ed_sign, qdd_ref, g12, integral, t):
    """Eqs. (65)-(71) with the z1 factor in Pi (ambiguity 10), in the three phases of z2(t)
    (t <= t_bar with g != 0; the ramp with z2' = 1; after): with the exact model
    s' = e'(1 + z1 rho1 |e|^(z1-1)) + rho2 z2 |e'|^(z2-1) e'' + rho2 z2' [e']^z2 ln|e'| + g'
    equals -rho2 z2 |e'|^(z2-1) (kappa3 [s]^(1/2) + integral), kappa3 = kappa3_bar sqrt(L/2),
    and the integral advances by K kappa4 sign(s),
    kappa4 = 0.25 kappa3_bar z2 rho2 |e'|^(z2-1) sqrt(L/2) (eq. 71, ambiguity 13)."""
    K, n = 1e-3, 3
    ed = ed * ed_sign
    g1, g2 = g12
    state = GNT.init(n)
    state[GN.ST_INT * n : (GN.ST_INT + 1) * n] = integral
    state[GN.ST_G1 * n : (GN.ST_G1 + 1) * n] = g1
    state[GN.ST_G2 * n : (GN.ST_G2 + 1) * n] = g2
    state[3 * n] = 7.0  # not the first sample
    q_ref, qd_ref = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.4])
    tau, io = kernel_call(GNT, state, t, q_ref + e, qd_ref + ed, q_ref, qd_ref, qdd_ref, M, h, K=K)
    edd = _closed_loop_edd(tau, M, h, qdd_ref)
    tb, Xi = 0.05, 0.5
    z2 = 1.0 if t <= tb else min(1.0 + t - tb, 1.0 + Xi)
    z2d = 1.0 if tb < t <= tb + Xi else 0.0
    g, gd = g_cubic_ref(t, g1, g2, tb)
    for i in range(n):
        r1, r2, k3b, L = GNT.rho1[i], GNT.rho2[i], GNT.kappa3_bar[i], GNT.L[i]
        s = e[i] + r1 * spow_ref(e[i], 2.0) + r2 * spow_ref(ed[i], z2) + g
        assert io[0, i] == pytest.approx(s, rel=1e-9, abs=1e-12)
        assert io[1, i] == integral
        gain = r2 * z2 * abs(ed[i]) ** (z2 - 1)
        drift = (
            ed[i] * (1 + 2 * r1 * abs(e[i]))
            + r2 * z2d * spow_ref(ed[i], z2) * math.log(abs(ed[i]))
            + gd
        )
        s_dot = drift + gain * edd[i]
        zeta = math.sqrt(L / 2) if s != 0 else 0.0
        v = k3b * zeta * spow_ref(s, 0.5) + integral
        expected = -gain * v
        scale = 1.0 + abs(drift) + abs(expected)
        assert s_dot == pytest.approx(expected, abs=1e-9 * scale * np.linalg.cond(M))
        k4 = 0.25 * k3b * z2 * r2 * abs(ed[i]) ** (z2 - 1) * zeta
        assert state[GN.ST_INT * n + i] == pytest.approx(integral + K * k4 * sign_ref(s), rel=1e-12)


def test_gntsmc_printed_pi_breaks_sliding_dynamics():
    """Without z1 in Pi (eq. 70 as printed) e' (z1 - 1) rho1 |e|^(z1-1) is left in s'."""
    e, ed, J, t = 0.3, 0.5, 0.7, 1.0
    res = {}
    for form in ("derived", "printed"):
        c = GNTSMCParams(pi_form=form)
        state = c.init(1)
        state[3] = 5.0
        tau, io = kernel_call(c, state, t, [e], [ed], [0.0], [0.0], [0.0], [[J]], [0.0])
        s, z2 = io[0, 0], 1.5
        gain = 0.1 * z2 * ed ** (z2 - 1)
        s_dot = ed * (1 + 2 * 5 * e) + gain * tau[0] / J
        res[form] = s_dot + gain * (20 * math.sqrt(2500) * spow_ref(s, 0.5))
    assert abs(res["derived"]) < 1e-10
    assert res["printed"] == pytest.approx(ed * 5 * e, rel=1e-9)


# ------------------------------------------------------------------------------------------
# 8. GNTSMC's global sliding: s(0) = 0 (ambiguities 11, 12)
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("accel", ["zero", "reference"])
def test_gntsmc_first_sample_stores_eq67(accel):
    """g1, g2 are the negatives of the other terms of s(0) and s'(0) (eq. 67, ambiguity 11),
    with e''(0) = q''(0) - q_d''(0) and q''(0) = 0 ('zero', the robot at rest) or q_d''(0)."""
    n = 3
    e, ed = np.array([0.15, -0.08, 0.1]), np.array([-0.3, 0.2, 0.0])
    q_ref, qd_ref, qdd_ref = (
        np.array([0.0, 0.07, -0.03]),
        np.array([0.1, 0.0, 0.0]),
        np.array([-0.02, -0.06, -0.03]),
    )
    c = GNTSMCParams(initial_accel=accel)
    state = c.init(n)
    _, io = kernel_call(
        c, state, 0.0, q_ref + e, qd_ref + ed, q_ref, qd_ref, qdd_ref, np.eye(3), np.zeros(3)
    )
    edd0 = -qdd_ref if accel == "zero" else np.zeros(3)
    g1 = -(e + 5 * e * np.abs(e) + 0.1 * ed)
    g2 = -(ed + 2 * 5 * np.abs(e) * ed + 0.1 * edd0)
    assert state[GN.ST_G1 * n : (GN.ST_G1 + 1) * n] == pytest.approx(g1, rel=1e-12)
    assert state[GN.ST_G2 * n : (GN.ST_G2 + 1) * n] == pytest.approx(g2, rel=1e-12)
    assert np.all(np.abs(io[0]) < 1e-15)  # s(0) = 0


@pytest.fixture(scope="module")
def gntsmc_paper_runs():
    readings = (None, ("initial_accel", "reference"), ("g_form", "printed"))
    return {kw: simulate("paper", GNTSMCParams(**dict([kw] if kw else []))) for kw in readings}


def test_gntsmc_s_zero_at_first_sample_of_paper_run(gntsmc_paper_runs):
    """s(0) = 0 at the first sample of the paper scenario whatever the q''(0) reading (s(0)
    does not depend on it; g2, i.e. s'(0), does). The printed coefficients of eq. (67) (without
    the sign) leave s(0) = 2 (e + rho1 [e]^z1 + rho2 e') = O(0.1..0.5) instead."""
    for kw in (None, ("initial_accel", "reference")):
        r = gntsmc_paper_runs[kw]
        assert r.ok
        assert np.all(np.abs(r.internals["s"][0]) < 1e-12)
    s_printed = gntsmc_paper_runs[("g_form", "printed")].internals["s"][0]
    assert np.all(np.abs(s_printed) > 0.1)


def test_gntsmc_global_sliding_up_to_discretisation():
    """Exactly modelled pendulum: in continuous time s(t) = 0 from t = 0 on (s(0) = 0 and
    s' = -rho2 z2 |e'|^(z2-1) v with v = 0 at s = 0). The sampled loop leaves s at O(K^2) over
    the global phase [0, t_bar] (measured max |s| 2.9e-3, 7.1e-4 for K = 1e-3, 5e-4)."""
    peaks = [np.abs(_pendulum_run(GNTSMCParams(), K, 0.06)).max() for K in (1e-3, 5e-4)]
    assert peaks[0] < 5e-3
    assert peaks[0] / peaks[1] > 3.0
