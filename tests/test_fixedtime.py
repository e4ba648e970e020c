"""Tests of tdsmc.fixedtime: the scalar fixed-time systems (eqs. 1, 2, 5) and the bounds
(eqs. 1, 3, 6, 44-45, 50, 56-57)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import betainc

from tdsmc.fixedtime import (
    MT1,
    MT2,
    MT3,
    a_bar,
    lemma1_bound,
    lemma2_bound,
    remark1_systems,
    t_c_bound,
    t_r_bound,
    t_s_bound,
    theorem1_bound,
)

PROPS = settings(derandomize=True, deadline=None, max_examples=50)
NO_QUAD_WARNINGS = pytest.mark.filterwarnings("error::scipy.integrate.IntegrationWarning")

DT = 1e-3


def log_uniform(lo: float, hi: float):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


signed_y0 = st.tuples(log_uniform(1e-3, 1e3), st.sampled_from([-1.0, 1.0])).map(
    lambda t: t[0] * t[1]
)
gains = log_uniform(0.05, 20.0)
hi_exp = st.floats(1.02, 4.0)  # j1, q1, l1 > 1
lo_exp = st.floats(0.52, 0.98)  # q2, l2 in (0.5, 1)
a_s = st.floats(0.01, 0.99)
r_s = log_uniform(0.01, 100.0)
h_s = st.sampled_from([2, 4, 8])


def reach_time(t, y, tol):
    """First grid time with |y| <= tol (inf if never)."""
    hit = np.flatnonzero(np.abs(y) <= tol)
    return t[hit[0]] if hit.size else math.inf


# --------------------------------------------------------------------------------------------
# printed numbers
# --------------------------------------------------------------------------------------------


def test_remark1_bounds():
    mt1, mt2, mt3 = remark1_systems()
    assert mt1.bound() == pytest.approx(2.67, abs=0.005)
    assert mt2.bound() == pytest.approx(1.73, abs=0.005)
    # eq. (6) gives 1.2048, which prints as 1.20, not 1.21: see the xfail test below.
    assert mt3.bound() == pytest.approx(1.2048, abs=5e-5)
    # hand values: 1/(2*0.5) + 1/(2*0.3); ln2 (1 + 1.5); ln2 (a_bar + 1.5), a_bar = 0.2 + 0.8/21
    assert mt1.bound() == pytest.approx(1.0 + 1.0 / 0.6, rel=1e-12)
    assert mt2.bound() == pytest.approx(2.5 * math.log(2.0), rel=1e-12)
    assert mt3.bound() == pytest.approx((0.2 + 0.8 / 21.0 + 1.5) * math.log(2.0), rel=1e-12)
    assert mt1.bound() == lemma1_bound(2, 2, 1.5, 0.7)
    assert mt2.bound() == lemma2_bound(2, 2, 1.5, 0.7)
    assert mt3.bound() == theorem1_bound(2, 2, 1.5, 0.7, 0.2, 20)
    assert mt3.a_bar == pytest.approx(0.2 + 0.8 / 21.0)


@pytest.mark.xfail(
    strict=True,
    reason="paper finding: eq. (6) with Remark 1's parameters gives 1.20476 s "
    "(a_bar = 0.2 + 0.8/21 = 0.238095; 0.238095 ln2 + 1.5 ln2), printed 1.21; "
    "|1.20476 - 1.21| = 0.0052 > 0.005",
)
def test_remark1_mt3_bound_printed_value():
    assert remark1_systems()[2].bound() == pytest.approx(1.21, abs=0.005)


def test_remark1_mt3_printed_value_follows_from_rounded_a_bar():
    # The printed 1.21 is reproduced when a_bar is first rounded to 0.24: (0.24 + 1.5) ln2.
    assert (0.24 + 1.5) * math.log(2.0) == pytest.approx(1.21, abs=0.005)
    assert round(a_bar(0.2, 20.0), 2) == 0.24


def test_section4_bounds():
    t_s = t_s_bound(5.0, 5.0, 1.25, 0.8, 0.4, 5.0)
    t_r = t_r_bound(3.0, 3.0, 1.25, 0.8, 0.4, 3)  # jbar_max = lambda_max(diag(.4,.4,.2))
    t_c = t_c_bound(2.0, 2.0, 1.5, 0.7, 3)
    assert t_s == pytest.approx(0.97, abs=0.005)
    assert t_r == pytest.approx(1.28, abs=0.005)
    assert t_c == pytest.approx(2.96, abs=0.005)
    # The paper's 5.21 is the sum of the rounded terms 0.97 + 1.28 + 2.96; the unrounded sum
    # is 5.2019, hence the 0.01 tolerance.
    assert t_s + t_r + t_c == pytest.approx(5.21, abs=0.01)
    # per-joint / diagonal inputs
    assert t_r_bound([3, 3, 3], [3, 3, 3], 1.25, 0.8, [0.4, 0.4, 0.2], 3) == t_r
    assert t_c_bound([2, 2, 2], [2, 2, 2], 1.5, 0.7, 3) == t_c


def test_bound_formulas_by_hand():
    # eq. (45): omega3 = 1.25, omega4 = 0.85; the n^(1-omega3) factor is on m3_bar only
    m3b = 3**-0.25 * 2 * 2**1.25
    m4b = 2 * 2**0.85
    assert t_c_bound(2, 2, 1.5, 0.7, 3) == pytest.approx(1 / (m3b * 0.25) + 1 / (m4b * 0.15))
    assert t_c_bound(2, 2, 1.5, 0.7, 1) == pytest.approx(
        1 / (2 * 2**1.25 * 0.25) + 1 / (m4b * 0.15)
    )
    # eq. (57) with lambda_max(J_bar): omega7 = 1.125, omega8 = 0.9
    m7b = 3**-0.125 * 3 * 2**1.125 / 0.4
    m8b = 3 * 2**0.9 / 0.4
    assert t_r_bound(3, 3, 1.25, 0.8, 0.4, 3) == pytest.approx(1 / (m7b * 0.125) + 1 / (m8b * 0.1))
    # eq. (50) uses a_bar2 = 0.5 in both first-min terms: 0.4 ln2 and 0.4 ln2, then ln2, ln2
    assert t_s_bound(5, 5, 1.25, 0.8, 0.4, 5) == pytest.approx((0.4 + 1.0) * math.log(2.0))
    # unequal gains pick different min branches
    ln = math.log1p
    exp = min(0.5 / (0.25 * 2) * ln(2 / 5), 0.8 * 0.5 / (0.2 * 5) * ln(5 / 2)) + min(
        1 / (0.2 * 5) * ln(5 / 2), 1.25 / (0.25 * 2) * ln(2 / 5)
    )
    assert t_s_bound(5, 2, 1.25, 0.8, 0.4, 5) == pytest.approx(exp)
    # vectors: T_s = max_i T_si
    per = [theorem1_bound(m5, 5, 1.25, 0.8, 0.4, 5) for m5 in (5, 1, 3)]
    assert t_s_bound([5, 1, 3], 5, 1.25, 0.8, 0.4, 5) == pytest.approx(max(per))
    assert t_s_bound([5, 1, 3], 5, 1.25, 0.8, 0.4, 5) == pytest.approx(per[1])
    # l1 close to 1 selects the other branch of the first min (and the first of the second):
    # (l2 a_bar/(1-l2) + 1/(1-l2)) ln2 with l2 = 0.7, gains 1
    ln2 = math.log(2.0)
    assert lemma2_bound(1, 1, 1.05, 0.7) == pytest.approx((7 / 3 + 10 / 3) * ln2)
    ab = a_bar(0.2, 20.0)
    assert theorem1_bound(1, 1, 1.05, 0.7, 0.2, 20) == pytest.approx((7 / 3 * ab + 10 / 3) * ln2)
    assert t_s_bound(1, 1, 1.05, 0.7, 0.4, 5) == pytest.approx((7 / 3 * 0.5 + 10 / 3) * ln2)
    # and l2 close to 1 the other branch of the second min: l1/(l1-1) ln2 = 3 ln2
    assert lemma2_bound(1, 1, 1.5, 0.95) == pytest.approx((2 + 3) * ln2)
    # eq. (6) with a_bar -> 1 is eq. (3)
    assert theorem1_bound(2, 3, 1.7, 0.6, 1 - 1e-12, 1.0) == pytest.approx(
        lemma2_bound(2, 3, 1.7, 0.6)
    )
    assert a_bar(0.4, 5.0) == pytest.approx(0.5)


# --------------------------------------------------------------------------------------------
# right-hand sides
# --------------------------------------------------------------------------------------------


def test_rhs_values_mt1():
    mt1 = MT1(2.0, 3.0, 1.5, 0.7)
    for y in (2.0, 0.5):
        assert mt1.rhs(y) == pytest.approx(-(2 * y**1.5 + 3 * y**0.7), rel=1e-14)
        assert mt1.rhs(-y) == pytest.approx(2 * y**1.5 + 3 * y**0.7, rel=1e-14)
    assert mt1.rhs(0.0) == 0.0


def test_rhs_values_mt2():
    mt2 = MT2(2.0, 3.0, 1.5, 0.7)
    assert mt2.rhs(2.0) == pytest.approx(-(2 * 2**1.5 + 3 * 2 ** (1 / 0.7)), rel=1e-14)
    assert mt2.rhs(0.5) == pytest.approx(-(2 * 0.5 ** (1 / 1.5) + 3 * 0.5**0.7), rel=1e-14)
    assert mt2.rhs(-2.0) == pytest.approx(2 * 2**1.5 + 3 * 2 ** (1 / 0.7), rel=1e-14)
    assert mt2.rhs(1.0) == pytest.approx(-5.0)
    assert mt2.rhs(0.0) == 0.0


def test_rhs_values_mt3():
    mt3 = MT3(2.0, 3.0, 1.5, 0.7, a=0.2, r=20.0, h=2)
    P2 = 0.2 + 0.8 / (1 + 20 * 4)
    Ph = 0.2 + 0.8 / (1 + 20 * 0.25)
    assert mt3.P(2.0) == pytest.approx(P2)
    assert mt3.rhs(2.0) == pytest.approx(-(2 * 2**1.5 + 3 * 2 ** (1 / 0.7)) / P2, rel=1e-14)
    assert mt3.rhs(0.5) == pytest.approx(-(2 * 0.5 ** (1 / 1.5) + 3 * 0.5**0.7) / Ph, rel=1e-14)
    assert mt3.rhs(-0.5) == pytest.approx((2 * 0.5 ** (1 / 1.5) + 3 * 0.5**0.7) / Ph, rel=1e-14)
    assert mt3.rhs(1.0) == pytest.approx(-5.0 / a_bar(0.2, 20.0))
    mt3h4 = MT3(2.0, 3.0, 1.5, 0.7, a=0.2, r=20.0, h=4)
    assert mt3h4.rhs(2.0) == pytest.approx(
        -(2 * 2**1.5 + 3 * 2 ** (1 / 0.7)) / (0.2 + 0.8 / (1 + 20 * 16)), rel=1e-14
    )
    assert mt3.rhs(0.0) == 0.0


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
def test_rhs_array_matches_scalar_and_is_odd_and_continuous(sys):
    ys = np.concatenate([-np.logspace(-6, 6, 41), [0.0], np.logspace(-6, 6, 41), [1.0, -1.0]])
    arr = sys.rhs(ys)
    assert arr.shape == ys.shape
    np.testing.assert_allclose(arr, [sys.rhs(float(y)) for y in ys], rtol=1e-13)
    np.testing.assert_allclose(sys.rhs(-ys), -arr, rtol=1e-15)
    assert np.all(arr[ys > 0] < 0) and np.all(arr[ys < 0] > 0)
    for eps in (1e-9, -1e-9):  # continuity across |y| = 1
        assert sys.rhs(1.0 + eps) == pytest.approx(sys.rhs(1.0), rel=1e-7)
    assert sys.rhs(np.inf) == -np.inf and sys.rhs(-np.inf) == np.inf
    assert sys.rhs(1e300) == -math.inf  # overflow of the scalar path maps to inf


def test_mt3_gain_is_between_one_and_inverse_a():
    mt3 = remark1_systems()[2]
    mt2 = remark1_systems()[1]
    ys = np.logspace(-4, 4, 81)
    ratio = mt3.rhs(ys) / mt2.rhs(ys)
    assert np.all(ratio >= 1.0) and np.all(ratio <= 1 / 0.2 + 1e-12)
    np.testing.assert_allclose(ratio, 1 / mt3.P(ys), rtol=1e-13)


# --------------------------------------------------------------------------------------------
# exact settling time (quadrature)
# --------------------------------------------------------------------------------------------


def mt1_closed_form(p1, p2, j1, j2, y0):
    """int_0^y0 dy / (p1 y^j1 + p2 y^j2) via the incomplete beta function."""
    d = j1 - j2
    s = (1 - j2) / d
    lam = (p2 / p1) ** (1 / d)
    full = lam ** (1 - j2) / (p2 * d) * math.pi / math.sin(math.pi * s)
    if math.isinf(y0):
        return full
    w = (y0 / lam) ** d
    return full * betainc(s, 1 - s, w / (1 + w))


@NO_QUAD_WARNINGS
@PROPS
@given(
    gains,
    gains,
    hi_exp,
    st.floats(0.05, 0.98),
    st.one_of(log_uniform(1e-4, 1e4), st.just(math.inf)),
)
def test_mt1_settling_time_matches_closed_form(p1, p2, j1, j2, y0):
    sys = MT1(p1, p2, j1, j2)
    assert sys.settling_time(y0) == pytest.approx(mt1_closed_form(p1, p2, j1, j2, y0), rel=1e-8)
    assert sys.settling_time(-y0) == sys.settling_time(y0)


@NO_QUAD_WARNINGS
@PROPS
@given(gains, gains, st.floats(1.02, 1.95), log_uniform(1e-3, 1e3))
def test_mt2_settling_time_closed_form_when_q1_is_one_over_q2(d1, d2, q1, y0):
    """With q2 = 1/q1 both terms share one exponent per region: y' = -(d1+d2)[y]^q1 for
    |y| > 1 and -(d1+d2)[y]^(1/q1) for |y| < 1, integrable by hand."""
    sys = MT2(d1, d2, q1, 1.0 / q1)
    d = d1 + d2

    def t_inner(y):  # from y <= 1 to 0
        return y ** (1 - 1 / q1) / (d * (1 - 1 / q1))

    def t_outer(y):  # from y >= 1 to 1
        return (1 - y ** (1 - q1)) / (d * (q1 - 1))

    exp = t_outer(y0) + t_inner(1.0) if y0 > 1 else t_inner(y0)
    assert sys.settling_time(y0) == pytest.approx(exp, rel=1e-9)
    assert sys.settling_time(math.inf) == pytest.approx(t_outer(math.inf) + t_inner(1.0), rel=1e-9)


def test_remark1_mt1_supremum_closed_form():
    # pi / (p delta sin(pi s)), delta = 0.8, s = 0.375
    exp = math.pi / (2 * 0.8 * math.sin(math.pi * 0.375))
    assert remark1_systems()[0].settling_time(math.inf) == pytest.approx(exp, rel=1e-10)


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
def test_settling_time_is_additive(sys):
    for y0, y1 in ((1e3, 2.0), (1e3, 0.5), (0.8, 1e-3), (5.0, 1.0)):
        assert sys.settling_time(y0) == pytest.approx(
            sys.settling_time(y0, y1) + sys.settling_time(y1), rel=1e-10
        )
    assert sys.settling_time(0.3, 0.5) == 0.0
    assert sys.settling_time(0.0) == 0.0


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
@pytest.mark.parametrize("y0", [1e3, -37.0, 2.0, 1.0, -0.4, 1e-3])
def test_quadrature_matches_simulation(sys, y0):
    tol = 1e-9
    exact = sys.settling_time(y0, tol)
    t, y = sys.simulate(y0, exact + 0.05, DT)
    assert abs(reach_time(t, y, tol) - exact) <= 3 * DT
    # exact arrival at 0 (within a step), then y stays 0
    t0 = reach_time(t, y, 0.0)
    assert abs(t0 - sys.settling_time(y0)) <= 3 * DT
    assert np.all(y[t >= t0] == 0.0)
    assert np.all(np.sign(y[t < t0]) == np.sign(y0))
    assert np.all(np.diff(np.abs(y)) <= 0.0)


# --------------------------------------------------------------------------------------------
# property tests with Remark 1's parameters
# --------------------------------------------------------------------------------------------


@PROPS
@given(signed_y0)
def test_remark1_systems_settle_before_their_bounds(y0):
    for sys in remark1_systems():
        T = sys.bound()
        assert sys.settling_time(y0) < T
        t, y = sys.simulate(y0, T, DT)
        assert abs(y[-1]) < 1e-6
        assert reach_time(t, y, 1e-6) <= T


@PROPS
@given(signed_y0)
def test_mt3_never_slower_than_mt2(y0):
    _, mt2, mt3 = remark1_systems()
    assert mt3.settling_time(y0) <= mt2.settling_time(y0)
    assert mt3.settling_time(y0, 1e-6) <= mt2.settling_time(y0, 1e-6)
    t_end = mt2.bound()
    t, y2 = mt2.simulate(y0, t_end, DT)
    _, y3 = mt3.simulate(y0, t_end, DT)
    assert reach_time(t, y3, 1e-6) <= reach_time(t, y2, 1e-6) + DT
    assert np.all(np.abs(y3) <= np.abs(y2) + 1e-12)


# --------------------------------------------------------------------------------------------
# property tests with random valid parameters: exact settling time never exceeds the bound
# --------------------------------------------------------------------------------------------


@NO_QUAD_WARNINGS
@PROPS
@given(gains, gains, hi_exp, st.floats(0.05, 0.98), log_uniform(1e-3, 1e3))
def test_lemma1_bound_is_an_upper_bound(p1, p2, j1, j2, y0):
    sys = MT1(p1, p2, j1, j2)
    sup = sys.settling_time(math.inf)
    assert sys.settling_time(y0) <= sup < sys.bound()


@NO_QUAD_WARNINGS
@PROPS
@given(gains, gains, hi_exp, lo_exp, log_uniform(1e-3, 1e3))
def test_lemma2_bound_is_an_upper_bound(d1, d2, q1, q2, y0):
    sys = MT2(d1, d2, q1, q2)
    sup = sys.settling_time(math.inf)
    assert sys.settling_time(y0) <= sup < sys.bound()


@NO_QUAD_WARNINGS
@PROPS
@given(gains, gains, hi_exp, lo_exp, a_s, r_s, h_s, log_uniform(1e-3, 1e3))
def test_theorem1_bound_is_an_upper_bound_and_mt3_beats_mt2(m1, m2, l1, l2, a, r, h, y0):
    mt3 = MT3(m1, m2, l1, l2, a, r, h)
    mt2 = MT2(m1, m2, l1, l2)
    sup = mt3.settling_time(math.inf)
    assert mt3.settling_time(y0) <= sup < mt3.bound()
    assert mt3.bound() <= mt2.bound()
    assert mt3.settling_time(y0) <= mt2.settling_time(y0) * (1 + 1e-10)
    assert sup <= mt2.settling_time(math.inf) * (1 + 1e-10)


@NO_QUAD_WARNINGS
@PROPS
@given(
    st.lists(gains, min_size=1, max_size=6),
    st.data(),
    hi_exp,
    lo_exp,
)
def test_t_c_bounds_the_decoupled_auxiliary_system(m3, data, l3, l4):
    """Eq. (31) with zeta = xi = Delta_tau = 0 decouples into n systems of Theorem 1's form;
    P = 1 (the a1 -> 1 limit, i.e. MT2) is the slowest. From gamma_i(0) = inf every coordinate
    takes its supremum, so the exact settling time of the vector system is the max of these."""
    n = len(m3)
    m4 = data.draw(st.lists(gains, min_size=n, max_size=n))
    exact = max(MT2(a, b, l3, l4).settling_time(math.inf) for a, b in zip(m3, m4))
    assert exact < t_c_bound(min(m3), min(m4), l3, l4, n)
    assert t_c_bound(m3, m4, l3, l4, n) == t_c_bound(min(m3), min(m4), l3, l4, n)


@NO_QUAD_WARNINGS
@PROPS
@given(
    st.lists(st.tuples(gains, gains, st.floats(0.05, 5.0)), min_size=1, max_size=6),
    hi_exp,
    lo_exp,
)
def test_t_r_bounds_the_decoupled_reaching_phase(joints, l7, l8):
    """Eq. (53) with the worst TDE error Delta_W_i = Delta_W_bar sign(S_i): joint i is
    Theorem 1's system with gains m7_i / J_bar_i, m8_i / J_bar_i; P = 1 (MT2) is the slowest."""
    n = len(joints)
    exact = max(MT2(a / j, b / j, l7, l8).settling_time(math.inf) for a, b, j in joints)
    m7, m8, jb = (list(c) for c in zip(*joints))
    assert exact < t_r_bound(min(m7), min(m8), l7, l8, max(jb), n)


