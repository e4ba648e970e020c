"""Tests of the proposed controller (paper section 3): surface term, Psi, TDE, auxiliary system.

Every expected value here is computed from the paper's formulas written out again in this file
(``*_ref`` helpers below), not from ``tdsmc.controllers.common``, so a wrong sign or exponent in
the compiled kernels shows up as a mismatch. Readings: ``docs/ambiguities.md``
(items 1, 2, 5, 6, 9).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tdsmc.controllers import ProposedParams
from tdsmc.controllers import proposed as PR
from tdsmc.fixedtime import MT3

PROPS = settings(derandomize=True, deadline=None, max_examples=60)
TABLE1 = ProposedParams()  # the paper's Table 1
#: (m5, m6, l5, l6, a2, r2, h2) of Table 1
SURF = (5.0, 5.0, 1.25, 0.8, 0.4, 5.0, 2.0)


# ------------------------------------------------------------------------------------------
# the paper's formulas, written out independently of the package
# ------------------------------------------------------------------------------------------


def spow_ref(x: float, a: float) -> float:
    """[x]^a = |x|^a sign(x) (section 2.1)."""
    x = float(x)
    return math.copysign(abs(x) ** a, x) if x != 0.0 else 0.0


def sign_ref(x: float) -> float:
    x = float(x)
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def P_ref(x, a, r, h):
    """P(x) = a + (1 - a) / (1 + r |x|^h) (Theorem 1)."""
    return a + (1.0 - a) / (1.0 + r * abs(x) ** h)


def dP_ref(x, a, r, h):
    """dP/dx from the P-dot printed after eq. (51), per unit x-dot."""
    return (a - 1.0) * r * h * abs(x) ** (h - 1) * sign_ref(x) / (1.0 + r * abs(x) ** h) ** 2


def exps_ref(x, l_up, l_down):
    """n_up = l_up^sign(|x|-1), n_down = l_down^sign(1-|x|) (eqs. 31, 47, 52)."""
    return l_up ** sign_ref(abs(x) - 1.0), l_down ** sign_ref(1.0 - abs(x))


def ft_ref(x, m_up, m_down, l_up, l_down, a, r, h):
    """P(x)^-1 (m_up [x]^n_up + m_down [x]^n_down), Theorem 1's term (eqs. 5, 31, 52)."""
    n1, n2 = exps_ref(x, l_up, l_down)
    return (m_up * spow_ref(x, n1) + m_down * spow_ref(x, n2)) / P_ref(x, a, r, h)


def eps_ref(m5, m6, l5, l6, chi):
    """eps5, eps6 of eq. (47) with the |phi1| < 1 exponents n5 = 1/l5, n6 = l6 (item 6)."""
    n5, n6 = 1.0 / l5, l6
    eps5 = m5 * (2 - n5) * chi ** (n5 - 1) + m6 * (2 - n6) * chi ** (n6 - 1)
    eps6 = m5 * (n5 - 1) * chi ** (n5 - 2) + m6 * (n6 - 1) * chi ** (n6 - 2)
    return eps5, eps6


def g_ref(x, chi, m5=5.0, m6=5.0, l5=1.25, l6=0.8, a2=0.4, r2=5.0, h2=2.0):
    """The surface's nonlinear term g = P^-1(phi1) f(phi1) of eq. (47) (both branches)."""
    if abs(x) > chi:
        return ft_ref(x, m5, m6, l5, l6, a2, r2, h2)
    eps5, eps6 = eps_ref(m5, m6, l5, l6, chi)
    return (eps5 * x + eps6 * spow_ref(x, 2.0)) / P_ref(x, a2, r2, h2)


def dg_ref(x, chi, m5=5.0, m6=5.0, l5=1.25, l6=0.8, a2=0.4, r2=5.0, h2=2.0):
    """d g / d phi1 = f'/P - f P'/P^2 (the exact derivative, ambiguity 5)."""
    P, dP = P_ref(x, a2, r2, h2), dP_ref(x, a2, r2, h2)
    ax = abs(x)
    if ax > chi:
        n5, n6 = exps_ref(x, l5, l6)
        f = m5 * spow_ref(x, n5) + m6 * spow_ref(x, n6)
        df = m5 * n5 * ax ** (n5 - 1) + m6 * n6 * ax ** (n6 - 1)
    else:
        eps5, eps6 = eps_ref(m5, m6, l5, l6, chi)
        f = eps5 * x + eps6 * spow_ref(x, 2.0)
        df = eps5 + 2 * eps6 * ax
    return df / P - f * dP / P**2


