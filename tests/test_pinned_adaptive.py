"""The extended laws (tdsmc.controllers.adaptive, tdsmc.controllers.scheduled) pinned: the
J_bar projection and its two update laws, the gain factor's growth and leak, the funnel and its
error transformation against finite differences, the funnel exit, the coupled saturation against
a bisection, the scheduled law against the proposed one and against a transcription of its
equations, the validators on both sides, the search spaces. Plain-Python kernels (``py_func``):
fast with the JIT on and under scripts/mutate.py. docs/adaptive.md derives the updates.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tdsmc.controllers import (
    REGISTRY,
    AdaptiveGainParams,
    AdaptiveSlidingParams,
    AdaptiveTDEParams,
    ControllerError,
    ExtendedParams,
    PPCParams,
    ProposedParams,
    ScheduledTDEParams,
)
from tdsmc.controllers import adaptive as A
from tdsmc.controllers import proposed as PR
from tdsmc.controllers import scheduled as SC
from test_pinned_controllers import (
    PROPOSED_CASES,
    SPACES,
    _described,
    _proposed_state,
    _run_kernel,
    down,
    py,
    r_ft,
    r_proposed,
    r_sign,
    up,
)

K = 1e-3
TMAX = np.array([35.0, 55.0, 30.0])
HIST = dict(qprev=[0.29, -1.41, 2.01], qprev2=[0.285, -1.405, 2.0], tausat=[10.0, -55.0, 3.0],
            tau=[12.0, -80.0, 3.0])  # fmt: skip


def _ext_state(prm, k, gam, dtau, J=None, kappa=None, acc_prev=0.0, tau2=0.0, tau3=0.0,
               yf=0.0, xf=0.0, out=0.0):  # fmt: skip
    n = 3
    base = _proposed_state(n, k, HIST["qprev"], HIST["qprev2"], HIST["tausat"], HIST["tau"], gam,
                           dtau)  # fmt: skip
    ext = np.zeros(A.N_ESTATE * n)
    vals = {A.SE_J: prm.J_bar if J is None else J, A.SE_KAPPA: 1.0 if kappa is None else kappa,
            A.SE_ACC: acc_prev, A.SE_TAU2: tau2, A.SE_TAU3: tau3, A.SE_YF: yf, A.SE_XF: xf,
            A.SE_OUT: out}  # fmt: skip
    for j, v in vals.items():
        ext[j * n : (j + 1) * n] = v
    st = np.concatenate([base, ext])
    assert st.shape == (prm.state_size(n),)
    return st


def _box(**kw):
    return dict(J_min=(0.1, 0.1, 0.05), J_max=(1.0, 1.0, 0.5), **kw)


# ------------------------------------------------------------------ rates zero: the proposed law


@pytest.mark.parametrize("cls", [AdaptiveTDEParams, AdaptiveSlidingParams, AdaptiveGainParams,
                                 PPCParams])  # fmt: skip
@pytest.mark.parametrize("case", range(len(PROPOSED_CASES)))
def test_rates_zero_give_the_proposed_law_bit_for_bit(cls, case):
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[case]
    over = dict(j_rate=0.0, gain_rate=0.0)
    if cls is PPCParams:
        over.update(rho0=1e4, rho_inf=1e4)  # a funnel so wide the transformation is ~e
    prm = cls(**over)
    st = _ext_state(prm, k, gam, dtau)
    p = prm.pack(3, K, TMAX)
    tau, st2, io = _run_kernel(A.adaptive_kernel, p, st, 0.1, q, qd, qr, qdr, qddr,
                               len(prm.internals))  # fmt: skip
    base = ProposedParams()
    tau0, st0, io0 = _run_kernel(PR.proposed_kernel, base.pack(3, K, TMAX), st[:19], 0.1, q, qd,
                                 qr, qdr, qddr, 4)  # fmt: skip
    if cls is PPCParams:
        np.testing.assert_allclose(tau, tau0, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(io[6], 1e4)  # rho
    else:
        np.testing.assert_array_equal(tau, tau0)
        np.testing.assert_array_equal(st2[:19], st0)
        np.testing.assert_array_equal(io[:4], io0)
    np.testing.assert_array_equal(io[4], prm.J_bar)
    np.testing.assert_array_equal(io[5], 1.0)
    np.testing.assert_array_equal(st2[19 + 3 * A.SE_J : 19 + 3 * A.SE_J + 3], prm.J_bar)
    # the histories the J_bar laws read: acc_k, tau_(k-1) and tau_(k-2) shifted
    np.testing.assert_array_equal(st2[19 + 3 * A.SE_TAU2 : 22 + 3 * A.SE_TAU2], HIST["tausat"])
    acc = np.array([py(PR.tde_acceleration)(p, st, 3, i, k, q[i]) for i in range(3)])
    np.testing.assert_array_equal(st2[19 + 3 * A.SE_ACC : 22 + 3 * A.SE_ACC], acc)
    assert st2[18] == k + 1


def test_j_bar_and_kappa_from_the_state_scale_the_law():
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[4]
    J, kap = (0.6, 0.3, 0.25), np.array([1.0, 2.5, 4.0])
    prm = AdaptiveGainParams(gain_rate=0.0, **_box())
    st = _ext_state(prm, k, gam, dtau, J=J, kappa=kap)
    tau, _, io = _run_kernel(A.adaptive_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr, qdr,
                             qddr, 6)  # fmt: skip
    ref_prm = ProposedParams(J_bar=J, m7=tuple(3.0 * kap), m8=tuple(3.0 * kap),
                             dW_bar=tuple(0.008 * kap))  # fmt: skip
    ref = r_proposed(ref_prm, K, TMAX, st[:19], q, qd, qr, qdr, qddr)
    np.testing.assert_allclose(tau, ref[:, 0], rtol=1e-11, atol=1e-9)
    np.testing.assert_array_equal(io[4], J)
    np.testing.assert_array_equal(io[5], kap)


# ------------------------------------------------------------------ the J_bar laws


def test_tde_law_normalised_gradient_step_and_its_filter():
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[3]
    for f_hz in (0.0, 5.0):
        prm = AdaptiveTDEParams(j_rate=0.05, j_excitation=1e-2, j_filter_hz=f_hz, **_box())
        alpha = 1.0 if f_hz == 0 else 2 * math.pi * f_hz * K / (1 + 2 * math.pi * f_hz * K)
        p = prm.pack(3, K, TMAX)
        acc_prev, tau3 = np.array([3.0, -2.0, 0.5]), np.array([5.0, -50.0, 4.0])
        yf, xf = np.array([0.1, -0.2, 0.0]), np.array([0.5, 0.0, -0.3])
        for kk in (3, 4, 9):
            st = _ext_state(prm, kk, gam, dtau, acc_prev=acc_prev, tau3=tau3, yf=yf, xf=xf)
            _, st2, _ = _run_kernel(A.adaptive_kernel, p, st, 0.1, q, qd, qr, qdr, qddr, 6)
            Jn = st2[19 + 3 * A.SE_J : 22 + 3 * A.SE_J]
            if kk < 4:  # acc_(k-1) not yet from three samples: no step
                np.testing.assert_array_equal(Jn, prm.J_bar)
                continue
            acc = np.array([py(PR.tde_acceleration)(p, st, 3, i, kk, q[i]) for i in range(3)])
            y = yf + alpha * (0.5 * (np.array(HIST["tausat"]) - tau3) - yf)
            x = xf + alpha * ((acc - acc_prev) - xf)
            Jb = np.array(prm.J_bar)
            want = np.clip(Jb + 0.05 * (y - Jb * x) * x / (1e-2 + x * x), prm.J_min, prm.J_max)
            np.testing.assert_allclose(Jn, want, rtol=1e-12)
            np.testing.assert_allclose(st2[19 + 3 * A.SE_YF : 22 + 3 * A.SE_YF], y, rtol=1e-12)
            np.testing.assert_allclose(st2[19 + 3 * A.SE_XF : 22 + 3 * A.SE_XF], x, rtol=1e-12)
            assert (Jn != Jb).any()
    # the commanded torque's history under tde_torque = "commanded"
    prm = AdaptiveTDEParams(tde_torque="commanded", **_box())
    st = _ext_state(prm, 5, gam, dtau)
    _, st2, _ = _run_kernel(A.adaptive_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr, qdr, qddr, 6)
    np.testing.assert_array_equal(st2[19 + 3 * A.SE_TAU2 : 22 + 3 * A.SE_TAU2], HIST["tau"])


def test_sliding_law_step():
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[3]
    prm = AdaptiveSlidingParams(j_rate=0.2, j_excitation=1e-3, **_box())
    p = prm.pack(3, K, TMAX)
    for kk in (2, 3, 7):
        st = _ext_state(prm, kk, gam, dtau)
        tau, st2, io = _run_kernel(A.adaptive_kernel, p, st, 0.1, q, qd, qr, qdr, qddr, 6)
        Jn = st2[19 + 3 * A.SE_J : 22 + 3 * A.SE_J]
        Jb = np.array(prm.J_bar)
        if kk < 3:
            np.testing.assert_array_equal(Jn, Jb)
            continue
        u = (tau - io[2]) / Jb
        r = np.clip(-io[0] * u / (K * (1e-3 + u * u)), -1.0, 1.0)
        np.testing.assert_allclose(Jn, np.clip(Jb * (1 + 0.2 * r), prm.J_min, prm.J_max), rtol=1e-12)
        assert (Jn != Jb).any()


def test_sliding_law_step_inside_its_clip_and_its_box():
    """With a large regularisation the rate ``r`` is inside (-1, 1) and the new J_bar inside its
    box on every joint, so the step's value itself is checked (the case above clips both)."""
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[3]
    prm = AdaptiveSlidingParams(j_rate=0.2, j_excitation=1e5, **_box())
    st = _ext_state(prm, 7, gam, dtau)
    tau, st2, io = _run_kernel(A.adaptive_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr, qdr,
                               qddr, 6)  # fmt: skip
    Jb = np.array(prm.J_bar)
    u = (tau - io[2]) / Jb
    r = -io[0] * u / (K * (1e5 + u * u))
    assert (np.abs(r) < 1.0).all() and (np.abs(r) > 1e-3).all()
    want = Jb * (1.0 + 0.2 * r)
    assert ((want > prm.J_min) & (want < prm.J_max)).all()
    np.testing.assert_allclose(st2[19 + 3 * A.SE_J : 22 + 3 * A.SE_J], want, rtol=1e-12)