@NO_QUAD_WARNINGS
@PROPS
@given(st.lists(st.tuples(gains, gains), min_size=1, max_size=6), hi_exp, lo_exp, a_s, r_s)
def test_t_s_bounds_every_joint(joints, l5, l6, a2, r2):
    m5, m6 = (list(c) for c in zip(*joints))
    exact = max(MT3(a, b, l5, l6, a2, r2, 2).settling_time(math.inf) for a, b in joints)
    assert exact < t_s_bound(m5, m6, l5, l6, a2, r2)


# --------------------------------------------------------------------------------------------
# Lemma 3 (eq. 4): which inequality holds for which theta (docs/ambiguities.md item 7)
# --------------------------------------------------------------------------------------------

nonneg_vec = st.lists(st.floats(0.0, 1e3), min_size=1, max_size=8)
BIG = 1e15  # a gain so large that its term of a two-term bound vanishes (relative 1e-15)


def lemma3_factors(bound, l_hi, l_lo, n, **kw):
    """The Lemma-3 factors c_hi, c_lo that tdsmc's two-term bound (T_c of eq. 45 or T_r of eq.
    57) uses, recovered from the function itself: it is Lemma 1 with p1 = c_hi m_hi and
    p2 = c_lo m_lo, so with one gain huge the other term alone remains."""
    w_hi, w_lo = 0.5 * (l_hi + 1.0), 0.5 * (l_lo + 1.0)
    t_hi = bound([1.0] * n, [BIG] * n, l_hi, l_lo, n=n, **kw)  # = 1/(c_hi (w_hi - 1))
    t_lo = bound([BIG] * n, [1.0] * n, l_hi, l_lo, n=n, **kw)  # = 1/(c_lo (1 - w_lo))
    return w_hi, w_lo, 1.0 / (t_hi * (w_hi - 1.0)), 1.0 / (t_lo * (1.0 - w_lo))


