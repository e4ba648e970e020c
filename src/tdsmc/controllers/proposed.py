"""The proposed controller (section 3): TDE + NFTSM surface + fixed-time reaching law + auxiliary
saturation system.

Per joint i, at each sample t_k = k K (K the sampling period = the TDE delay):

* TDE, eqs. (27)-(28): ``W_hat = tau_SAT(t-K) - J_bar acc(t-K)`` with
  ``acc(t-K) = (q_k - 2 q_{k-1} + q_{k-2}) / K^2`` for t > T = 2K, 0 before (ambiguities 1, 2).
* Auxiliary system, eq. (31), advanced by explicit Euler at the control rate with the previous
  sample's ``Delta_tau = tau_SAT - tau`` (eq. 32; ambiguity 9)::

      gamma' = -J_bar^-1 zeta gamma - J_bar^-1 xi sign(gamma) - P(gamma)^-1 (m3 [gamma]^n3 + m4 [gamma]^n4)
               + J_bar^-1 Delta_tau

* Surface, eq. (47), with ``phi1 = e``, ``phi2 = e' - gamma``: ``S = phi2 + g(phi1)``,
  ``g = P(phi1)^-1 (m5 [phi1]^n5 + m6 [phi1]^n6)`` for |phi1| > chi and
  ``g = P(phi1)^-1 (eps5 phi1 + eps6 [phi1]^2)`` inside (ambiguities 5, 6).
* ``Psi = dg/dphi1 * phi1'`` with ``phi1' = e'`` (the exact derivative; ambiguity 5).
* Control, eq. (52): ``tau = tau_eq + tau_r``,
  ``tau_eq = W_hat + J_bar (qdd_d - Psi) - zeta gamma - xi sign(gamma) - J_bar P(gamma)^-1 (...)``,
  ``tau_r = -dW_bar sign(S) - P(S)^-1 (m7 [S]^n7 + m8 [S]^n8)``.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from .._jit import njit, njit_inline
from .base import ControllerError, ControllerParams, PerJoint, PositiveFloat
from .common import (
    exp_log_power,
    ft_term,
    log_abs,
    p_gain,
    p_gain_slope,
    sgn,
    switched_exponent_down,
    switched_exponent_up,
)
from .search import Choice, Float, SearchSpace

# packed layout: per-joint vectors (each n long), then scalars
(V_JBAR, V_ZETA, V_XI, V_M3, V_M4, V_M5, V_M6, V_M7, V_M8, V_DW, V_TAUMAX, V_EPS5, V_EPS6) = range(
    13
)
N_VEC = 13
(S_L3, S_L4, S_A1, S_R1, S_H1, S_L5, S_L6, S_A2, S_R2, S_H2, S_CHI, S_L7, S_L8, S_A3, S_R3, S_H3,
 S_K, S_TDE_APPLIED, S_PSI_EXACT) = range(19)  # fmt: skip
N_SCALAR = 19

# state layout: q_{k-1}, q_{k-2}, tau_SAT_{k-1}, tau_{k-1}, gamma, Delta_tau_{k-1} (each n), k
ST_QPREV, ST_QPREV2, ST_TAUSAT, ST_TAU, ST_GAMMA, ST_DTAU = range(6)


def near_zero_coefficients(m5, m6, l5, l6, chi):
    """eps5, eps6 of eq. (47) with n5 = 1/l5 and n6 = l6 (the |phi1| < 1 exponents; ambiguity 6).

    With these the two branches of the surface term meet at |phi1| = chi with equal value and slope.
    """
    n5 = 1.0 / l5
    n6 = l6
    eps5 = m5 * (2.0 - n5) * chi ** (n5 - 1.0) + m6 * (2.0 - n6) * chi ** (n6 - 1.0)
    eps6 = m5 * (n5 - 1.0) * chi ** (n5 - 2.0) + m6 * (n6 - 1.0) * chi ** (n6 - 2.0)
    return eps5, eps6


class ProposedParams(ControllerParams):
    """Parameters of the proposed controller; defaults are the paper's Table 1.

    Per-joint gains accept one number (all joints) or one per joint. ``tde_torque`` and
    ``psi_form`` select the readings of ambiguities 1 and 5 (defaults: the derived ones).
    """

    name: ClassVar[str] = "proposed"
    uses_model: ClassVar[bool] = False
    internals: ClassVar[tuple[str, ...]] = ("S", "gamma", "W_hat", "Psi")

    J_bar: tuple[PositiveFloat, ...] = Field(
        (0.4, 0.4, 0.2), min_length=1, description="TDE gain diag, eq. (26)"
    )
    zeta_bar: PerJoint = Field(50.0, description="auxiliary linear gain, eq. (31)")
    xi_bar: PerJoint = Field(0.001, description="auxiliary sign gain, eq. (31)")
    m3: PerJoint = 2.0
    m4: PerJoint = 2.0
    l3: PositiveFloat = 1.5
    l4: PositiveFloat = 0.7
    a1: PositiveFloat = 0.4
    r1: PositiveFloat = 5.0
    h1: int = 2
    m5: PerJoint = 5.0
    m6: PerJoint = 5.0
    l5: PositiveFloat = 1.25
    l6: PositiveFloat = 0.8
    a2: PositiveFloat = 0.4
    r2: PositiveFloat = 5.0
    h2: int = 2
    chi: PositiveFloat = 1e-5
    m7: PerJoint = 3.0
    m8: PerJoint = 3.0
    l7: PositiveFloat = 1.25
    l8: PositiveFloat = 0.8
    a3: PositiveFloat = 0.3
    r3: PositiveFloat = 100.0
    h3: int = 4
    dW_bar: PerJoint = Field(0.008, description="TDE error bound Delta W bar, eq. (52)")
    tde_torque: Literal["applied", "commanded"] = "applied"
    psi_form: Literal["exact", "printed"] = "exact"

    @model_validator(mode="after")
    def _paper_conditions(self):
        errs = []
        cls = type(self).__name__  # ProposedParams, or a subclass (controllers.adaptive)
        for k in ("a1", "a2", "a3"):
            v = getattr(self, k)
            if not 0.0 < v < 1.0:
                errs.append(f"{cls}.{k}: got {v!r}; expected 0 < {k} < 1 (Theorem 1)")
        for k in ("h1", "h2", "h3"):
            v = getattr(self, k)
            if v <= 0 or v % 2:
                errs.append(f"{cls}.{k}: got {v!r}; expected an even positive integer")
        for k in ("l3", "l5", "l7"):
            v = getattr(self, k)
            if not v > 1.0:
                errs.append(f"{cls}.{k}: got {v!r}; expected {k} > 1")
        for k in ("l4", "l6", "l8"):
            v = getattr(self, k)
            if not 0.5 < v < 1.0:
                errs.append(f"{cls}.{k}: got {v!r}; expected 0.5 < {k} < 1")
        if self.chi >= 1.0:
            errs.append(
                f"{cls}.chi: got {self.chi!r}; expected 0 < chi < 1 (a small constant)"
            )
        if errs:
            raise ValueError("\n".join(errs))
        return self

    def pack(self, n_dof, sample_time, tau_max):
        if len(self.J_bar) != n_dof:
            raise ControllerError(
                f"{type(self).__name__}.J_bar: got {len(self.J_bar)} entries; expected n_dof = "
                f"{n_dof}"
            )
        vecs = [np.asarray(self.J_bar, dtype=np.float64)]
        for f in ("zeta_bar", "xi_bar", "m3", "m4", "m5", "m6", "m7", "m8", "dW_bar"):
            vecs.append(self.vec(f, n_dof))
        vecs.append(np.broadcast_to(np.asarray(tau_max, dtype=np.float64), (n_dof,)).copy())
        eps5, eps6 = near_zero_coefficients(vecs[5], vecs[6], self.l5, self.l6, self.chi)
        vecs += [eps5, eps6]
        scalars = [
            self.l3, self.l4, self.a1, self.r1, self.h1,
            self.l5, self.l6, self.a2, self.r2, self.h2, self.chi,
            self.l7, self.l8, self.a3, self.r3, self.h3,
            sample_time,
            1.0 if self.tde_torque == "applied" else 0.0,
            1.0 if self.psi_form == "exact" else 0.0,
        ]  # fmt: skip
        packed = np.concatenate(vecs + [np.asarray(scalars, dtype=np.float64)])
        if packed.shape[0] != N_VEC * n_dof + N_SCALAR:  # the kernel reads this layout blindly
            raise RuntimeError(  # pragma: no cover - a layout bug, not a user error
                f"ProposedParams.pack: {packed.shape[0]} values; the layout has "
                f"{N_VEC} x {n_dof} + {N_SCALAR}"
            )
        return packed

    def state_size(self, n_dof):
        return 6 * n_dof + 1

    def settling_bounds(self, n_dof: int | None = None, inertia_max: float | None = None):
        """T_s, T_r, T_c (eqs. 50, 57, 45) and their sum, from these parameters.

        ``inertia_max`` replaces lambda_max(J_bar) in eq. (57) (the paper's literal
        lambda_max(J), ambiguity 8); by default lambda_max(J_bar) as the paper's 1.28 s needs.
        """
        from .. import fixedtime

        n = len(self.J_bar) if n_dof is None else n_dof
        m5, m6 = self.vec("m5", n), self.vec("m6", n)
        t_s = fixedtime.t_s_bound(m5, m6, self.l5, self.l6, self.a2, self.r2)
        jmax = max(self.J_bar) if inertia_max is None else inertia_max
        t_r = fixedtime.t_r_bound(
            self.vec("m7", n).min(), self.vec("m8", n).min(), self.l7, self.l8, jmax, n
        )
        t_c = fixedtime.t_c_bound(
            self.vec("m3", n).min(), self.vec("m4", n).min(), self.l3, self.l4, n
        )
        return {
            "T_s": float(t_s),
            "T_r": float(t_r),
            "T_c": float(t_c),
            "T_max": float(t_s + t_r + t_c),
        }


@njit
def surface_term(phi1, m5, m6, l5, l6, a2, r2, h2, chi, eps5, eps6):
    """g(phi1) = P^-1(phi1) f(phi1), the nonlinear term of the NFTSM surface (eq. 47), and dg/dphi1.

    ``f = m5 [phi1]^n5 + m6 [phi1]^n6`` for |phi1| > chi, ``eps5 phi1 + eps6 [phi1]^2`` otherwise.
    Returns ``(g, dg, dg_printed)``, the last one for ``psi_form="printed"`` (ambiguity 5).
    """
    return _surface_term(phi1, m5, m6, l5, l6, a2, r2, h2, chi, eps5, eps6, True)


@njit
def _surface_term(phi1, m5, m6, l5, l6, a2, r2, h2, chi, eps5, eps6, printed):
    """:func:`surface_term`; with ``printed`` False the third value is not computed (garbage)."""
    P = p_gain(phi1, a2, r2, h2)
    dP = p_gain_slope(phi1, a2, r2, h2)
    ax = abs(phi1)
    s = sgn(phi1)
    if ax > chi:
        n5 = switched_exponent_up(phi1, l5)
        n6 = switched_exponent_down(phi1, l6)
        lx = log_abs(ax)  # both powers from one logarithm (common.exp_log_power)
        p5 = exp_log_power(lx, n5)
        p6 = exp_log_power(lx, n6)
        f = m5 * (s * p5) + m6 * (s * p6)
        df = m5 * n5 * (p5 / ax) + m6 * n6 * (p6 / ax)  # |phi1|^(n - 1) = |phi1|^n / |phi1|
        f_printed = m5 * p5 + m6 * p6 if printed else 0.0
    else:
        f = eps5 * phi1 + eps6 * (s * (ax * ax))
        df = eps5 + 2.0 * eps6 * ax
        f_printed = eps5 * phi1 + eps6 * ax * ax
    g = f / P
    dg = df / P - f * dP / (P * P)
    dg_printed = df / P - f_printed * dP / (P * P)
    return g, dg, dg_printed


@njit_inline
def tde_acceleration(p, state, n, i, k, q_i):
    """The delayed acceleration of eq. (28), ``(q_k - 2 q_{k-1} + q_{k-2}) / K^2``, for t > T = 2K
    (sample k >= 3), 0 before (ambiguity 2)."""
    K = p[N_VEC * n + S_K]
    if k >= 3.0:  # t > T = 2K
        return (q_i - 2.0 * state[ST_QPREV * n + i] + state[ST_QPREV2 * n + i]) / (K * K)
    return 0.0


@njit_inline
def proposed_joint(p, state, n, i, k, q_i, e, ed, qdd_ref_i, acc, jb, m7, m8, dw, b_inv, c_b,
                   transformed):  # fmt: skip
    """The proposed law for joint ``i`` at sample ``k`` (eqs. 27, 31-33, 47, 51-52), with its
    state update; returns ``(tau, S, gamma, W_hat, Psi)``.

    ``e, ed`` are the tracking error and its rate, ``acc`` the delayed acceleration
    (:func:`tde_acceleration`), ``jb`` the TDE gain, ``m7, m8, dw`` the reaching-law gains.
    With ``transformed`` False this is eq. (52) as printed (``b_inv, c_b`` unused). With it
    True, ``e, ed`` are a transformed error ``z, z'`` with ``z'' = b e'' + c`` (the prescribed
    performance variant, :mod:`tdsmc.controllers.adaptive`; ``b_inv = 1 / b``, ``c_b = c / b``,
    which stay finite at the funnel's edge): the law is applied to ``J_bar z'' = tau_z`` and
    mapped back by ``tau = W_hat + J_bar qdd_d + (tau_z - J_bar c) / b``, the auxiliary system
    driven by the transformed excess ``b Delta_tau`` (docs/adaptive.md).
    """
    o = N_VEC * n
    K = p[o + S_K]
    tde_applied = p[o + S_TDE_APPLIED] > 0.5
    psi_exact = p[o + S_PSI_EXACT] > 0.5
    zeta = p[V_ZETA * n + i]
    xi = p[V_XI * n + i]
    m3 = p[V_M3 * n + i]
    m4 = p[V_M4 * n + i]
    # --- TDE, eqs. (27)-(28)
    tau_prev = state[ST_TAUSAT * n + i] if tde_applied else state[ST_TAU * n + i]
    w_hat = tau_prev - jb * acc
    # --- auxiliary system, eq. (31), one Euler step with the previous Delta_tau
    gamma = state[ST_GAMMA * n + i]
    if k >= 1.0:
        aux = ft_term(
            gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
        )
        gdot = (-zeta * gamma - xi * sgn(gamma) + state[ST_DTAU * n + i]) / jb - aux
        gamma = gamma + K * gdot
    aux = ft_term(
        gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
    )
    # --- surface, eq. (47)
    phi1 = e
    phi2 = ed - gamma
    g, dg, dg_printed = _surface_term(
        phi1, p[V_M5 * n + i], p[V_M6 * n + i], p[o + S_L5], p[o + S_L6], p[o + S_A2],
        p[o + S_R2], p[o + S_H2], p[o + S_CHI], p[V_EPS5 * n + i], p[V_EPS6 * n + i],
        not psi_exact,
    )  # fmt: skip
    S = phi2 + g
    psi = (dg if psi_exact else dg_printed) * ed  # phi1' = phi2 + gamma = e'
    # --- control law, eq. (52)
    reach = ft_term(S, m7, m8, p[o + S_L7], p[o + S_L8], p[o + S_A3], p[o + S_R3], p[o + S_H3])
    tau_r = -dw * sgn(S) - reach
    if transformed:
        tau_z = -(zeta * gamma + xi * sgn(gamma)) - jb * (aux + psi) + tau_r
        tau = w_hat + jb * qdd_ref_i + tau_z * b_inv - jb * c_b
    else:
        tau_eq = w_hat + jb * (qdd_ref_i - (zeta * gamma + xi * sgn(gamma)) / jb - aux - psi)
        tau = tau_eq + tau_r
    tmax = p[V_TAUMAX * n + i]
    tau_sat = min(max(tau, -tmax), tmax)
    # --- state update
    state[ST_QPREV2 * n + i] = state[ST_QPREV * n + i]
    state[ST_QPREV * n + i] = q_i
    state[ST_TAUSAT * n + i] = tau_sat
    state[ST_TAU * n + i] = tau
    state[ST_GAMMA * n + i] = gamma
    state[ST_DTAU * n + i] = (tau_sat - tau) / b_inv if transformed else tau_sat - tau
    return tau, S, gamma, w_hat, psi


@njit_inline
def proposed_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of the proposed law, eqs. (27), (28), (31)-(33), (47), (51)-(52).

    The law is written out here, not called through :func:`proposed_joint` (which the extended
    laws of :mod:`tdsmc.controllers.adaptive` share): measured on the paper's 20 s run, the
    compiled loop with the shared function took 31-33 ms against 27.7-28.5 ms with this body
    (docs/performance.md). tests/test_adaptive.py keeps the two equal bit for bit (every
    extended law with its rates at zero against this kernel).

    Internals written: S, gamma, W_hat, Psi.
    """
    n = q.shape[0]
    o = N_VEC * n
    K = p[o + S_K]
    k = state[6 * n]
    tde_applied = p[o + S_TDE_APPLIED] > 0.5
    psi_exact = p[o + S_PSI_EXACT] > 0.5
    for i in range(n):
        jb = p[V_JBAR * n + i]
        zeta = p[V_ZETA * n + i]
        xi = p[V_XI * n + i]
        m3 = p[V_M3 * n + i]
        m4 = p[V_M4 * n + i]
        # --- TDE, eqs. (27)-(28)
        if k >= 3.0:  # t > T = 2K
            acc = (q[i] - 2.0 * state[ST_QPREV * n + i] + state[ST_QPREV2 * n + i]) / (K * K)
        else:
            acc = 0.0
        tau_prev = state[ST_TAUSAT * n + i] if tde_applied else state[ST_TAU * n + i]
        w_hat = tau_prev - jb * acc
        # --- auxiliary system, eq. (31), one Euler step with the previous Delta_tau
        gamma = state[ST_GAMMA * n + i]
        if k >= 1.0:
            aux = ft_term(
                gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
            )
            gdot = (-zeta * gamma - xi * sgn(gamma) + state[ST_DTAU * n + i]) / jb - aux
            gamma = gamma + K * gdot
        aux = ft_term(
            gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
        )
        # --- surface, eq. (47)
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        phi1 = e
        phi2 = ed - gamma
        g, dg, dg_printed = _surface_term(
            phi1, p[V_M5 * n + i], p[V_M6 * n + i], p[o + S_L5], p[o + S_L6], p[o + S_A2],
            p[o + S_R2], p[o + S_H2], p[o + S_CHI], p[V_EPS5 * n + i], p[V_EPS6 * n + i],
            not psi_exact,
        )  # fmt: skip
        S = phi2 + g
        psi = (dg if psi_exact else dg_printed) * ed  # phi1' = phi2 + gamma = e'
        # --- control law, eq. (52)
        tau_eq = w_hat + jb * (qdd_ref[i] - (zeta * gamma + xi * sgn(gamma)) / jb - aux - psi)
        reach = ft_term(S, p[V_M7 * n + i], p[V_M8 * n + i], p[o + S_L7], p[o + S_L8], p[o + S_A3],
                        p[o + S_R3], p[o + S_H3])  # fmt: skip
        tau_r = -p[V_DW * n + i] * sgn(S) - reach
        tau = tau_eq + tau_r
        tmax = p[V_TAUMAX * n + i]
        tau_sat = min(max(tau, -tmax), tmax)
        tau_out[i] = tau
        # --- state update
        state[ST_QPREV2 * n + i] = state[ST_QPREV * n + i]
        state[ST_QPREV * n + i] = q[i]
        state[ST_TAUSAT * n + i] = tau_sat
        state[ST_TAU * n + i] = tau
        state[ST_GAMMA * n + i] = gamma
        state[ST_DTAU * n + i] = tau_sat - tau
        int_out[0, i] = S
        int_out[1, i] = gamma
        int_out[2, i] = w_hat
        int_out[3, i] = psi
    state[6 * n] = k + 1.0