def test_the_torque_history_moves_by_one_sample():
    """After a sample, tau_(k-2) is the old tau_(k-1) and tau_(k-1) the one this sample read
    (the applied torque by default, the commanded one under tde_torque = "commanded"): law 1's
    torque difference of the next sample is built from them."""
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[3]
    tau2 = np.array([7.0, -9.0, 1.5])
    for mode, tau_1 in (("applied", HIST["tausat"]), ("commanded", HIST["tau"])):
        prm = AdaptiveTDEParams(tde_torque=mode, **_box())
        st = _ext_state(prm, 6, gam, dtau, tau2=tau2, tau3=np.array([1.0, 2.0, 3.0]))
        _, st2, _ = _run_kernel(A.adaptive_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr,
                                qdr, qddr, 6)  # fmt: skip
        np.testing.assert_array_equal(st2[19 + 3 * A.SE_TAU3 : 22 + 3 * A.SE_TAU3], tau2)
        np.testing.assert_array_equal(st2[19 + 3 * A.SE_TAU2 : 22 + 3 * A.SE_TAU2], tau_1)


@pytest.mark.parametrize("cls", [AdaptiveTDEParams, AdaptiveSlidingParams, AdaptiveGainParams,
                                 PPCParams])  # fmt: skip
def test_every_float_setting_refuses_a_non_finite_value_as_such(cls):
    """NaN and +-inf are refused as not finite, with the field named, whatever its range (a
    range check alone would let inf through a one-sided bound, or name the wrong fault)."""
    own = [n for n, f in cls.model_fields.items()
           if f.annotation is float and n not in ProposedParams.model_fields]  # fmt: skip
    assert {"j_rate", "j_min_ratio", "j_max_ratio", "gain_rate", "gain_leak"} <= set(own)
    for name in own:
        for bad in (math.nan, math.inf, -math.inf):
            with pytest.raises(ControllerError, match=rf"{cls.__name__}\.{name}: got .*; expected a finite number"):
                cls(**{name: bad})