def surf(x, chi, m5=5.0, m6=5.0, l5=1.25, l6=0.8, a2=0.4, r2=5.0, h2=2.0):
    """The package's surface_term with its own near-zero coefficients: (g, dg, dg_printed)."""
    eps5, eps6 = PR.near_zero_coefficients(m5, m6, l5, l6, chi)
    return PR.surface_term(float(x), m5, m6, l5, l6, a2, r2, float(h2), chi, eps5, eps6)


def rel(a, b):
    return abs(a - b) / max(abs(a), abs(b))


class KernelStep:
    """Calls the compiled proposed kernel (what ``make_step`` wraps) and returns its internals.

    ``make_step``/``step`` return only ``(tau, state)``; tests that need S, gamma, W_hat, Psi
    call the same kernel with the same packed parameters (test_controllers.py checks that
    ``make_step`` and this agree bit for bit).
    """

    def __init__(self, ctrl: ProposedParams, n: int, K: float, tau_max=np.inf):
        self.p = ctrl.pack(n, K, np.broadcast_to(np.asarray(tau_max, float), (n,)).copy())
        self.n = n
        self.tau = np.empty(n)
        self.io = np.zeros((4, n))
        self._M0 = np.zeros((n, n))
        self._h0 = np.zeros(n)

    def __call__(self, state, t, q, qd, q_ref, qd_ref, qdd_ref):
        a = [
            np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (q, qd, q_ref, qd_ref, qdd_ref)
        ]
        PR.proposed_kernel(self.p, state, float(t), *a, self._M0, self._h0, self.tau, self.io)
        S, gamma, w_hat, psi = self.io
        return self.tau.copy(), S.copy(), gamma.copy(), w_hat.copy(), psi.copy()


# ------------------------------------------------------------------------------------------
# 1. the surface term g(phi1) = P^-1(phi1) f(phi1) (eq. 47)
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("chi", [1e-5, 0.05])
@pytest.mark.parametrize(
    "x", [2.0, 1.0 + 1e-3, 1.0 - 1e-3, 0.3, 0.051, 1e-3, 2e-5, 0.9e-5, 1e-7, 0.0]
)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_surface_term_matches_paper_formula(chi, x, sign):
    """g and dg/dphi1 against eq. (47) written out (|phi1| > 1, chi < |phi1| < 1, inside chi)."""
    x = sign * x
    g, dg, _ = surf(x, chi)
    assert g == pytest.approx(g_ref(x, chi), rel=1e-12, abs=1e-300)
    assert dg == pytest.approx(dg_ref(x, chi), rel=1e-12)
    # g is odd and dg even in phi1 (f odd, P even): a sign slip in either branch breaks this
    g_m, dg_m, _ = surf(-x, chi)
    assert g_m == -g
    assert dg_m == dg


def test_near_zero_coefficients_are_eq47_with_inner_exponents():
    for chi in (1e-5, 0.05, 0.3):
        assert PR.near_zero_coefficients(*SURF[:4], chi) == pytest.approx(
            eps_ref(*SURF[:4], chi), rel=1e-14
        )


def _jumps_at(x0, chi, d, **kw):
    """Relative jumps of g and dg between x0 (1 - d) and x0 (1 + d)."""
    g_in, dg_in, _ = surf(x0 * (1.0 - d), chi, **kw)
    g_out, dg_out, _ = surf(x0 * (1.0 + d), chi, **kw)
    return rel(g_in, g_out), rel(dg_in, dg_out)


@pytest.mark.parametrize("chi", [1e-5, 0.05])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_surface_term_value_and_slope_continuous_at_chi(chi, sign):
    # across a gap 2 d chi a smooth function changes by O(d) relative (measured ~1.6 d for the
    # value, ~0.7 d for the slope); a mismatched branch changes it by O(1).
    for d in (1e-6, 1e-9):
        jg, jdg = _jumps_at(sign * chi, chi, d)
        assert jg < 10 * d
        assert jdg < 10 * d