@PROPS
@given(nonneg_vec, st.floats(1.05, 3.0), st.floats(0.55, 0.95))
def test_lemma3_factors_of_t_c_are_valid_and_tight(x, l3, l4):
    """eq. (44) via Lemma 3: with x_i = gamma_i^2 and V1 = sum(x)/2, tdsmc's T_c must use
    m3_bar = c3 m3 with sum x_i^w3 >= c3 V1^w3 (the first inequality, theta = w3 > 1: c3 =
    n^(1-w3) 2^w3) and m4_bar = c4 m4 with sum x_i^w4 >= c4 V1^w4 (the second, theta = w4 < 1:
    c4 = 2^w4), for every x, and no larger (equality at equal x_i, resp. one nonzero x_i)."""
    x = np.array(x)
    n = x.size
    w3, w4, c3, c4 = lemma3_factors(t_c_bound, l3, l4, n)
    V1 = 0.5 * x.sum()
    assert np.sum(x**w3) >= c3 * V1**w3 * (1 - 1e-9)
    assert np.sum(x**w4) >= c4 * V1**w4 * (1 - 1e-9)
    ones = np.ones(n)
    assert np.sum(ones**w3) == pytest.approx(c3 * (0.5 * n) ** w3, rel=1e-9)  # tight
    e1 = np.zeros(n)
    e1[0] = 1.0
    assert np.sum(e1**w4) == pytest.approx(c4 * 0.5**w4, rel=1e-9)  # tight