def test_projection():
    pj = py(A._project)
    assert pj(0.5, 0.1, 1.0, 0.3) == 0.5
    assert pj(2.0, 0.1, 1.0, 0.3) == 1.0 and pj(-2.0, 0.1, 1.0, 0.3) == 0.1
    assert pj(1.0, 0.1, 1.0, 0.3) == 1.0 and pj(0.1, 0.1, 1.0, 0.3) == 0.1
    for bad in (math.nan, math.inf, -math.inf):
        assert pj(bad, 0.1, 1.0, 0.3) == 0.3


# ------------------------------------------------------------------ the gain factor


def test_kappa_grows_outside_the_layer_and_leaks_inside():
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[4]
    for layer in (1e-3, 1e3):
        prm = AdaptiveGainParams(gain_rate=50.0, gain_leak=20.0, gain_layer=layer, gain_min=0.5,
                                 gain_max=3.0)  # fmt: skip
        kap = np.array([1.0, 2.9999, 0.5001])
        st = _ext_state(prm, k, gam, dtau, kappa=kap)
        _, st2, io = _run_kernel(A.adaptive_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr, qdr,
                                 qddr, 6)  # fmt: skip
        a = np.abs(io[0])
        grow = kap + K * 50.0 * (a / layer - 1.0)
        leak = kap - K * 20.0 * (kap - 0.5)
        want = np.clip(np.where(a > layer, grow, leak), 0.5, 3.0)
        np.testing.assert_allclose(st2[19 + 3 * A.SE_KAPPA : 22 + 3 * A.SE_KAPPA], want, rtol=1e-13)
        assert (a > layer).all() if layer < 1 else (a <= layer).all()


# ------------------------------------------------------------------ the funnel


def test_funnel_and_its_derivatives():
    for t in (0.0, 0.3, 2.0):
        rho, rd, rdd = py(A.funnel)(t, 0.3, 0.02, 2.0)
        f = lambda s: (0.3 - 0.02) * math.exp(-2.0 * s) + 0.02  # noqa: E731
        assert rho == pytest.approx(f(t), rel=1e-15)
        h = 1e-5
        assert rd == pytest.approx((f(t + h) - f(t - h)) / (2 * h), rel=1e-8)
        assert rdd == pytest.approx((f(t + h) - 2 * f(t) + f(t - h)) / h**2, rel=1e-4)
    prm = PPCParams(rho0=(0.3, 0.5, 0.2), rho_inf=(0.02, 0.1, 0.2), l=(2.0, 1.0, 3.0))
    w = prm.funnel_width([0.0, 1.0], 3)
    np.testing.assert_allclose(w[0], [0.3, 0.5, 0.2])
    np.testing.assert_allclose(w[1], [0.28 * math.exp(-2) + 0.02, 0.4 * math.exp(-1) + 0.1, 0.2])