def test_continuity_check_has_teeth():
    """With eps from the |phi1| > 1 exponents (n5 = l5, n6 = 1/l6) the branches do not meet:
    item 6's choice is what makes them continuous, and the check above detects the difference."""
    m5, m6, l5, l6, a2, r2, h2 = SURF
    chi = 0.05
    n5, n6 = l5, 1.0 / l6
    eps5 = m5 * (2 - n5) * chi ** (n5 - 1) + m6 * (2 - n6) * chi ** (n6 - 1)
    eps6 = m5 * (n5 - 1) * chi ** (n5 - 2) + m6 * (n6 - 1) * chi ** (n6 - 2)
    g_in = PR.surface_term(chi, m5, m6, l5, l6, a2, r2, h2, chi, eps5, eps6)[0]
    g_out = PR.surface_term(chi * (1 + 1e-9), m5, m6, l5, l6, a2, r2, h2, chi, eps5, eps6)[0]
    assert rel(g_in, g_out) > 0.1


@pytest.mark.parametrize("chi", [1e-5, 0.05])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_surface_term_continuous_at_one(chi, sign):
    """At |phi1| = 1 the exponents switch (n5: 1/l5 -> l5, n6: l6 -> 1/l6); every power of 1 is
    1, so g is continuous there. Its slope is not (m5 n5 + m6 n6 jumps): Psi jumps at |e| = 1
    by design of eq. (47)."""
    for d in (1e-6, 1e-9):
        jg, _ = _jumps_at(sign * 1.0, chi, d)
        assert jg < 10 * d
    g1, _, _ = surf(sign, chi)
    assert g1 == pytest.approx(sign * 10.0 / P_ref(1.0, 0.4, 5.0, 2), rel=1e-14)
    _, jdg = _jumps_at(sign * 1.0, chi, 1e-9)
    assert jdg > 0.1  # the documented slope jump


@PROPS
@given(
    chi=st.floats(-6, math.log10(0.5)).map(lambda e: 10.0**e),
    m5=st.floats(0.1, 20.0),
    m6=st.floats(0.1, 20.0),
    l5=st.floats(1.01, 3.0),
    l6=st.floats(0.51, 0.99),
    a2=st.floats(0.01, 0.99),
    r2=st.floats(0.1, 200.0),
    h2=st.sampled_from([2, 4, 6, 8]),
    sign=st.sampled_from([1.0, -1.0]),
)
def test_surface_term_c1_at_chi_random_parameters(chi, m5, m6, l5, l6, a2, r2, h2, sign):
    kw = dict(m5=m5, m6=m6, l5=l5, l6=l6, a2=a2, r2=r2, h2=h2)
    d = 1e-10
    jg, jdg = _jumps_at(sign * chi, chi, d, **kw)
    assert jg < 1e3 * d
    assert jdg < 1e3 * d
    # and the slope is the derivative of the value on both sides of chi (central differences)
    for x in (0.5 * chi, 2.0 * chi):
        x = sign * x
        h = 1e-6 * abs(x)
        fd = (surf(x + h, chi, **kw)[0] - surf(x - h, chi, **kw)[0]) / (2 * h)
        assert surf(x, chi, **kw)[1] == pytest.approx(fd, rel=1e-6)
        assert surf(x, chi, **kw)[0] == pytest.approx(g_ref(x, chi, **kw), rel=1e-12)


# ------------------------------------------------------------------------------------------
# 2. Psi is the time derivative of g along the trajectory (ambiguity 5)
# ------------------------------------------------------------------------------------------


def _test_times(A, c, chi):
    """One period of e(t) = A sin(3t) + c on a uniform grid, plus a dense cluster of times around
    each zero crossing so that the inner branch |e| <= chi is sampled too."""
    T = 2 * np.pi / 3
    t = list(np.linspace(0.0, T, 1201)[1:-1])
    s = math.asin(-c / A)
    for t0 in (s / 3 % T, (math.pi - s) / 3 % T):
        rate = abs(3 * A * math.cos(3 * t0))
        t += list(t0 + np.linspace(-4 * chi, 4 * chi, 81) / rate)
    return np.array(t)