@PROPS
@given(st.integers(1, 8), st.floats(1.05, 3.0), st.floats(0.55, 0.95), st.floats(0.1, 5.0))
def test_lemma3_factors_of_t_r_are_those_of_t_c_over_jbar(n, l7, l8, jbar):
    """eq. (57) is eq. (45) with the gains divided by lambda_max(J_bar): same Lemma-3 factors."""
    w7, w8, c7, c8 = lemma3_factors(t_r_bound, l7, l8, n, jbar_max=jbar)
    _, _, c3, c4 = lemma3_factors(t_c_bound, l7, l8, n)
    assert c7 * jbar == pytest.approx(c3, rel=1e-9)
    assert c8 * jbar == pytest.approx(c4, rel=1e-9)
    assert c3 == pytest.approx(n ** (1 - w7) * 2**w7, rel=1e-9)


@PROPS
@given(nonneg_vec, st.floats(1.0, 4.0))
def test_lemma3_first_inequality_for_theta_above_one(y, theta):
    y = np.array(y)
    n = y.size
    assert np.sum(y**theta) >= n ** (1 - theta) * np.sum(y) ** theta * (1 - 1e-12)


@PROPS
@given(nonneg_vec, st.floats(0.01, 1.0))
def test_lemma3_second_inequality_for_theta_below_one(y, theta):
    y = np.array(y)
    assert np.sum(y**theta) >= np.sum(y) ** theta * (1 - 1e-12)