def test_transformed_error_against_finite_differences():
    """eps = rho atanh(e / rho), eps' its time derivative, eps'' = b e'' + c with b = 1 / w."""
    rho_f = lambda s: (0.3 - 0.02) * math.exp(-2.0 * s) + 0.02  # noqa: E731
    e_f = lambda s: 0.1 - 0.4 * s + 1.5 * s * s  # noqa: E731  (e'' = 3)
    ed_f = lambda s: -0.4 + 3.0 * s  # noqa: E731
    eps_f = lambda s: rho_f(s) * math.atanh(e_f(s) / rho_f(s))  # noqa: E731
    for t in (0.0, 0.05, 0.12):
        rho, rd, rdd = py(A.funnel)(t, 0.3, 0.02, 2.0)
        eps, epsd, w, c_b = py(A._transformed_error)(e_f(t), ed_f(t), rho, rd, rdd, A.XI_MAX)
        assert eps == pytest.approx(eps_f(t), rel=1e-13)
        h = 1e-5
        assert epsd == pytest.approx((eps_f(t + h) - eps_f(t - h)) / (2 * h), rel=1e-7)
        xi = e_f(t) / rho
        assert w == pytest.approx(1 - xi * xi, rel=1e-14)
        h = 1e-4
        epsdd = (eps_f(t + h) - 2 * eps_f(t) + eps_f(t - h)) / h**2
        assert (3.0 + c_b) / w == pytest.approx(epsdd, rel=1e-5)
    # clipped at the edge
    eps, _, w, _ = py(A._transformed_error)(0.5, 0.0, 0.3, 0.0, 0.0, A.XI_MAX)
    assert eps == pytest.approx(0.3 * math.atanh(A.XI_MAX)) and w == pytest.approx(1 - A.XI_MAX**2)
    eps, _, _, _ = py(A._transformed_error)(-0.5, 0.0, 0.3, 0.0, 0.0, A.XI_MAX)
    assert eps == pytest.approx(-0.3 * math.atanh(A.XI_MAX))
    assert A.XI_MAX == 1.0 - 1e-6


def test_ppc_kernel_inside_and_leaving_the_funnel():
    prm = PPCParams(rho0=0.3, rho_inf=0.02, l=2.0)
    p = prm.pack(3, K, TMAX)
    t = 0.1
    rho = (0.3 - 0.02) * math.exp(-0.2) + 0.02
    edge = A.XI_MAX * rho
    gam, dtau = [0.01, -0.02, 0.03], [0.5, -0.5, 0.2]
    qr, qdr, qddr = np.zeros(3), np.zeros(3), np.array([0.5, -1.0, 0.0])
    q = np.array([0.05, -down(edge), edge])  # inside, just inside, on the edge (= outside)
    qd = np.array([0.1, -0.1, 0.0])
    st = _ext_state(prm, 6, gam, dtau)
    tau, st2, io = _run_kernel(A.adaptive_kernel, p, st, t, q, qd, qr, qdr, qddr, 8)
    out = st2[19 + 3 * A.SE_OUT : 22 + 3 * A.SE_OUT]
    assert out.tolist() == [0.0, 0.0, 1.0]
    np.testing.assert_allclose(io[6], rho, rtol=1e-15)
    rd, rdd = -2.0 * (rho - 0.02), 4.0 * (rho - 0.02)
    for i in (0, 1):  # the law on the transformed error: J z'' = tau_z mapped back
        eps, epsd, w, c_b = py(A._transformed_error)(q[i], qd[i], rho, rd, rdd, A.XI_MAX)
        assert io[7, i] == eps
        zq, zqd = q.copy(), qd.copy()
        zq[i], zqd[i] = eps, epsd
        z = r_proposed(ProposedParams(), K, TMAX, st[:19], zq, zqd, qr, qdr, np.zeros(3))
        tau_z = z[i, 0] - z[i, 4]  # eq. (52) on z without W_hat and qdd_d
        acc = py(PR.tde_acceleration)(p, st, 3, i, 6.0, q[i])
        W = HIST["tausat"][i] - prm.J_bar[i] * acc
        want = W + prm.J_bar[i] * qddr[i] + tau_z * w - prm.J_bar[i] * c_b
        assert tau[i] == pytest.approx(want, rel=1e-11)
        assert io[0, i] == pytest.approx(z[i, 2], rel=1e-11) and io[2, i] == pytest.approx(W, rel=1e-12)
        tsat = min(max(tau[i], -TMAX[i]), TMAX[i])
        assert st2[15 + i] == pytest.approx((tsat - tau[i]) / w, rel=1e-12)  # the excess, in z
    # the joint that left: its auxiliary system restarted, the plain law on its error
    assert io[7, 2] == edge
    st_ref = st.copy()
    st_ref[12 + 2], st_ref[15 + 2] = 0.0, 0.0
    ref = r_proposed(ProposedParams(), K, TMAX, st_ref[:19], q, qd, qr, qdr, qddr)
    assert tau[2] == pytest.approx(ref[2, 0], rel=1e-12)
    # once out, always out (even back inside)
    st3 = st2.copy()
    st3[18] = 6.0
    _, st4, io4 = _run_kernel(A.adaptive_kernel, p, st3, t, np.zeros(3), qd, qr, qdr, qddr, 8)
    assert st4[19 + 3 * A.SE_OUT + 2] == 1.0 and io4[7, 2] == 0.0
    # a NaN error is passed on, not counted as leaving
    st5 = _ext_state(prm, 6, gam, dtau)
    _, st6, _ = _run_kernel(A.adaptive_kernel, p, st5, t, np.array([math.nan, 0, 0]), qd, qr, qdr,
                            qddr, 8)  # fmt: skip
    assert st6[19 + 3 * A.SE_OUT] == 0.0 and st6[12] != 0.0