@pytest.mark.parametrize("chi", [1e-5, 0.05])
@pytest.mark.parametrize("A", [0.3, 1.5])
def test_psi_is_finite_difference_derivative_of_surface_term(chi, A):
    """Psi from the compiled kernel (fresh state: gamma = 0, so Psi = dg(e) e') against central
    differences of the independently written g(e(t)), e(t) = A sin(3t) + 0.05. A = 1.5 crosses
    |e| = 1; the cluster around e = 0 crosses |e| = chi. Points where the difference stencil
    straddles |e| = 1 (slope jump), |e| = chi or e = 0 (curvature jumps) are left out."""
    c = 0.05
    ctrl = ProposedParams(J_bar=(0.4,), chi=chi)
    step = KernelStep(ctrl, 1, 1e-3)
    n_checked = n_inner = n_outer = 0
    printed_rel = []
    for t in _test_times(A, c, chi):
        e, ed = A * math.sin(3 * t) + c, 3 * A * math.cos(3 * t)
        if abs(ed) < 1e-3:
            continue
        delta = 1e-4 * max(abs(e), chi)  # change of e over the stencil
        if min(abs(abs(e) - 1.0), abs(abs(e) - chi), abs(e)) < 3 * delta:
            continue
        h = min(delta / abs(ed), 1e-5)  # time step of the stencil
        fd = (
            g_ref(A * math.sin(3 * (t + h)) + c, chi) - g_ref(A * math.sin(3 * (t - h)) + c, chi)
        ) / (2 * h)
        _, _, gamma, _, psi = step(ctrl.init(1), 0.0, e, ed, 0.0, 0.0, 0.0)
        assert gamma[0] == 0.0
        assert psi[0] == pytest.approx(fd, rel=1e-6), (t, e)
        n_checked += 1
        n_inner += abs(e) <= chi
        n_outer += abs(e) > 1.0
        _, _, dg_printed = surf(e, chi)
        printed_rel.append((e, rel(dg_printed * ed, fd)))
    assert n_checked > 1000 and n_inner >= 20
    assert (n_outer > 50) == (A > 1.0)
    # The printed Psi (|phi1|^n and eps6 |phi1|^2 in the P-dot term) equals the derivative
    # only where f P' vanishes or f >= 0: it is exact for e > 0 and wrong for e < 0 where P'
    # matters (|e| ~ 0.1 .. 1: 13 % off at e = -0.1, more further out). This is why
    # psi_form = "exact" is the default.
    pr = np.array(printed_rel)
    assert np.all(pr[pr[:, 0] > 0, 1] < 1e-6)
    neg = pr[(pr[:, 0] < -0.1) & (pr[:, 0] > -1.0)]
    assert len(neg) > 50 and np.all(neg[:, 1] > 0.1)


def test_psi_printed_option_is_what_the_kernel_uses():
    """psi_form = 'printed' makes the kernel's Psi dg_printed * e' (the paper's literal line)."""
    chi = 1e-5
    for form, idx in (("exact", 1), ("printed", 2)):
        ctrl = ProposedParams(J_bar=(0.4,), psi_form=form)
        step = KernelStep(ctrl, 1, 1e-3)
        for e, ed in ((-0.3, 0.7), (0.3, -0.7), (-2.0, 1.1), (-3e-6, 0.4)):
            _, _, _, _, psi = step(ctrl.init(1), 0.0, e, ed, 0.0, 0.0, 0.0)
            assert psi[0] == surf(e, chi)[idx] * ed


# ------------------------------------------------------------------------------------------
# eqs. (27)-(28), (31), (47), (52)-(53): one kernel sample against the paper's formulas
# ------------------------------------------------------------------------------------------


def _prepared_state(ctrl, n, k, q1, q2, tau_sat1, tau1, gamma0, dtau0):
    st_ = ctrl.init(n)
    for idx, v in (
        (PR.ST_QPREV, q1),
        (PR.ST_QPREV2, q2),
        (PR.ST_TAUSAT, tau_sat1),
        (PR.ST_TAU, tau1),
        (PR.ST_GAMMA, gamma0),
        (PR.ST_DTAU, dtau0),
    ):
        st_[idx * n : (idx + 1) * n] = v
    st_[6 * n] = k
    return st_


@pytest.mark.parametrize("form", ["applied", "commanded"])
def test_tde_estimate_eqs_27_28(form):
    """W_hat = tau(t-K) - J_bar acc(t-K), acc = (q_k - 2 q_k-1 + q_k-2)/K^2 for t > 2K, else 0;
    tau(t-K) is the applied (saturated) torque by default (ambiguity 1)."""
    K = 1e-3
    ctrl = ProposedParams(J_bar=(0.3,), tde_torque=form)
    step = KernelStep(ctrl, 1, K)
    q, q1, q2, ts, tc = 0.2, 0.1995, 0.1991, 3.5, 4.25
    prev = ts if form == "applied" else tc
    for k, acc in (
        (0, 0.0),
        (1, 0.0),
        (2, 0.0),
        (3, (q - 2 * q1 + q2) / K**2),
        (50, (q - 2 * q1 + q2) / K**2),
    ):
        st_ = _prepared_state(ctrl, 1, k, q1, q2, ts, tc, 0.0, 0.0)
        _, _, _, w_hat, _ = step(st_, k * K, q, 0.0, 0.0, 0.0, 0.0)
        assert w_hat[0] == pytest.approx(prev - 0.3 * acc, rel=1e-12)
        # the history shifts: q_k-2 <- q_k-1 <- q_k, and the sample counter advances
        assert st_[PR.ST_QPREV2] == q1 and st_[PR.ST_QPREV] == q and st_[6] == k + 1