@pytest.mark.parametrize("theta", [1.25, 1.5, 3.0])
def test_lemma3_second_inequality_fails_for_theta_above_one(theta):
    y = np.array([1.0, 1.0])
    assert not np.sum(y**theta) >= np.sum(y) ** theta


@pytest.mark.parametrize("theta", [0.75, 0.85, 0.9])
def test_lemma3_first_inequality_fails_for_theta_below_one(theta):
    y = np.array([1.0, 0.0])
    assert not np.sum(y**theta) >= 2 ** (1 - theta) * np.sum(y) ** theta


# --------------------------------------------------------------------------------------------
# simulation interface
# --------------------------------------------------------------------------------------------


def test_simulate_grid_vector_and_zero():
    mt1, mt2, mt3 = remark1_systems()
    t, y = mt3.simulate([[2.0, -2.0], [0.0, 1e-3]], 0.5, 0.01)
    assert t.shape == (51,) and y.shape == (51, 2, 2)
    np.testing.assert_allclose(t, np.arange(51) * 0.01)
    np.testing.assert_array_equal(y[:, 0, 0], -y[:, 0, 1])
    assert np.all(y[:, 1, 0] == 0.0)
    _, ys = mt3.simulate(2.0, 0.5, 0.01)
    np.testing.assert_array_equal(ys, y[:, 0, 0])
    t, y = mt1.simulate(0.5, 0.0, 0.01)
    assert t.shape == (1,) and y[0] == 0.5