# ------------------------------------------------------------------ parameters


def test_extended_validators_both_sides():
    ok = [dict(j_rate=1.0), dict(j_rate=0.0), dict(j_min_ratio=1.0), dict(j_max_ratio=1.0),
          dict(j_max_ratio=down(2.0)), dict(gain_min=1.0, gain_max=1.0), dict(j_filter_hz=0.0),
          dict(J_min=(0.4, 0.4, 0.2), J_max=(0.4, 0.4, 0.2)), dict(gain_leak=0.0)]  # fmt: skip
    for kw in ok:
        AdaptiveTDEParams(**kw)
    bad = {
        "j_rate": [up(1.0), -1e-9], "j_min_ratio": [0.0, up(1.0)], "j_max_ratio": [down(1.0), 2.0],
        "j_filter_hz": [-1e-9], "gain_rate": [-1e-9], "gain_leak": [-1e-9], "j_excitation": [0.0],
    }  # fmt: skip
    for f, vs in bad.items():
        for v in vs:
            with pytest.raises(ControllerError, match=rf"^AdaptiveTDEParams.{f}: got"):
                AdaptiveTDEParams(**{f: v})
    with pytest.raises(ControllerError) as ei:
        AdaptiveTDEParams(J_min=(0.4, 0.4), J_max=(1.0,) * 4, gain_min=up(1.0), gain_max=5.0)
    assert str(ei.value).splitlines() == [
        "AdaptiveTDEParams.J_min: got 2 entries; expected 3, one per J_bar entry",
        "AdaptiveTDEParams.J_max: got 4 entries; expected 3, one per J_bar entry",
        "AdaptiveTDEParams.gain_min, gain_max: got 1.0000000000000002, 5.0; expected gain_min <= 1"
        " <= gain_max (kappa starts at 1)",
    ]
    with pytest.raises(ControllerError, match=r"gain_max: got 0\.5, 0\.9999999999999999; expected"):
        AdaptiveGainParams(gain_min=0.5, gain_max=down(1.0))
    with pytest.raises(ControllerError) as ei:
        AdaptiveTDEParams(J_min=(0.4, up(0.4), 0.2))
    assert str(ei.value) == ("AdaptiveTDEParams.J_bar: got J_bar[1] = 0.4; expected J_min[1] = "
                             "0.4000000000000001 <= J_bar[1] <= J_max[1] = 0.4")  # fmt: skip
    with pytest.raises(ControllerError, match=r"J_bar\[2\] = 0\.2; expected J_min\[2\] = 0\.1 <="):
        AdaptiveTDEParams(J_min=(0.1, 0.1, 0.1), J_max=(1.0, 1.0, down(0.2)))
    assert (AdaptiveTDEParams().j_rate, AdaptiveSlidingParams().j_rate) == (0.01, 0.001)
    assert AdaptiveTDEParams().j_filter_hz == 5.0 and AdaptiveGainParams().gain_rate == 1.0
    assert ExtendedParams().j_rate == 0.0 and ExtendedParams().gain_rate == 0.0