#: a 2-DOF parameter set in which every gain differs from every other and between the joints,
#: so that a swapped gain, exponent or joint index changes the result (Table 1 has m3 = m4,
#: m5 = m6, m7 = m8 and equal gains on every joint, which would hide such slips)
DISTINCT = ProposedParams(
    J_bar=(0.4, 0.25), zeta_bar=(40.0, 60.0), xi_bar=(0.002, 0.003),
    m3=(2.5, 1.2), m4=(1.5, 2.2), l3=1.4, l4=0.75, a1=0.35, r1=4.0, h1=2,
    m5=(4.0, 6.0), m6=(6.0, 3.0), l5=1.3, l6=0.85, a2=0.45, r2=6.0, h2=4,
    m7=(3.5, 2.0), m8=(2.5, 4.0), l7=1.2, l8=0.75, a3=0.25, r3=80.0, h3=2,
    dW_bar=(0.01, 0.02),
)  # fmt: skip


def _gains(p, i):
    """Joint i's gains of a ProposedParams with per-joint tuples (DISTINCT)."""
    return {k: (v[i] if isinstance(v, tuple) else v) for k, v in p.model_dump().items()}


def _aux_ref(x, d):
    return ft_ref(x, d["m3"], d["m4"], d["l3"], d["l4"], d["a1"], d["r1"], d["h1"])


def _reach_ref(x, d):
    return ft_ref(x, d["m7"], d["m8"], d["l7"], d["l8"], d["a3"], d["r3"], d["h3"])


def _surf_kw(d):
    return {k: d[k] for k in ("m5", "m6", "l5", "l6", "a2", "r2", "h2")}


pair = st.tuples


@PROPS
@given(
    gamma0=pair(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0)),
    dtau0=pair(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)),
)
def test_auxiliary_system_euler_step_eq31(gamma0, dtau0):
    """gamma advances by one explicit Euler step of eq. (31) with the previous sample's
    Delta_tau (ambiguity 9):
    gamma' = -J_bar^-1 zeta gamma - J_bar^-1 xi sign(gamma) - P(gamma)^-1 (m3 [g]^n3 + m4 [g]^n4)
             + J_bar^-1 Delta_tau."""
    K, n = 1e-3, 2
    step = KernelStep(DISTINCT, n, K)
    st_ = _prepared_state(DISTINCT, n, 5, 0.0, 0.0, 0.0, 0.0, gamma0, dtau0)
    _, _, gamma, _, _ = step(st_, 5 * K, *[np.zeros(n)] * 5)
    for i in range(n):
        d = _gains(DISTINCT, i)
        g0 = gamma0[i]
        rate = (-d["zeta_bar"] * g0 - d["xi_bar"] * sign_ref(g0) + dtau0[i]) / d["J_bar"]
        rate -= _aux_ref(g0, d)
        assert gamma[i] == pytest.approx(g0 + K * rate, rel=1e-12, abs=1e-15)
    # the first sample (k = 0) leaves gamma as it is: there is no previous Delta_tau yet
    st0 = _prepared_state(DISTINCT, n, 0, 0.0, 0.0, 0.0, 0.0, gamma0, dtau0)
    assert np.array_equal(step(st0, 0.0, *[np.zeros(n)] * 5)[2], np.asarray(gamma0))