def test_simulate_large_step_is_robust():
    """A step far too long for RK4's stability at |y0| = 1e3 is halved, not diverging."""
    mt3 = remark1_systems()[2]
    t, y = mt3.simulate(1e3, 2.0, 0.1)
    assert np.all(np.isfinite(y)) and np.all(np.diff(np.abs(y)) <= 0)
    assert reach_time(t, y, 0.0) <= mt3.settling_time(1e3) + 0.1 + 0.05


def test_simulate_rejects_bad_arguments():
    mt1 = remark1_systems()[0]
    with pytest.raises(ValueError, match="dt"):
        mt1.simulate(1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="t_end"):
        mt1.simulate(1.0, -1.0, 0.01)
    with pytest.raises(ValueError, match="y0"):
        mt1.simulate(math.inf, 1.0, 0.01)


# --------------------------------------------------------------------------------------------
# parameter validation
# --------------------------------------------------------------------------------------------

GOOD = {
    MT1: dict(p1=2, p2=2, j1=1.5, j2=0.7),
    MT2: dict(d1=2, d2=2, q1=1.5, q2=0.7),
    MT3: dict(m1=2, m2=2, l1=1.5, l2=0.7, a=0.2, r=20, h=2),
}
BAD = {
    MT1: dict(p1=[0, -1, math.nan], p2=[0, -2], j1=[1.0, 0.5], j2=[0.0, 1.0, 1.2]),
    MT2: dict(d1=[0, -1], d2=[0, -1], q1=[1.0, 0.9], q2=[0.5, 0.4, 1.0]),
    MT3: dict(
        m1=[0, -1],
        m2=[0, -1],
        l1=[1.0, 0.2],
        l2=[0.5, 1.0, 0.3],
        a=[0.0, 1.0, -0.1],
        r=[0.0, -1.0],
        h=[0, 1, 3, -2, 2.5, True],
    ),
}
CASES = [(cls, name, v) for cls, d in BAD.items() for name, vals in d.items() for v in vals]