def test_extended_pack_init_and_warning():
    prm = AdaptiveTDEParams(j_rate=0.02, j_excitation=3e-6, j_filter_hz=5.0, gain_rate=2.0,
                            gain_leak=3.0, gain_layer=0.2, gain_min=0.5, gain_max=4.0, **_box())  # fmt: skip
    p = prm.pack(3, 2e-3, TMAX)
    v = 13 * 3 + 19
    assert p.shape == ((13 + 5) * 3 + 19 + 11,)
    assert p[v : v + 3].tolist() == [0.1, 0.1, 0.05] and p[v + 3 : v + 6].tolist() == [1.0, 1.0, 0.5]
    assert p[v + 6 : v + 9].tolist() == [1.0] * 3 and p[v + 12 : v + 15].tolist() == [0.0] * 3
    w = 2 * math.pi * 5.0 * 2e-3
    assert p[v + 15 :].tolist() == [1.0, 0.02, 3e-6, 2.0, 3.0, 0.2, 0.5, 4.0, 0.0, A.XI_MAX,
                                    pytest.approx(w / (1 + w), rel=1e-15)]  # fmt: skip
    assert AdaptiveSlidingParams(**_box()).pack(3, 1e-3, TMAX)[v + 15] == 2.0
    assert A._filter_alpha(0.0, 1e-3) == 1.0 and A._filter_alpha(-1.0, 1e-3) == 1.0
    st = prm.init(3)
    assert st.shape == (19 + 24,)
    assert st[19 : 22].tolist() == [0.4, 0.4, 0.2] and st[19 + 12 : 22 + 12].tolist() == [1.0] * 3
    assert not st[:19].any() and not st[22 : 19 + 12].any() and not st[22 + 12 :].any()
    with pytest.raises(ControllerError, match=r"J_bar: got 3 entries; expected n_dof = 2"):
        prm.init(2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        AdaptiveTDEParams(j_rate=0.0).pack(3, 1e-3, TMAX)  # no adaptation asked: no warning
        AdaptiveTDEParams(**_box()).pack(3, 1e-3, TMAX)
    for kw in ({}, {"J_min": (0.1, 0.1, 0.1)}, {"J_max": (1.0, 1.0, 1.0)}):
        with pytest.warns(UserWarning, match="J_bar does not adapt"):
            p = AdaptiveTDEParams(**kw).pack(3, 1e-3, TMAX)
    assert p[v : v + 3].tolist() == [0.4, 0.4, 0.2]  # the box is the point J_bar (low side)


def test_ppc_funnel_shape_both_sides():
    PPCParams(rho0=0.3, rho_inf=0.3)
    PPCParams(rho0=(0.3, 0.2, 0.1), rho_inf=0.1)
    for kw in (dict(rho0=0.3, rho_inf=up(0.3)), dict(rho0=(0.3, 0.2, 0.1), rho_inf=0.15),
               dict(rho0=0.1, rho_inf=(0.05, 0.2))):  # fmt: skip
        with pytest.raises(ControllerError, match=r"^PPCParams.rho_inf: got .*narrows"):
            PPCParams(**kw)
    # sizes that only meet at pack: checked there
    odd = PPCParams(rho0=(0.3, 0.2), rho_inf=(0.1, 0.3, 0.1))
    with pytest.raises(ControllerError):
        odd.pack(3, 1e-3, TMAX)
    p = PPCParams(rho0=(0.3, 0.5, 0.2), rho_inf=0.02, l=4.0).pack(3, 1e-3, TMAX)
    v = 13 * 3 + 19
    assert p[v + 6 : v + 15].tolist() == [0.3, 0.5, 0.2, 0.02, 0.02, 0.02, 4.0, 4.0, 4.0]
    assert p[v + 15 + A.X_FUNNEL] == 1.0
    assert PPCParams.internals[-2:] == ("rho", "z")


EXTRA_SPACES = {
    "adaptive_tde": [("j_rate", "log-uniform", 1e-4, 0.1), ("j_excitation", "log-uniform", 1e-9, 1e-3),
                     ("j_max_ratio", "uniform", 1.0, 1.9)],
    "adaptive_s": [("j_rate", "log-uniform", 1e-5, 0.01), ("j_excitation", "log-uniform", 1e-9, 1e-3),
                   ("j_max_ratio", "uniform", 1.0, 1.9)],
    "adaptive_gain": [("gain_rate", "log-uniform", 0.01, 100.0), ("gain_leak", "log-uniform", 0.01, 100.0),
                      ("gain_layer", "log-uniform", 1e-5, 1e-1), ("gain_max", "log-uniform", 1.0, 100.0)],
    "ppc": [("l", "log-uniform", 0.1, 20.0)],
    "scheduled_tde": [("beta", "uniform", 0.3, 1.0)],
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(EXTRA_SPACES))
def test_extended_search_spaces(name):
    space = REGISTRY[name].search_space
    assert _described(space) == SPACES["proposed"] + EXTRA_SPACES[name]
    assert space.not_tuned.startswith(REGISTRY["proposed"].search_space.not_tuned + "; ")
    rng = np.random.default_rng(5)
    for u in [np.zeros(len(space.dims)), np.ones(len(space.dims)), *rng.random((10, len(space.dims)))]:
        REGISTRY[name](**space.fields(space.from_unit(u)))


# ------------------------------------------------------------------ the scheduled law


def r_saturate_coupled(M0, beta, tau1, du, tmax):
    """The largest alpha in [0, 1] (bisection) keeping every free joint within its limit, a
    joint at its limit and pushed outwards held (its step zero)."""
    n = len(du)
    dua = du.copy()
    for i in range(n):
        if abs(tau1[i]) >= tmax[i] and (M0[i] @ du) * tau1[i] > 0:
            dua[i] = 0.0
    free = np.abs(tau1) < tmax
    jd = beta * (M0 @ dua)

    def ok(a):
        t = tau1 + a * jd
        return bool(np.all(np.abs(t[free]) <= tmax[free] * (1 + 1e-15)))

    if ok(1.0):
        a = 1.0
    else:
        lo, hi = 0.0, 1.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        a = lo
    return np.clip(tau1 + a * jd, -tmax, tmax), a * dua, jd


@pytest.mark.parametrize("case", [
    ([0.0, 0.0, 0.0], [1.0, -2.0, 0.5]),        # no limit reached
    ([20.0, 0.0, 0.0], [50.0, 10.0, 0.0]),      # joint 0 would pass +35: all scaled
    ([0.0, -40.0, 0.0], [0.0, -60.0, 20.0]),    # joint 1 would pass -55
    ([35.0, 0.0, 0.0], [30.0, 5.0, -4.0]),      # joint 0 at its limit, pushed out: held
    ([35.0, 0.0, 0.0], [-30.0, 5.0, -4.0]),     # at its limit, pulled back in: free
    ([-30.0, 54.0, 29.0], [-10.0, 30.0, 30.0]), # several at once, both signs
])  # fmt: skip
def test_coupled_saturation_against_a_bisection(case):
    M0 = np.array([[2.0, 0.4, 0.1], [0.4, 1.0, -0.2], [0.1, -0.2, 0.5]])
    beta = 0.7
    tau1, du = np.array(case[0]), np.array(case[1])
    tau, dua, jdu = np.empty(3), np.empty(3), np.empty(3)
    py(SC.saturate_coupled)(M0, beta, tau1, du, TMAX, tau, dua, jdu, 3)
    r_tau, r_dua, r_jd = r_saturate_coupled(M0, beta, tau1, du, TMAX)
    np.testing.assert_allclose(jdu, r_jd, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(tau, r_tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(dua, r_dua, rtol=1e-9, atol=1e-12)
    assert (np.abs(tau) <= TMAX).all()


def r_scheduled(prm, M0, st, q, qd, qr, qdr, qddr):
    """The scheduled law (module docstring of tdsmc.controllers.scheduled), transcribed."""
    n = 3
    J = np.asarray(prm.J_bar)
    k = st[18]
    sc = 19
    x = st[sc : sc + n]
    tau1 = st[6:9] if prm.tde_torque == "applied" else st[9:12]
    acc = (q - 2 * st[0:3] + st[3:6]) / K**2 if k >= 3 else np.zeros(n)
    u = np.empty(n)
    gams, Ss = np.empty(n), np.empty(n)
    for i in range(n):
        aux = (2.0, 2.0, prm.l3, prm.l4, prm.a1, prm.r1, prm.h1)
        g = st[12 + i]
        if k >= 1:
            g = g + K * ((-50.0 * g - 0.001 * r_sign(g)) / J[i] + x[i] - r_ft(g, *aux))
        e, ed = q[i] - qr[i], qd[i] - qdr[i]
        eps5, eps6 = PR.near_zero_coefficients(5.0, 5.0, prm.l5, prm.l6, prm.chi)
        gg, dg, _ = py(PR.surface_term)(e, 5.0, 5.0, prm.l5, prm.l6, prm.a2, prm.r2, prm.h2, prm.chi,
                                        eps5, eps6)  # fmt: skip
        S = ed - g + gg
        tau_r = -0.008 * r_sign(S) - r_ft(S, 3.0, 3.0, prm.l7, prm.l8, prm.a3, prm.r3, prm.h3)
        u[i] = qddr[i] - r_ft(g, *aux) - dg * ed + (tau_r - 50.0 * g - 0.001 * r_sign(g)) / J[i]
        gams[i], Ss[i] = g, S
    tau, dua, jd = r_saturate_coupled(M0, prm.beta, tau1, u - acc, TMAX)
    W = tau1 - prm.beta * (M0 @ acc)
    demand = tau1 + prm.beta * (M0 @ (u - acc))  # the whole step, no joint held, not scaled
    return tau, tau1 + jd, gams, Ss, W, dua - (u - acc), demand


@pytest.mark.parametrize("tausat", [[10.0, -50.0, 3.0], [35.0, -55.0, 3.0], [-35.0, 55.0, -30.0]])
@pytest.mark.parametrize("case", range(len(PROPOSED_CASES)))
def test_scheduled_kernel_against_its_equations(case, tausat):
    """Also at the limits: a joint there may be held, and ``tau_demand`` (the last internal,
    which the saturation metric counts) is still the torque of the whole commanded step."""
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[case]
    q, qd, qr, qdr, qddr = map(np.asarray, (q, qd, qr, qdr, qddr))
    prm = ScheduledTDEParams(beta=0.8)
    assert prm.internals[-1] == "tau_demand"
    M0 = np.array([[0.5, 0.05, 0.02], [0.05, 0.45, -0.03], [0.02, -0.03, 0.25]])
    st = np.zeros(prm.state_size(3))
    st[:19] = _proposed_state(3, k, HIST["qprev"], HIST["qprev2"], tausat,
                              [12.0, -80.0, 3.0], gam, dtau)  # fmt: skip
    st[19:22] = [0.3, -0.1, 0.0]  # the last sample's acceleration deficit
    tau, st2, io = _run_kernel(SC.scheduled_kernel, prm.pack(3, K, TMAX), st, 0.1, q, qd, qr, qdr,
                               qddr, len(prm.internals), M0=M0)  # fmt: skip
    r_tau, r_cmd, r_g, r_S, r_W, r_x, r_demand = r_scheduled(prm, M0, st, q, qd, qr, qdr, qddr)
    np.testing.assert_allclose(io[4], r_demand, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(tau, r_tau, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(io[0], r_S, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(io[1], r_g, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(io[2], r_W, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(st2[9:12], r_cmd, rtol=1e-11, atol=1e-9)  # tau_cmd
    np.testing.assert_allclose(st2[6:9], r_tau, rtol=1e-9, atol=1e-8)  # tau_SAT
    np.testing.assert_allclose(st2[15:18], r_tau - r_cmd, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(st2[12:15], r_g, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(st2[19:22], r_x, rtol=1e-9, atol=1e-8)
    np.testing.assert_array_equal(st2[0:3], q)
    np.testing.assert_array_equal(st2[3:6], st[0:3])
    assert st2[18] == k + 1


def test_some_case_above_held_a_joint():
    """The cases at the limits exercise the held branch of tau_demand (checked here on its own,
    whatever order the tests run in)."""
    held = []
    for tausat in ([35.0, -55.0, 3.0], [-35.0, 55.0, -30.0]):
        for case in range(len(PROPOSED_CASES)):
            k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[case]
            q, qd, qr, qdr, qddr = map(np.asarray, (q, qd, qr, qdr, qddr))
            prm = ScheduledTDEParams(beta=0.8)
            M0 = np.array([[0.5, 0.05, 0.02], [0.05, 0.45, -0.03], [0.02, -0.03, 0.25]])
            st = np.zeros(prm.state_size(3))
            st[:19] = _proposed_state(3, k, HIST["qprev"], HIST["qprev2"], tausat,
                                      [12.0, -80.0, 3.0], gam, dtau)  # fmt: skip
            st[19:22] = [0.3, -0.1, 0.0]
            _, r_cmd, *_, r_demand = r_scheduled(prm, M0, st, q, qd, qr, qdr, qddr)
            if not np.allclose(r_cmd, r_demand, rtol=1e-11, atol=1e-9):
                held.append(case)
    assert held, "no case at the limits held a joint"


@pytest.mark.parametrize("case", range(len(PROPOSED_CASES)))
@pytest.mark.parametrize("beta", [0.7, 1.3])
def test_scheduled_with_a_diagonal_model_is_the_proposed_law(case, beta):
    k, q, qd, qr, qdr, qddr, gam, dtau = PROPOSED_CASES[case]
    prop = ProposedParams(psi_form="printed", tde_torque="commanded")
    sched = ScheduledTDEParams(beta=beta, psi_form="printed", tde_torque="commanded")
    big = np.full(3, 1e6)
    M0 = np.diag(np.asarray(prop.J_bar)) / beta
    st = _proposed_state(3, k, HIST["qprev"], HIST["qprev2"], HIST["tausat"], HIST["tau"], gam, dtau)
    sst = np.zeros(sched.state_size(3))
    sst[:19] = st
    sst[19:22] = np.asarray(dtau) / np.asarray(prop.J_bar)
    tau0, st0, io0 = _run_kernel(PR.proposed_kernel, prop.pack(3, K, big), st, 0.1, q, qd, qr, qdr,
                                 qddr, 4)  # fmt: skip
    tau1, st1, io1 = _run_kernel(SC.scheduled_kernel, sched.pack(3, K, big), sst, 0.1, q, qd, qr,
                                 qdr, qddr, 5, M0=M0)  # fmt: skip
    np.testing.assert_allclose(tau1, tau0, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(io1[:4], io0, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(io1[4], tau1)  # far from the limits: the demand is the torque
    np.testing.assert_allclose(st1[:19], st0, rtol=1e-10, atol=1e-10)


def test_scheduled_params():
    for b in (1e-9, 1.0, down(2.0)):
        assert ScheduledTDEParams(beta=b).beta == b
    for b in (0.0, 2.0, -1.0, math.inf):
        with pytest.raises(ControllerError, match=r"^ScheduledTDEParams.beta: got"):
            ScheduledTDEParams(beta=b)
    assert ScheduledTDEParams().beta == 0.7
    p = ScheduledTDEParams(beta=0.9).pack(3, 1e-3, TMAX)
    assert p.shape == (13 * 3 + 19 + 1,) and p[-1] == 0.9
    assert ScheduledTDEParams().state_size(3) == 19 + 18 and ScheduledTDEParams().state_size(2) == 25
    assert ScheduledTDEParams.model_terms == "inertia" and ScheduledTDEParams.uses_model