@PROPS
@given(
    e=pair(st.one_of(st.floats(-2.5, 2.5), st.floats(-3e-5, 3e-5)), st.floats(-2.5, 2.5)),
    ed=pair(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
    gamma0=pair(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)),
    dtau0=pair(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
    qdd_ref=pair(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)),
    w_hat_parts=st.tuples(st.floats(-5, 5), st.floats(-1e-4, 1e-4), st.floats(-1e-4, 1e-4)),
    chi=st.sampled_from([1e-5, 0.05]),
)
def test_control_law_eq52_and_closed_loop_eq53(e, ed, gamma0, dtau0, qdd_ref, w_hat_parts, chi):
    """One sample: tau equals eq. (52) written out, and with an exact estimate (W = W_hat) and no
    saturation the resulting S-dot is eq. (53):
    S' = J_bar^-1 (-dW_bar sign(S) - P(S)^-1 (m7 [S]^n7 + m8 [S]^n8)).

    S' is formed from the plant (J_bar qdd + W = tau, eq. 26), gamma' from eq. (31) at the
    gamma the law uses, and d g / dt = dg e' (checked against finite differences above).
    2 joints, every gain distinct (DISTINCT)."""
    K, n = 1e-3, 2
    ctrl = DISTINCT.model_copy(update={"chi": chi})
    step = KernelStep(ctrl, n, K)
    ts1, dq1, dq2 = w_hat_parts
    q_ref, qd_ref = np.array([0.3, -0.1]), np.array([-0.2, 0.4])
    e, ed, qdd_ref = np.asarray(e), np.asarray(ed), np.asarray(qdd_ref)
    q = q_ref + e
    q1, q2 = q - dq1, q - dq1 - dq2
    st_ = _prepared_state(ctrl, n, 10, q1, q2, ts1, ts1, gamma0, dtau0)
    tau, S, gamma, w_hat, psi = step(st_, 10 * K, q, qd_ref + ed, q_ref, qd_ref, qdd_ref)
    for i in range(n):
        d = _gains(ctrl, i)
        jb, sk = d["J_bar"], _surf_kw(d)
        w_ref = ts1 - jb * ((q[i] - 2 * q1[i] + q2[i]) / K**2)
        assert w_hat[i] == pytest.approx(w_ref, rel=1e-9, abs=1e-9)
        g = gamma[i]  # checked against eq. (31) in the test above
        assert S[i] == pytest.approx(ed[i] - g + g_ref(e[i], chi, **sk), rel=1e-12, abs=1e-14)
        Sv = S[i]
        aux = _aux_ref(g, d)
        psi_ref = dg_ref(e[i], chi, **sk) * ed[i]
        assert psi[i] == pytest.approx(psi_ref, rel=1e-10, abs=1e-12)
        lin = d["zeta_bar"] * g + d["xi_bar"] * sign_ref(g)
        tau_eq = w_hat[i] + jb * (qdd_ref[i] - lin / jb - aux - psi_ref)
        tau_r = -d["dW_bar"] * sign_ref(Sv) - _reach_ref(Sv, d)
        scale = max(abs(tau_eq), 1.0)
        assert tau[i] == pytest.approx(tau_eq + tau_r, rel=1e-10, abs=1e-11 * scale)
        # closed loop with W = W_hat, tau_max = inf (Delta_tau = 0)
        qdd = (tau[i] - w_hat[i]) / jb
        gamma_dot = -lin / jb - aux
        S_dot = (qdd - qdd_ref[i]) - gamma_dot + psi_ref
        assert S_dot == pytest.approx(tau_r / jb, rel=1e-8, abs=1e-9 * scale / jb)


def test_printed_psi_breaks_eq53():
    """With the printed Psi the cancellation of eq. (51) fails for phi1 < 0: S' differs from
    eq. (53) by (dg - dg_printed) e'."""
    K, jb = 1e-3, 0.4
    e, ed = -0.3, 0.8
    res = {}
    for form in ("exact", "printed"):
        ctrl = ProposedParams(J_bar=(jb,), psi_form=form)
        tau, S, _, w_hat, _ = KernelStep(ctrl, 1, K)(ctrl.init(1), 0.0, e, ed, 0.0, 0.0, 0.0)
        S_dot = (tau[0] - w_hat[0]) / jb + dg_ref(e, 1e-5) * ed  # gamma = 0, gamma' = 0
        res[form] = (
            S_dot - (-0.008 * sign_ref(S[0]) - ft_ref(S[0], 3, 3, 1.25, 0.8, 0.3, 100, 4)) / jb
        )
    assert abs(res["exact"]) < 1e-9
    g, dg, dgp = surf(e, 1e-5)
    assert res["printed"] == pytest.approx((dg - dgp) * ed, rel=1e-9)
    assert abs(res["printed"]) > 5.0


# ------------------------------------------------------------------------------------------
# 3. TDE error shrinks in proportion to the delay K
# ------------------------------------------------------------------------------------------

# 1-DOF plant J qdd + b qd + c sin(q) + d(t) = tau with W = (J - J_bar) qdd + b qd + c sin q + d
J1, B1, C1 = 0.5, 0.8, 2.0


