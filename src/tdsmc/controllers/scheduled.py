"""The proposed law with a configuration-scheduled TDE gain: ``J_bar(q) = beta M0(q)``.

Beyond the paper (its section 5 names the constant ``J_bar`` as the TDE's limitation). The
constant diagonal ``J_bar`` of eq. (27) must satisfy the TDE condition ``||I - M(q)^-1 J_bar||
< 1`` on the whole path; on a strongly coupled arm (the Panda, the UR5) the best diagonal is
10-20 times below the wrist's inertia and the condition's worst value is 0.98, so the TDE's
error is amplified about 1 / (1 - 0.98) = 50-fold (:mod:`tdsmc.gains`). Here the TDE gain is
the robot file's own inertia matrix at the measured configuration, scaled by ``beta``:

    W_hat_k = tau_(k-1) - J_k qdd_(k-1),  J_k = beta M0(q_k)                    (eqs. 27-28)
    tau_k   = W_hat_k + J_k u_k = tau_(k-1) + J_k (u_k - qdd_(k-1))

with ``u`` the commanded acceleration of eq. (52), per joint exactly as the constant law
computes it (its gains, its constant ``J_bar`` for the torque-unit terms):

    u_i = qdd_d,i - P^-1 f(gamma_i) - Psi_i + (tau_r,i - zeta_i gamma_i - xi_i [gamma_i]^0) / J_bar,i

(``tau_r = -dW sgn(S) - P^-1 f(S)``, the reaching law). The torque limits (eq. 33) are applied
consistently with the coupling (:func:`saturate_coupled`: the acceleration step is scaled down
as a whole until every torque is within its limit), so the kernel's torque is already within
the limits. The auxiliary system of eq. (31) takes the saturation's acceleration deficit
``J_k^-1 Delta_tau`` (the commanded minus the realised acceleration):
``gamma' = (-zeta gamma - xi [gamma]^0) / J_bar + J_k^-1 Delta_tau - P^-1 f(gamma)``. With
``M0 = diag(J_bar) / beta`` this is the proposed law while no torque reaches its limit
(tests/test_scheduled.py, to rounding); at a limit the proposed law clips each joint alone.

``M0`` is the nominal model the loop computes for the model-based laws: the robot as described
times ``uncertainty.inertia_scale`` (section 4's 0.85 by default), never the true plant. The law
uses the file's inertia only, not its Coriolis, gravity or friction terms, which the TDE still
estimates. The condition becomes ``max |1 - beta lambda_i(M(q)^-1 M0(q))| < 1`` on the path,
checked on the true plant before a run (:func:`tdsmc.gains.check_scheduled`); ``beta M0 <= M``
keeps the estimation error from alternating in sign (as ``choose_j_bar``'s ``J_bar <= M``).
The default ``beta = 0.7`` (``J = 0.6 M`` as described) was chosen after measuring 0.3, 0.5,
0.7 and 1 on the three bundled arms (docs/adaptive.md): 1 is about twice as accurate on the
Panda and the UR5 but 1.6 times less accurate than the constant law on the FARA AT2.
This is a schedule, not an adaptation: ``beta`` is constant. The same law with ``beta``
adapted online is :mod:`tdsmc.controllers.adaptive_scheduled` (it calls
:func:`scheduled_sample` with its state's ``beta``; docs/adaptive.md section 7).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .._jit import njit_inline
from .base import Number
from .common import ft_term, sgn
from .proposed import (
    N_SCALAR,
    N_VEC,
    S_A1,
    S_A2,
    S_A3,
    S_CHI,
    S_H1,
    S_H2,
    S_H3,
    S_K,
    S_L3,
    S_L4,
    S_L5,
    S_L6,
    S_L7,
    S_L8,
    S_PSI_EXACT,
    S_R1,
    S_R2,
    S_R3,
    S_TDE_APPLIED,
    SEARCH_SPACE,
    ST_DTAU,
    ST_GAMMA,
    ST_QPREV,
    ST_QPREV2,
    ST_TAU,
    ST_TAUSAT,
    V_DW,
    V_EPS5,
    V_EPS6,
    V_JBAR,
    V_M3,
    V_M4,
    V_M5,
    V_M6,
    V_M7,
    V_M8,
    V_TAUMAX,
    V_XI,
    V_ZETA,
    ProposedParams,
    _surface_term,
    tde_acceleration,
)
from .search import Float, SearchSpace

__all__ = ["ScheduledTDEParams", "scheduled_kernel", "scheduled_sample"]

# state after the proposed law's (6 n + 1): the acceleration deficit of the last sample's
# saturation (kept), then scratch: u - qdd_(k-1) commanded and realised, tau_(k-1), qdd_(k-1),
# J (u - qdd_(k-1)) (n each)
SC_X, SC_DU, SC_DUA, SC_TAU1, SC_ACC, SC_JDU = range(6)
N_SCRATCH = 6


class ScheduledTDEParams(ProposedParams):
    """``scheduled_tde``: the proposed law (Table 1 gains, the robot's ``J_bar`` and gain
    scaling on other arms) with the TDE gain ``J_bar(q) = beta M0(q)`` (module docstring)."""

    name: ClassVar[str] = "scheduled_tde"
    #: the proposed law's, and the torque before the limits (this law applies them itself, so
    #: its commanded torque is within them: the saturation metric reads this one)
    internals: ClassVar[tuple[str, ...]] = ("S", "gamma", "W_hat", "Psi", "tau_demand")
    uses_model: ClassVar[bool] = True
    model_terms: ClassVar[str] = "inertia"  # M0 only: the loop skips the bias and gravity

    beta: Number = Field(
        0.7,
        gt=0.0,
        lt=2.0,
        allow_inf_nan=False,
        description="J_bar(q) = beta M0(q); < 2 (the TDE condition on a plant as described)",
    )

    def pack(self, n_dof, sample_time, tau_max):
        base = super().pack(n_dof, sample_time, tau_max)
        return np.concatenate([base, np.array([self.beta], dtype=np.float64)])

    def state_size(self, n_dof):
        n = int(n_dof)
        return 6 * n + 1 + N_SCRATCH * n


@njit_inline
def saturate_coupled(M0, beta, tau1, du, tmax, tau, dua, jdu, n):
    """The torque limits (eq. 33) made consistent with a coupled TDE gain ``J = beta M0``.

    A joint already at its limit and pushed further out is held there, its acceleration step
    taken as zero; the step of the others is scaled as a whole, ``dua = alpha du`` with the
    largest ``alpha`` in [0, 1] that keeps every ``tau = tau1 + J dua`` within its limit
    (direction-preserving). Writes ``tau`` and the realised ``dua`` (``jdu = J dua`` before
    scaling is scratch).

    Why not the joint-by-joint clip of the constant law: with a coupled ``J`` the free joints
    would still carry the coupling torques of accelerations their clipped neighbours do not
    get; on the Kinova arm of example-robot-data (wrist inertia 1000 times below the
    shoulder's) that threw the wrist and the run diverged in 7 ms. Solving the saturated
    joints' accelerations from their limits instead (``J_SS du_S = ...``) diverged there too
    (ill-conditioned blocks), and scaling without holding deadlocks a joint at its limit (the
    paper's run ran away). Measured on the corpus: docs/adaptive.md."""
    # a joint at its limit and pushed further out is held there with its acceleration step
    # taken as zero (it keeps its acceleration; its torque barely changes)
    for i in range(n):
        dua[i] = du[i]
    for i in range(n):
        if abs(tau1[i]) >= tmax[i]:
            s = 0.0
            for j in range(n):
                s += M0[i, j] * du[j]
            if s * tau1[i] > 0.0:
                dua[i] = 0.0
    alpha = 1.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M0[i, j] * dua[j]
        b = beta * s
        jdu[i] = b
        if abs(tau1[i]) < tmax[i]:
            if b > 0.0 and tau1[i] + b > tmax[i]:
                alpha = min(alpha, (tmax[i] - tau1[i]) / b)
            elif b < 0.0 and tau1[i] + b < -tmax[i]:
                alpha = min(alpha, (-tmax[i] - tau1[i]) / b)
    alpha = max(alpha, 0.0)
    for i in range(n):
        tau[i] = min(max(tau1[i] + alpha * jdu[i], -tmax[i]), tmax[i])
        dua[i] = alpha * dua[i]


@njit_inline
def scheduled_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of the scheduled law (module docstring; eqs. 27-28, 31-33, 47, 51-52 with
    ``J_bar = beta M0(q)``, the saturation by :func:`saturate_coupled`). Internals written:
    S, gamma, W_hat, Psi, tau_demand."""
    scheduled_sample(p, state, q, qd, q_ref, qd_ref, qdd_ref, M0, p[N_VEC * q.shape[0] + N_SCALAR],
                     tau_out, int_out)  # fmt: skip


@njit_inline
def scheduled_sample(p, state, q, qd, q_ref, qd_ref, qdd_ref, M0, beta, tau_out, int_out):
    """:func:`scheduled_kernel`'s sample with the TDE gain ``J = beta M0(q)`` for the ``beta``
    given (the packed one there; the adapted one in
    :mod:`tdsmc.controllers.adaptive_scheduled`). Reads and writes the first ``12 n + 1``
    entries of ``state`` only. Internals: S, gamma, W_hat, Psi in rows 0-3 and the torque
    before the limits (``tau_demand``) in the last row."""
    n = q.shape[0]
    o = N_VEC * n
    K = p[o + S_K]
    tde_applied = p[o + S_TDE_APPLIED] > 0.5
    psi_exact = p[o + S_PSI_EXACT] > 0.5
    k = state[6 * n]
    sc = 6 * n + 1
    x, du, dua = sc + SC_X * n, sc + SC_DU * n, sc + SC_DUA * n
    tau1, acc_k = sc + SC_TAU1 * n, sc + SC_ACC * n
    jdu = sc + SC_JDU * n
    tmax = p[V_TAUMAX * n : (V_TAUMAX + 1) * n]
    last = int_out.shape[0] - 1
    for i in range(n):
        acc = tde_acceleration(p, state, n, i, k, q[i])
        state[acc_k + i] = acc
        state[tau1 + i] = state[ST_TAUSAT * n + i] if tde_applied else state[ST_TAU * n + i]
        jb = p[V_JBAR * n + i]
        zeta = p[V_ZETA * n + i]
        xi = p[V_XI * n + i]
        m3 = p[V_M3 * n + i]
        m4 = p[V_M4 * n + i]
        # --- auxiliary system, eq. (31), one Euler step; the saturation's acceleration deficit
        # J^-1 Delta_tau of the last sample (Delta_tau / J_bar in the constant law)
        gamma = state[ST_GAMMA * n + i]
        if k >= 1.0:
            aux = ft_term(
                gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
            )
            gdot = (-zeta * gamma - xi * sgn(gamma)) / jb + state[x + i] - aux
            gamma = gamma + K * gdot
        aux = ft_term(
            gamma, m3, m4, p[o + S_L3], p[o + S_L4], p[o + S_A1], p[o + S_R1], p[o + S_H1]
        )
        # --- surface, eq. (47)
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        g, dg, dg_printed = _surface_term(
            e, p[V_M5 * n + i], p[V_M6 * n + i], p[o + S_L5], p[o + S_L6], p[o + S_A2],
            p[o + S_R2], p[o + S_H2], p[o + S_CHI], p[V_EPS5 * n + i], p[V_EPS6 * n + i],
            not psi_exact,
        )  # fmt: skip
        S = ed - gamma + g
        psi = (dg if psi_exact else dg_printed) * ed
        # --- the commanded acceleration of eq. (52)
        reach = ft_term(S, p[V_M7 * n + i], p[V_M8 * n + i], p[o + S_L7], p[o + S_L8],
                        p[o + S_A3], p[o + S_R3], p[o + S_H3])  # fmt: skip
        tau_r = -p[V_DW * n + i] * sgn(S) - reach
        u = qdd_ref[i] - aux - psi + (tau_r - zeta * gamma - xi * sgn(gamma)) / jb
        state[du + i] = u - acc
        state[ST_GAMMA * n + i] = gamma
        state[ST_QPREV2 * n + i] = state[ST_QPREV * n + i]
        state[ST_QPREV * n + i] = q[i]
        int_out[0, i] = S
        int_out[1, i] = gamma
        int_out[3, i] = psi
    # --- tau = tau_(k-1) + J (u - qdd_(k-1)) within the limits; W_hat = tau_(k-1) - J qdd_(k-1)
    saturate_coupled(M0, beta, state[tau1 : tau1 + n], state[du : du + n], tmax, tau_out,
                     state[dua : dua + n], state[jdu : jdu + n], n)  # fmt: skip
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += M0[i, j] * state[acc_k + j]
        int_out[2, i] = state[tau1 + i] - beta * a
        tau_cmd = state[tau1 + i] + state[jdu + i]  # before the limits
        int_out[last, i] = tau_cmd
        state[ST_TAU * n + i] = tau_cmd
        state[ST_TAUSAT * n + i] = tau_out[i]
        state[ST_DTAU * n + i] = tau_out[i] - tau_cmd
        state[x + i] = state[dua + i] - state[du + i]
    # tau_demand: the torque of the whole commanded step, tau_(k-1) + J (u - qdd_(k-1)), which
    # the saturation metric compares with the limits. It is tau_cmd unless a joint was held
    # (only a joint already at its limit can be: saturate_coupled), then J du is computed anew
    for i in range(n):
        if abs(state[tau1 + i]) >= tmax[i]:
            for r in range(n):
                a = 0.0
                for j in range(n):
                    a += M0[r, j] * state[du + j]
                int_out[last, r] = state[tau1 + r] + beta * a
            break
    state[6 * n] = k + 1.0


ScheduledTDEParams.kernel = staticmethod(scheduled_kernel)

ScheduledTDEParams.search_space = SearchSpace(
    dims=SEARCH_SPACE.dims + (Float("beta", 0.3, 1.0),),
    not_tuned=SEARCH_SPACE.not_tuned + "; J_bar here only scales the torque-unit gains",
)