@pytest.mark.parametrize("cls,name,value", CASES)
def test_invalid_parameters_raise(cls, name, value):
    kwargs = dict(GOOD[cls], **{name: value})
    with pytest.raises(ValueError, match=rf"\b{name}\b") as info:
        cls(**kwargs)
    assert repr(value) in str(info.value)


def test_valid_parameters_construct_and_h_coerced():
    for cls, kw in GOOD.items():
        cls(**kw)
    assert MT3(2, 2, 1.5, 0.7, 0.2, 20, 4.0).h == 4


@pytest.mark.parametrize(
    "call,name",
    [
        (lambda: lemma1_bound(1, 1, 1.5, 1.0), "j2"),
        (lambda: lemma2_bound(1, 1, 1.5, 0.5), "q2"),
        (lambda: theorem1_bound(1, 1, 1.5, 0.7, 1.0, 1), "a"),
        (lambda: t_s_bound([5, -1], 5, 1.25, 0.8, 0.4, 5), "m5"),
        (lambda: t_s_bound(5, 5, 1.25, 0.8, 0.4, 0), "r2"),
        (lambda: t_c_bound(2, 2, 1.0, 0.7, 3), "l3"),
        (lambda: t_c_bound(2, 2, 1.5, 0.7, 0), "n"),
        (lambda: t_c_bound(2, 2, 1.5, 0.7, 2.5), "n"),
        (lambda: t_r_bound(3, 3, 1.25, 0.8, 0.0, 3), "jbar_max"),
        (lambda: t_r_bound(3, 3, 1.25, 1.2, 0.4, 3), "l8"),
        (lambda: t_r_bound(3, 0, 1.25, 0.8, 0.4, 3), "m8_min"),
    ],
)
def test_invalid_bound_arguments_raise(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()


# --------------------------------------------------------------------------------------------
# edges found by mutation testing (scripts/mutate.py; docs/reliability.md)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
def test_rhs_between_one_and_two_uses_the_outer_exponents(sys):
    """1 < |y| < 2 (no sample of the logspace grid above falls there): array path == scalar
    path == the outer-exponent formula."""
    ys = np.array([1.2, -1.5, 1.9])
    np.testing.assert_allclose(sys.rhs(ys), [sys.rhs(float(y)) for y in ys], rtol=1e-14)
    mt1 = remark1_systems()[0]
    if sys is mt1:  # y' = -2 [y]^1.5 - 2 [y]^0.7 (Remark 1)
        assert sys.rhs(1.5) == pytest.approx(-(2 * 1.5**1.5 + 2 * 1.5**0.7), rel=1e-14)


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
def test_settling_time_between_two_states_above_one(sys):
    """Both ends above 1 (only the outer phase): additive, positive, and the NaN check."""
    for y0, y1 in ((3.0, 1.5), (100.0, 1.2), (1.7, 1.1)):
        part = sys.settling_time(y0, y1)
        assert part > 0
        assert sys.settling_time(y0) == pytest.approx(part + sys.settling_time(y1), rel=1e-10)
    with pytest.raises(ValueError, match="NaN"):
        sys.settling_time(math.nan)
    with pytest.raises(ValueError, match="NaN"):
        sys.settling_time(1.0, math.nan)


def test_infinite_parameters_and_durations_are_rejected():
    with pytest.raises(ValueError, match="p1"):
        lemma1_bound(math.inf, 2.0, 1.5, 0.7)
    with pytest.raises(ValueError, match="j1"):
        lemma1_bound(2.0, 2.0, math.inf, 0.7)
    mt1 = remark1_systems()[0]
    with pytest.raises(ValueError, match="t_end"):
        mt1.simulate(1.0, math.inf, 0.01)
    with pytest.raises(ValueError, match="dt"):
        mt1.simulate(1.0, 1.0, math.inf)


def test_simulate_grid_length_and_1d_initial_states():
    mt1 = remark1_systems()[0]
    t, _ = mt1.simulate(1.0, 0.21, 0.1)  # 2.1 steps -> k = 0..3
    assert len(t) == 4
    t, _ = mt1.simulate(1.0, 0.2, 0.1)  # exactly 2 steps (up to rounding) -> k = 0..2
    assert len(t) == 3
    t, y = mt1.simulate([0.5, -2.0], 0.1, 0.01)
    assert y.shape == (11, 2)
    np.testing.assert_array_equal(y[:, 0], mt1.simulate(0.5, 0.1, 0.01)[1])


def test_mt3_at_huge_states_and_defaults():
    """|y| = 1e200: ln(r |y|^h) > 700, P(y) = a to double precision; the scalar path (which
    guards exp against overflow) equals the array path and stays finite. h defaults to 2."""
    mt3 = remark1_systems()[2]
    y = 1e200
    assert math.isfinite(mt3.rhs(y))
    assert mt3.rhs(y) == pytest.approx(float(mt3.rhs(np.array([y]))[0]), rel=1e-12)
    assert mt3.rhs(y) == pytest.approx(-(2 * y**1.5 + 2 * y ** (1 / 0.7)) / 0.2, rel=1e-12)
    assert MT3(2.0, 2.0, 1.5, 0.7, 0.2, 20.0).h == 2


def test_systems_are_frozen():
    import dataclasses

    for sys in remark1_systems():
        with pytest.raises(dataclasses.FrozenInstanceError):
            sys.a = 0.5  # noqa: B010


@pytest.mark.parametrize("sys", remark1_systems(), ids=["MT1", "MT2", "MT3"])
@pytest.mark.parametrize("y0", [0.3, 1.7, 10.0, -4.0])
def test_simulated_arrival_is_the_first_sample_after_the_exact_settling_time(sys, y0):
    """The step halving near y = 0 neither sets y = 0 early nor late: at dt = 10 ms the first
    zero sample is exactly the first grid time at or after the quadrature's settling time."""
    dt = 0.01
    T = sys.settling_time(y0)
    _, y = sys.simulate(y0, T + 5 * dt, dt)
    assert int(np.nonzero(y == 0.0)[0][0]) == math.ceil(T / dt)


@NO_QUAD_WARNINGS
@pytest.mark.parametrize("y0", [0.5, 3.0, math.inf])
def test_mt1_settling_time_with_exponents_a_quarter_apart(y0):
    """Exponents 1.125 and 0.875 (difference exactly 0.25, an edge of the log-space rate's special case
    d == 0): still the closed form."""
    sys = MT1(2.0, 3.0, 1.125, 0.875)
    assert sys.settling_time(y0) == pytest.approx(mt1_closed_form(2.0, 3.0, 1.125, 0.875, y0), rel=1e-8)


@NO_QUAD_WARNINGS
@pytest.mark.parametrize("y0", [0.2, 0.8, 1.0])
def test_mt2_inner_settling_time_with_exponents_a_quarter_apart(y0):
    """Inside |y| < 1, MT2 with q1 = 2, q2 = 0.75 has exponents 1/q1 = 0.5 and q2 = 0.75, exactly
    0.25 apart, so the log-space rate's second term sits on the edge of its d == 0 special case
    (a mutation-testing survivor). Checked against the integral done here independently: with
    y = u^2, T = int_0^sqrt(y0) 2 du / (d1 + d2 sqrt(u)), a smooth integrand."""
    from scipy.integrate import quad

    d1, d2 = 1.5, 2.5
    sys = MT2(d1, d2, 2.0, 0.75)
    expected = quad(lambda u: 2.0 / (d1 + d2 * math.sqrt(u)), 0.0, math.sqrt(y0), epsabs=0, epsrel=1e-13)[0]
    assert sys.settling_time(y0) == pytest.approx(expected, rel=1e-9)