def _dist(t):
    return 0.5 * math.sin(2 * t) + 0.3 * math.cos(5 * t)


def _acc1(t, q, qd, tau):
    return (tau - B1 * qd - C1 * math.sin(q) - _dist(t)) / J1


def _rk4_1dof(acc, t, q, qd, tau, h):
    k1q, k1v = qd, acc(t, q, qd, tau)
    k2q, k2v = qd + 0.5 * h * k1v, acc(t + 0.5 * h, q + 0.5 * h * k1q, qd + 0.5 * h * k1v, tau)
    k3q, k3v = qd + 0.5 * h * k2v, acc(t + 0.5 * h, q + 0.5 * h * k2q, qd + 0.5 * h * k2v, tau)
    k4q, k4v = qd + h * k3v, acc(t + h, q + h * k3q, qd + h * k3v, tau)
    return (
        q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
        qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
    )


def _tde_error_rms(K, dW_bar, T=3.0, t_from=1.0, substeps=2):
    """Drive the 1-DOF plant with the proposed law (ZOH, RK4 substeps); RMS of W_true - W_hat
    over [t_from, T]. W_true is W at the sample with the torque being applied over the next
    interval: W(t_k) = tau_k - J_bar qdd(t_k+) = (J - J_bar) qdd + b qd + c sin q + d."""
    jb = 0.4
    ctrl = ProposedParams(J_bar=(jb,), dW_bar=dW_bar)
    step = KernelStep(ctrl, 1, K)
    state = ctrl.init(1)
    q, qd = 0.1, 0.0
    errs = []
    for k in range(int(round(T / K))):
        t = k * K
        tau, _, _, w_hat, _ = step(
            state, t, q, qd, 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)
        )
        u = tau[0]
        qdd = _acc1(t, q, qd, u)
        w_true = (J1 - jb) * qdd + B1 * qd + C1 * math.sin(q) + _dist(t)
        assert w_true == pytest.approx(u - jb * qdd, rel=1e-9, abs=1e-12)
        if t >= t_from:
            errs.append(w_true - w_hat[0])
        for j in range(substeps):
            q, qd = _rk4_1dof(_acc1, t + j * K / substeps, q, qd, u, K / substeps)
    return float(np.sqrt(np.mean(np.square(errs))))


def test_tde_error_proportional_to_delay():
    """RMS TDE error for K = 2e-3, 1e-3, 5e-4 halves with K (measured 1.89e-3, 9.43e-4,
    4.71e-4 N.m: ratios 2.00, 2.00).

    dW_bar is set to 1e-9 here: the reaching law's dW_bar sign(S) term switches the torque by
    2 dW_bar from sample to sample once S is near 0, and (J - J_bar)/J of every torque jump
    shows up in W(t_k+) - W_hat; with the paper's dW_bar = 0.008 that floor (~6e-3) hides the
    O(K) part (measured ratios 1.24, 1.12). Coulomb friction is left out for the same reason
    (its jumps are not O(K))."""
    rms = [_tde_error_rms(K, 1e-9) for K in (2e-3, 1e-3, 5e-4)]
    ratios = [rms[0] / rms[1], rms[1] / rms[2]]
    assert all(1.5 <= r <= 2.7 for r in ratios), (rms, ratios)
    assert rms[1] < 2e-3  # at the paper's K = 1 ms


# ------------------------------------------------------------------------------------------
# 4. the auxiliary system brings gamma to zero within T_c (eq. 45)
# ------------------------------------------------------------------------------------------

GAMMA0 = (1e-3, 1e-2, 0.1, 1.0, 10.0, 1e3, -10.0, -1e-3)


def _run_gamma(ctrl, gamma0, K=1e-3, T=4.0):
    """gamma(t) from the kernel alone: tau_max = inf (Delta_tau = 0), e = e' = 0, gamma(0) set."""
    n = len(gamma0)
    step = KernelStep(ctrl, n, K)
    z = np.zeros(n)
    state = _prepared_state(ctrl, n, 1, z, z, z, z, np.asarray(gamma0), z)
    out = np.empty((int(round(T / K)), n))
    for k in range(out.shape[0]):
        out[k] = step(state, k * K, z, z, z, z, z)[2]
    return np.arange(out.shape[0]) * K, out


def _settle_time(t, x, tol):
    """First time after which |x| stays below tol to the end (inf if it does not)."""
    above = np.nonzero(np.abs(x) >= tol)[0]
    if len(above) == 0:
        return 0.0
    return float(t[above[-1] + 1]) if above[-1] + 1 < len(t) else math.inf


