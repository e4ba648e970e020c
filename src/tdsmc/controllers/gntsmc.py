"""GNTSMC baseline, eqs. (65)-(71) (based on the paper's ref. [47]), with the nominal model.

    s_i  = e_i + rho1 [e_i]^z1 + rho2 [e'_i]^z2(t) + g_i(t)                       (65)
    g_i  = g1 + g2 t + c2 t^2 + c3 t^3 for t <= t_bar, 0 after                     (66)
    z2   = 1 (t <= t_bar), 1 + t - t_bar (t_bar < t <= t_bar + Xi), 1 + Xi after    (68)
    tau  = J0 (qdd_d - Pi) + V0 qd + G0 - J0 (kappa3 [s]^1/2 + int kappa4 sign(s))  (69)
    Pi_i = (1 + z1 rho1 |e|^(z1-1)) [e']^(2-z2) / (z2 rho2)
           + |e'|^(1-z2) g' / (z2 rho2) + z2' e' ln|e'| / z2                      (70)
    kappa3 = kappa3_bar sqrt(L/2) sign|s|,
    kappa4 = 0.25 kappa3_bar z2 rho2 |e'|^(z2-1) sqrt(L/2) sign|s|                 (71)

Readings (docs/ambiguities.md): the cubic's coefficients c2 = -(3 g1/t_bar^2 + 2 g2/t_bar),
c3 = 2 g1/t_bar^3 + g2/t_bar^2 make g(t_bar) = g'(t_bar) = 0 and g1, g2 are the negatives of
the other terms of s(0), s'(0) so that s(0) = s'(0) = 0 (ambiguity 11); e''(0) needs q''(0),
taken as 0 (the robot starts at rest, ambiguity 12); Pi carries the factor z1 (ambiguity 10).
The integral of eq. (69) is advanced by explicit Euler at the sampling period.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import model_validator

from .._jit import njit, njit_inline
from .base import ControllerParams, PerJoint, PositiveFloat
from .common import apply_nominal_model, sgn, spow, x_log_abs
from .search import Float, SearchSpace

V_RHO1, V_RHO2, V_Z1, V_K3, V_L = range(5)
S_TBAR, S_XI, S_K, S_G_CORRECTED, S_Z1_FACTOR, S_QDD0_ZERO = range(6)
ST_INT, ST_G1, ST_G2 = range(3)


class GNTSMCParams(ControllerParams):
    """GNTSMC parameters; defaults are the paper's Table 1."""

    name: ClassVar[str] = "gntsmc"
    uses_model: ClassVar[bool] = True
    internals: ClassVar[tuple[str, ...]] = ("s", "integral")

    rho1: PerJoint = 5.0
    rho2: PerJoint = 0.1
    z1: PerJoint = 2.0
    t_bar: PositiveFloat = 0.05
    Xi: PositiveFloat = 0.5
    kappa3_bar: PerJoint = 20.0
    L: PerJoint = 5000.0
    g_form: Literal["corrected", "printed"] = "corrected"
    pi_form: Literal["derived", "printed"] = "derived"
    initial_accel: Literal["zero", "reference"] = "zero"

    @model_validator(mode="after")
    def _paper_conditions(self):
        errs = []
        z1 = self.z1 if isinstance(self.z1, tuple) else (self.z1,)
        if min(z1) < 2.0:
            errs.append(f"GNTSMCParams.z1: got {self.z1!r}; expected z1 >= 2")
        if not 0.0 < self.Xi < 1.0:
            errs.append(f"GNTSMCParams.Xi: got {self.Xi!r}; expected 0 < Xi < 1")
        if errs:
            raise ValueError("\n".join(errs))
        return self

    def pack(self, n_dof, sample_time, tau_max):
        vecs = [self.vec(f, n_dof) for f in ("rho1", "rho2", "z1", "kappa3_bar", "L")]
        scal = [
            self.t_bar,
            self.Xi,
            sample_time,
            1.0 if self.g_form == "corrected" else 0.0,
            1.0 if self.pi_form == "derived" else 0.0,
            1.0 if self.initial_accel == "zero" else 0.0,
        ]
        return np.concatenate(vecs + [np.asarray(scal, dtype=np.float64)])

    def state_size(self, n_dof):
        return 3 * n_dof + 1


@njit
def z2_schedule(t, t_bar, Xi):
    """z2(t) of eq. (68) and its time derivative."""
    if t <= t_bar:
        return 1.0, 0.0
    if t <= t_bar + Xi:
        return 1.0 + t - t_bar, 1.0
    return 1.0 + Xi, 0.0