ProposedParams.kernel = staticmethod(proposed_kernel)


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): ranges on the paper's robot, each
# containing Table 1's value; every point meets the conditions of Theorem 1 and eqs. (31), (47),
# (52): 0 < a < 1, r > 0, h even, l_up > 1, 0.5 < l_down < 1, every gain > 0. zeta_bar, xi_bar,
# m7, m8 and dW_bar are in N·m (scaled per joint on other robots, tdsmc.gains.gain_scale).
SEARCH_SPACE = SearchSpace(
    dims=(
        Float("zeta_bar", 5.0, 500.0, log=True),
        Float("xi_bar", 1e-4, 0.1, log=True),
        Float("m3", 0.2, 20.0, log=True),
        Float("m4", 0.2, 20.0, log=True),
        Float("l3", 1.05, 2.5),
        Float("l4", 0.55, 0.95),
        Float("a1", 0.05, 0.95),
        Float("r1", 0.5, 500.0, log=True),
        Choice("h1", (2, 4, 6)),
        Float("m5", 0.5, 50.0, log=True),
        Float("m6", 0.5, 50.0, log=True),
        Float("l5", 1.05, 2.5),
        Float("l6", 0.55, 0.95),
        Float("a2", 0.05, 0.95),
        Float("r2", 0.5, 500.0, log=True),
        Choice("h2", (2, 4, 6)),
        Float("m7", 0.3, 30.0, log=True),
        Float("m8", 0.3, 30.0, log=True),
        Float("l7", 1.05, 2.5),
        Float("l8", 0.55, 0.95),
        Float("a3", 0.05, 0.95),
        Float("r3", 1.0, 1000.0, log=True),
        Choice("h3", (2, 4, 6)),
        Float("dW_bar", 1e-4, 0.1, log=True),
    ),
    not_tuned="J_bar (the TDE gain: chosen by tdsmc.gains against the TDE condition, or the "
    "user's), chi (the surface's near-zero switch, a numerical constant), tde_torque and "
    "psi_form (readings of the paper's ambiguities 1 and 5)",
)
ProposedParams.search_space = SEARCH_SPACE