def test_bound_tc_is_papers():
    assert TABLE1.settling_bounds(3)["T_c"] == pytest.approx(2.96, abs=0.005)


def test_gamma_fixed_time_part_matches_theorem1_and_tc():
    """With zeta_bar, xi_bar ~ 0, eq. (31) is Theorem 1's system in gamma (m3, m4, l3, l4, a1,
    r1, h1). The kernel's gamma reaches |gamma| < 1e-6 at the exact settling time of that
    system (MT3, by quadrature) up to the Euler step, and before T_c = 2.96 s.
    Measured: 0.075..0.876 s vs exact 0.078..0.887 s for gamma(0) = 1e-3 .. 1e3."""
    T_c = TABLE1.settling_bounds(3)["T_c"]
    K = 1e-3
    ctrl = ProposedParams(J_bar=(0.4,) * len(GAMMA0), zeta_bar=1e-12, xi_bar=1e-12)
    t, g = _run_gamma(ctrl, GAMMA0, K=K)
    mt3 = MT3(m1=2.0, m2=2.0, l1=1.5, l2=0.7, a=0.4, r=5.0, h=2)
    for i, g0 in enumerate(GAMMA0):
        ts = _settle_time(t, g[:, i], 1e-6)
        exact = mt3.settling_time(g0, 1e-6)
        assert ts == pytest.approx(exact, rel=0.05, abs=3 * K), g0
        assert ts < T_c
        assert np.abs(g[-500:, i]).max() < 1e-8  # Euler's own chattering ~ (K m4)^(1/(1-l4))


@pytest.mark.parametrize("jb", [0.4, 0.2])
def test_gamma_table1_settles_within_tc(jb):
    """Table 1 gains: gamma enters and stays in the band |gamma| <= K xi_bar / J_bar (one Euler
    step of the sign term: explicit Euler with sign(gamma) cannot get closer; measured
    1.57e-6 for J_bar = 0.4, 3.27e-6 for 0.2) well before T_c. Measured 0.02..0.10 s."""
    T_c = TABLE1.settling_bounds(3)["T_c"]
    K = 1e-3
    ctrl = ProposedParams(J_bar=(jb,) * len(GAMMA0))
    t, g = _run_gamma(ctrl, GAMMA0, K=K)
    band = K * 0.001 / jb
    for i, g0 in enumerate(GAMMA0):
        ts = _settle_time(t, g[:, i], band)
        assert ts < min(T_c, 0.2), g0
        assert _settle_time(t, g[:, i], 1e-3) <= ts


J_P, MGL_P = 0.5, 2.0


def _acc_pend(t, q, qd, tau):
    return (tau - MGL_P * math.sin(q)) / J_P


def test_gamma_after_saturation_released():
    """1-DOF pendulum, torque limited to 1 N.m for 1 s (the law saturates all the time and gamma
    winds up to |gamma| ~ 3), then the limit is lifted: gamma is back inside K xi/J_bar within
    T_c of the release (measured 0.07 s), S below 1e-4 shortly after (measured 0.13 s)."""
    K, jb, t_rel = 1e-3, 0.4, 1.0
    ctrl = ProposedParams(J_bar=(jb,))
    T_c = TABLE1.settling_bounds(3)["T_c"]
    limited, free = KernelStep(ctrl, 1, K, tau_max=1.0), KernelStep(ctrl, 1, K)
    state = ctrl.init(1)
    q, qd = 0.2, 0.0
    rows = []
    for k in range(int(round((t_rel + T_c) / K))):
        t = k * K
        step = limited if t < t_rel else free
        tau, S, gamma, _, _ = step(
            state, t, q, qd, 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)
        )
        u = min(max(tau[0], -1.0), 1.0) if t < t_rel else tau[0]
        rows.append((t, gamma[0], S[0], tau[0] != u))
        for j in range(2):
            q, qd = _rk4_1dof(_acc_pend, t + j * K / 2, q, qd, u, K / 2)
    t, g, S, sat = np.array(rows).T
    assert sat[t < t_rel].mean() > 0.9 and not sat[t >= t_rel].any()
    assert np.abs(g[(t > 0.5) & (t < t_rel)]).min() > 0.5  # wound up
    t_g = _settle_time(t, g, K * 0.001 / jb)
    t_S = _settle_time(t, S, 1e-4)
    assert t_rel < t_g < t_rel + T_c
    assert t_S < t_rel + T_c