@njit
def g_shape(t, g1, g2, t_bar, corrected):
    """g(t) of eq. (66) and g'(t); ``corrected`` selects ambiguity 11's coefficients."""
    if t > t_bar:
        return 0.0, 0.0
    if corrected:
        c2 = -(3.0 * g1 / t_bar**2 + 2.0 * g2 / t_bar)
        c3 = 2.0 * g1 / t_bar**3 + g2 / t_bar**2
    else:  # as printed
        c2 = -(3.0 * g1 / t_bar**2 + 2.0 * g2 / t_bar**2)
        c3 = 2.0 * g1 / t_bar**3 + g2 / t_bar**3
    g = g1 + g2 * t + c2 * t * t + c3 * t * t * t
    gd = g2 + 2.0 * c2 * t + 3.0 * c3 * t * t
    return g, gd


@njit_inline
def gntsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of GNTSMC, eqs. (65)-(71). Internals written: s, the integral term."""
    n = q.shape[0]
    o = 5 * n
    t_bar = p[o + S_TBAR]
    Xi = p[o + S_XI]
    K = p[o + S_K]
    corrected = p[o + S_G_CORRECTED] > 0.5
    z1_factor = p[o + S_Z1_FACTOR] > 0.5
    qdd0_zero = p[o + S_QDD0_ZERO] > 0.5
    first = state[3 * n] == 0.0
    z2, z2d = z2_schedule(t, t_bar, Xi)
    for i in range(n):
        rho1 = p[V_RHO1 * n + i]
        rho2 = p[V_RHO2 * n + i]
        z1 = p[V_Z1 * n + i]
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        if first:  # eq. (67) at t = 0 (z2(0) = 1, z2'(0) = 0)
            edd = (0.0 if qdd0_zero else qdd_ref[i]) - qdd_ref[i]
            sgn_g = -1.0 if corrected else 1.0
            z20, z2d0 = z2_schedule(t, t_bar, Xi)
            g1 = e + rho1 * spow(e, z1) + rho2 * spow(ed, z20)
            g2 = (
                ed
                + z1 * rho1 * abs(e) ** (z1 - 1.0) * ed
                + z20 * rho2 * abs(ed) ** (z20 - 1.0) * edd
            )
            if z2d0 != 0.0:
                g2 += rho2 * z2d0 * spow(ed, z20) * math.log(abs(ed))
            state[ST_G1 * n + i] = sgn_g * g1
            state[ST_G2 * n + i] = sgn_g * g2
        g, gd = g_shape(t, state[ST_G1 * n + i], state[ST_G2 * n + i], t_bar, corrected)
        s = e + rho1 * spow(e, z1) + rho2 * spow(ed, z2) + g
        zf = z1 if z1_factor else 1.0
        pi = (1.0 + zf * rho1 * abs(e) ** (z1 - 1.0)) * spow(ed, 2.0 - z2) / (z2 * rho2)
        if gd != 0.0:
            pi += abs(ed) ** (1.0 - z2) * gd / (z2 * rho2)
        if z2d != 0.0:
            pi += z2d * x_log_abs(ed) / z2
        zeta = math.sqrt(0.5 * p[V_L * n + i]) * (1.0 if s != 0.0 else 0.0)
        k3 = p[V_K3 * n + i] * zeta
        k4 = 0.25 * p[V_K3 * n + i] * z2 * rho2 * abs(ed) ** (z2 - 1.0) * zeta
        integral = state[ST_INT * n + i]
        v = k3 * spow(s, 0.5) + integral
        tau_out[i] = qdd_ref[i] - pi - v  # J0 and h0 applied below (eq. 69)
        state[ST_INT * n + i] = integral + K * k4 * sgn(s)
        int_out[0, i] = s
        int_out[1, i] = integral
    apply_nominal_model(M0, h0, tau_out)
    state[3 * n] += 1.0


GNTSMCParams.kernel = staticmethod(gntsmc_kernel)


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): the paper's conditions (rho1,
# rho2 > 0, z1 >= 2, t_bar > 0, 0 < Xi < 1, kappa3_bar, L > 0) hold at every point.
SEARCH_SPACE = SearchSpace(
    dims=(
        Float("rho1", 0.5, 50.0, log=True),
        Float("rho2", 0.01, 1.0, log=True),
        Float("z1", 2.0, 3.0),
        Float("t_bar", 0.01, 0.5, log=True),
        Float("Xi", 0.05, 0.95),
        Float("kappa3_bar", 2.0, 200.0, log=True),
        Float("L", 500.0, 50000.0, log=True),
    ),
    not_tuned="g_form, pi_form and initial_accel (readings of the paper's ambiguities 10-12)",
)
GNTSMCParams.search_space = SEARCH_SPACE
