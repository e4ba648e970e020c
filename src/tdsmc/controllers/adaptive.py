"""Beyond the paper (its section 5): the proposed law with an adaptive J_bar, an adaptive
switching gain, or a prescribed-performance funnel. docs/adaptive.md derives every update.

All four registered controllers share one compiled kernel (:func:`adaptive_kernel`), which runs
:func:`tdsmc.controllers.proposed.proposed_joint` (the proposed law, eq. 52, unchanged) per
joint with

* ``J_bar`` read from the controller state and updated after each sample
  (``adaptive_tde``: the normalised gradient of the TDE's own estimation error, measurable one
  sample later; ``adaptive_s``: a sliding-variable law), projected onto the box
  ``J_min <= J_bar <= J_max``. The box comes from the robot's mass matrix along the path
  (:func:`tdsmc.gains.adaptive_bounds`, filled in by the resolve stage): every point of it
  meets ``||I - M(q)^-1 J_bar|| < 1`` on the whole path, so every adapted ``J_bar`` does, by
  construction;
* the reaching-law gains ``dW_bar, m7, m8`` multiplied by a per-joint factor ``kappa`` in
  ``[gain_min, gain_max]`` that grows with ``|S|`` outside a boundary layer ``|S| <= gain_layer``
  and leaks back to ``gain_min`` inside it (``adaptive_gain``);
* (``ppc``) the error replaced by the transformed error ``eps = rho atanh(e / rho(t))`` of the
  funnel ``rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf``, the law applied to ``eps``.

With every rate zero each variant's torque equals the proposed law's bit for bit
(tests/test_adaptive.py).
"""

from __future__ import annotations

import math
import warnings
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from .._jit import njit_inline
from .base import ControllerError, Number, PerJoint, PositiveFloat
from .proposed import (
    N_SCALAR,
    N_VEC,
    S_K,
    S_TDE_APPLIED,
    SEARCH_SPACE,
    ST_DTAU,
    ST_GAMMA,
    ST_TAU,
    ST_TAUSAT,
    V_DW,
    V_M7,
    V_M8,
    ProposedParams,
    proposed_joint,
    tde_acceleration,
)
from .search import Float, SearchSpace

__all__ = [
    "AdaptiveGainParams",
    "AdaptiveSlidingParams",
    "AdaptiveTDEParams",
    "ExtendedParams",
    "PPCParams",
    "adaptive_kernel",
    "funnel",
]

#: the J_bar laws (packed as a number)
J_LAWS = {"tde": 1.0, "sliding": 2.0}
# packed layout after the proposed law's (N_VEC n + N_SCALAR): vectors J_min, J_max, rho0,
# rho_inf, l (n each), then scalars
E_JMIN, E_JMAX, E_RHO0, E_RHOINF, E_L = range(5)
N_EVEC = 5
(X_LAW, X_JRATE, X_JEXC, X_GRATE, X_GLEAK, X_GLAYER, X_GMIN, X_GMAX, X_FUNNEL,
 X_XIMAX, X_JALPHA) = range(11)  # fmt: skip
N_ESCALAR = 11
# state after the proposed law's (6 n + 1): J_bar, acc_{k-1}, tau_{k-2}, tau_{k-3}, kappa (n each)
# and the low-passed regression signals of the TDE law, dtau_f, dacc_f; ppc: 1 once the joint's
# error has left its funnel (the joint runs the proposed law on its error from then on)
SE_J, SE_ACC, SE_TAU2, SE_TAU3, SE_KAPPA, SE_YF, SE_XF, SE_OUT = range(8)
N_ESTATE = 8
#: the largest |e / rho| the funnel's transformation is evaluated at (beyond: clipped)
XI_MAX = 1.0 - 1e-6


class ExtendedParams(ProposedParams):
    """The proposed law's parameters (Table 1 defaults) plus the adaptation's; not registered
    itself (its subclasses are). Every rate defaults to 0 here: the proposed law.

    ``J_min`` / ``J_max``: the box J_bar adapts in (kg·m^2, one per joint). Left as None they
    are the robot's (:func:`tdsmc.gains.adaptive_bounds` along the scenario's path, filled by
    :func:`tdsmc.resolve.controller_for` with ``j_min_ratio`` and ``j_max_ratio``); from plain
    Python without them the box is the single point ``J_bar`` and J_bar does not adapt (a
    warning says so).
    """

    j_law: ClassVar[str] = "tde"
    internals: ClassVar[tuple[str, ...]] = ("S", "gamma", "W_hat", "Psi", "J_bar", "kappa")

    j_rate: Number = Field(
        0.0,
        ge=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="J_bar adaptation rate per sample (0: constant J_bar)",
    )
    j_excitation: PositiveFloat = Field(
        1e-6, description="regularisation of the normalised update, (rad/s^2)^2"
    )
    j_filter_hz: Number = Field(
        0.0,
        ge=0.0,
        allow_inf_nan=False,
        description="low-pass of the TDE law's regression signals (0: none), Hz",
    )
    J_min: tuple[PositiveFloat, ...] | None = Field(None, min_length=1)
    J_max: tuple[PositiveFloat, ...] | None = Field(None, min_length=1)
    j_min_ratio: Number = Field(
        0.5,
        gt=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="J_min = j_min_ratio J_bar when J_min is left to the robot",
    )
    j_max_ratio: Number = Field(
        1.5,
        ge=1.0,
        lt=2.0,
        allow_inf_nan=False,
        description="J_max <= j_max_ratio M(q) on the path (< 2: the TDE condition)",
    )
    gain_rate: Number = Field(
        0.0,
        ge=0.0,
        allow_inf_nan=False,
        description="growth rate of kappa outside the boundary layer, 1/s",
    )
    gain_leak: Number = Field(
        1.0,
        ge=0.0,
        allow_inf_nan=False,
        description="leak rate of kappa towards gain_min inside it, 1/s",
    )
    gain_layer: PositiveFloat = Field(0.1, description="boundary layer |S| <= gain_layer, rad/s")
    gain_min: PositiveFloat = 1.0
    gain_max: PositiveFloat = 10.0

    @model_validator(mode="after")
    def _box_and_gain(self):
        errs = []
        name = type(self).__name__
        n = len(self.J_bar)
        for f in ("J_min", "J_max"):
            v = getattr(self, f)
            if v is not None and len(v) != n:
                errs.append(f"{name}.{f}: got {len(v)} entries; expected {n}, one per J_bar entry")
        if not errs:
            lo = self.J_min or self.J_bar
            hi = self.J_max or self.J_bar
            bad = [i for i in range(n) if not lo[i] <= self.J_bar[i] <= hi[i]]
            if bad:
                i = bad[0]
                errs.append(f"{name}.J_bar: got J_bar[{i}] = {self.J_bar[i]!r}; expected "
                            f"J_min[{i}] = {lo[i]!r} <= J_bar[{i}] <= J_max[{i}] = {hi[i]!r}")  # fmt: skip
        if not self.gain_min <= 1.0 <= self.gain_max:
            errs.append(f"{name}.gain_min, gain_max: got {self.gain_min!r}, {self.gain_max!r}; "
                        "expected gain_min <= 1 <= gain_max (kappa starts at 1)")  # fmt: skip
        if errs:
            raise ValueError("\n".join(errs))
        return self

    # the packed extras: funnel vectors and flag (overridden by PPCParams)
    def _funnel(self, n_dof: int) -> tuple[list[np.ndarray], float]:
        one = np.ones(n_dof)
        return [one, one, np.zeros(n_dof)], 0.0

    def pack(self, n_dof, sample_time, tau_max):
        base = super().pack(n_dof, sample_time, tau_max)
        if self.J_min is None or self.J_max is None:
            if self.j_rate > 0.0:
                warnings.warn(
                    f"{type(self).__name__}: J_min / J_max not given: the box is the point J_bar, "
                    "J_bar does not adapt (tdsmc.gains.adaptive_bounds gives them for a "
                    "scenario; simulate() fills them in)", stacklevel=2,
                )  # fmt: skip
        lo = np.asarray(self.J_min or self.J_bar, dtype=np.float64)
        hi = np.asarray(self.J_max or self.J_bar, dtype=np.float64)
        funnel_vecs, funnel_on = self._funnel(n_dof)
        scalars = [J_LAWS[self.j_law], self.j_rate, self.j_excitation, self.gain_rate,
                   self.gain_leak, self.gain_layer, self.gain_min, self.gain_max, funnel_on,
                   XI_MAX, _filter_alpha(self.j_filter_hz, sample_time)]  # fmt: skip
        packed = np.concatenate([base, lo, hi, *funnel_vecs, np.asarray(scalars, np.float64)])
        if packed.shape[0] != (N_VEC + N_EVEC) * n_dof + N_SCALAR + N_ESCALAR:
            raise RuntimeError("ExtendedParams.pack: layout mismatch")  # pragma: no cover
        return packed

    def state_size(self, n_dof):
        return 6 * n_dof + 1 + N_ESTATE * n_dof

    def init(self, n_dof: int) -> np.ndarray:
        """A fresh state: no history, gamma = 0, J_bar = the given J_bar, kappa = 1."""
        state = super().init(n_dof)
        n = int(n_dof)
        o = 6 * n + 1
        if len(self.J_bar) != n:
            raise ControllerError(
                f"{type(self).__name__}.J_bar: got {len(self.J_bar)} entries; expected n_dof = {n}"
            )
        state[o + SE_J * n : o + (SE_J + 1) * n] = self.J_bar
        state[o + SE_KAPPA * n : o + (SE_KAPPA + 1) * n] = 1.0
        return state


def _filter_alpha(f_hz: float, K: float) -> float:
    """The gain of the first-order low-pass ``y += alpha (x - y)`` of cut-off ``f_hz`` at the
    sampling period ``K`` (backward Euler); 1 (no filter) for ``f_hz = 0``."""
    if f_hz <= 0.0:
        return 1.0
    w = 2.0 * math.pi * f_hz * K
    return w / (1.0 + w)


@njit_inline
def _project(j_new, lo, hi, j_old):
    """``j_new`` projected onto ``[lo, hi]``; a non-finite update is refused (``j_old`` kept)."""
    if not math.isfinite(j_new):
        return j_old
    return min(max(j_new, lo), hi)


@njit_inline
def funnel(t, rho0, rho_inf, lam):
    """``(rho, rho', rho'')`` of ``rho(t) = (rho0 - rho_inf) exp(-lam t) + rho_inf``."""
    return funnel_decayed(math.exp(-lam * t), rho0, rho_inf, lam)


@njit_inline
def funnel_decayed(decay, rho0, rho_inf, lam):
    """:func:`funnel` with ``decay = exp(-lam t)`` given (the kernel computes it once per
    sample for the joints that share ``lam``)."""
    d = (rho0 - rho_inf) * decay
    return d + rho_inf, -lam * d, lam * lam * d


@njit_inline
def _transformed_error(e, ed, rho, rho_d, rho_dd, xi_max):
    """The funnel's error transformation in the error's own scale (docs/adaptive.md, section 4):
    ``(eps, eps', 1 / b, c / b)`` with ``xi = e / rho``, ``eps = rho atanh(xi)`` (``= e + O(e^3 /
    rho^2)`` near the centre, unbounded at the edge) and ``eps'' = b e'' + c``:

        b = 1 / (1 - xi^2),   c / b = rho 2 xi xi'^2 / (1 - xi^2) + rho'' ((1 - xi^2) atanh(xi) - xi)

    so near the funnel's centre the law sees the error with its own gains (``b -> 1``, ``c ->
    0``), and only near the edge the barrier acts. Called only inside the funnel (``|xi| <
    xi_max``, :func:`adaptive_kernel` checks; ``xi`` is clipped to it for safety)."""
    xi = min(max(e / rho, -xi_max), xi_max)
    w = 1.0 - xi * xi
    xid = (ed - xi * rho_d) / rho
    z = 0.5 * math.log((1.0 + xi) / (1.0 - xi))
    eps = rho * z
    epsd = rho_d * z + rho * xid / w
    c_b = rho * (2.0 * xi / w) * xid * xid + rho_dd * (w * z - xi)
    return eps, epsd, w, c_b


@njit_inline
def adaptive_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of the extended law: per joint the funnel's transformation (``ppc``), the
    proposed law (:func:`~tdsmc.controllers.proposed.proposed_joint`) with ``J_bar`` and the
    gain factor ``kappa`` from the state, then their updates (docs/adaptive.md).

    Internals written: S, gamma, W_hat, Psi, J_bar, kappa (the values used at this sample),
    and rho, z when the class records them (``ppc``).
    """
    n = q.shape[0]
    o = N_VEC * n
    K = p[o + S_K]
    tde_applied = p[o + S_TDE_APPLIED] > 0.5
    x = (N_VEC + N_EVEC) * n + N_SCALAR
    v = o + N_SCALAR
    law = p[x + X_LAW]
    j_rate = p[x + X_JRATE]
    j_exc = p[x + X_JEXC]
    g_rate = p[x + X_GRATE]
    g_leak = p[x + X_GLEAK]
    g_layer = p[x + X_GLAYER]
    g_min = p[x + X_GMIN]
    g_max = p[x + X_GMAX]
    funnel_on = p[x + X_FUNNEL] > 0.5
    xi_max = p[x + X_XIMAX]
    alpha = p[x + X_JALPHA]
    k = state[6 * n]
    se = 6 * n + 1
    n_int = int_out.shape[0]
    lam_last = math.nan  # exp(-lam t) is computed once for the joints that share lam
    decay = 0.0
    for i in range(n):
        jb = state[se + SE_J * n + i]
        kappa = state[se + SE_KAPPA * n + i]
        acc = tde_acceleration(p, state, n, i, k, q[i])
        tau_1 = state[(ST_TAUSAT if tde_applied else ST_TAU) * n + i]  # tau_{k-1}
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        b_inv = 1.0
        c_b = 0.0
        rho = 0.0
        transformed = False
        if funnel_on:
            lam = p[v + E_L * n + i]
            if lam != lam_last:
                decay = math.exp(-lam * t)
                lam_last = lam
            rho, rho_d, rho_dd = funnel_decayed(decay, p[v + E_RHO0 * n + i],
                                                p[v + E_RHOINF * n + i], lam)  # fmt: skip
            if state[se + SE_OUT * n + i] == 0.0:
                if abs(e) < xi_max * rho:
                    transformed = True
                    e, ed, b_inv, c_b = _transformed_error(e, ed, rho, rho_d, rho_dd, xi_max)
                elif e == e:  # left the funnel (a NaN error is passed on: the loop reports it)
                    # from now on the proposed law on this joint's error, its auxiliary
                    # system restarted (its state was in the transformed coordinates)
                    state[se + SE_OUT * n + i] = 1.0
                    state[ST_GAMMA * n + i] = 0.0
                    state[ST_DTAU * n + i] = 0.0
        tau, S, gamma, w_hat, psi = proposed_joint(
            p, state, n, i, k, q[i], e, ed, qdd_ref[i], acc, jb, kappa * p[V_M7 * n + i],
            kappa * p[V_M8 * n + i], kappa * p[V_DW * n + i], b_inv, c_b, transformed,
        )  # fmt: skip
        tau_out[i] = tau
        int_out[0, i] = S
        int_out[1, i] = gamma
        int_out[2, i] = w_hat
        int_out[3, i] = psi
        int_out[4, i] = jb
        int_out[5, i] = kappa
        if n_int >= 8:
            int_out[6, i] = rho
            int_out[7, i] = e
        # --- J_bar: one projected step (docs/adaptive.md), from what this sample measured
        if j_rate > 0.0:
            j_new = jb
            if law == 1.0:
                if k >= 4.0:  # acc_k and acc_{k-1} both from three samples
                    # acc_k = (a_{k-1} + a_{k-2}) / 2 under the zero-order hold: its torque is
                    # the mean of tau_{k-1} and tau_{k-2}
                    da = acc - state[se + SE_ACC * n + i]
                    dtau = 0.5 * (tau_1 - state[se + SE_TAU3 * n + i])
                    # the same low-pass on both sides keeps dtau = J da (alpha 1: none)
                    yf = state[se + SE_YF * n + i] + alpha * (dtau - state[se + SE_YF * n + i])
                    xf = state[se + SE_XF * n + i] + alpha * (da - state[se + SE_XF * n + i])
                    state[se + SE_YF * n + i] = yf
                    state[se + SE_XF * n + i] = xf
                    eps = yf - jb * xf  # the TDE's estimation error, one sample late
                    j_new = jb + j_rate * eps * xf / (j_exc + xf * xf)
            elif k >= 3.0:  # sliding: J <- J (1 + rate * rho_hat), rho_hat ~ M/J - 1
                u = (tau - w_hat) / jb  # the acceleration the TDE commands
                r = -S * u / (K * (j_exc + u * u))
                r = min(max(r, -1.0), 1.0)
                j_new = jb * (1.0 + j_rate * r)
            state[se + SE_J * n + i] = _project(
                j_new, p[v + E_JMIN * n + i], p[v + E_JMAX * n + i], jb
            )
        state[se + SE_ACC * n + i] = acc
        state[se + SE_TAU3 * n + i] = state[se + SE_TAU2 * n + i]
        state[se + SE_TAU2 * n + i] = tau_1
        # --- kappa: grows with |S| outside the boundary layer, leaks to gain_min inside
        if g_rate > 0.0:
            a = abs(S)
            if a > g_layer:
                kn = kappa + K * g_rate * (a / g_layer - 1.0)
            else:
                kn = kappa - K * g_leak * (kappa - g_min)
            state[se + SE_KAPPA * n + i] = _project(kn, g_min, g_max, kappa)
    state[6 * n] = k + 1.0


ExtendedParams.kernel = staticmethod(adaptive_kernel)


class AdaptiveTDEParams(ExtendedParams):
    """``adaptive_tde``: J_bar by the normalised gradient of the TDE's estimation error
    (docs/adaptive.md, law 1)."""

    name: ClassVar[str] = "adaptive_tde"
    j_law: ClassVar[str] = "tde"
    j_rate: Number = Field(0.01, ge=0.0, le=1.0, allow_inf_nan=False)
    j_filter_hz: Number = Field(5.0, ge=0.0, allow_inf_nan=False)


class AdaptiveSlidingParams(ExtendedParams):
    """``adaptive_s``: J_bar by the sliding variable and the commanded acceleration (the MIT
    rule; docs/adaptive.md, law 2: no stability proof)."""

    name: ClassVar[str] = "adaptive_s"
    j_law: ClassVar[str] = "sliding"
    j_rate: Number = Field(0.001, ge=0.0, le=1.0, allow_inf_nan=False)


class AdaptiveGainParams(ExtendedParams):
    """``adaptive_gain``: constant J_bar, the reaching-law gains scaled by an adaptive factor
    (docs/adaptive.md, section 2)."""

    name: ClassVar[str] = "adaptive_gain"
    gain_rate: Number = Field(1.0, ge=0.0, allow_inf_nan=False)


class PPCParams(ExtendedParams):
    """``ppc``: the proposed law on the transformed error of a funnel per joint,
    ``rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf`` (rad, rad, 1/s); docs/adaptive.md,
    section 3. The initial error must be inside: ``|e_i(0)| < rho0_i`` (checked before a run).
    """

    name: ClassVar[str] = "ppc"
    internals: ClassVar[tuple[str, ...]] = ExtendedParams.internals + ("rho", "z")

    rho0: PerJoint = Field(0.3, description="funnel width at t = 0, rad")
    rho_inf: PerJoint = Field(0.02, description="funnel width as t -> inf, rad")
    l: PerJoint = Field(2.0, description="funnel decay rate, 1/s")  # noqa: E741

    @model_validator(mode="after")
    def _funnel_shape(self):
        r0, ri = np.atleast_1d(self.rho0), np.atleast_1d(self.rho_inf)
        if (r0.size == ri.size or min(r0.size, ri.size) == 1) and (ri > r0).any():
            raise ValueError(f"PPCParams.rho_inf: got {self.rho_inf!r}; expected rho_inf <= "
                             f"rho0 = {self.rho0!r} (a funnel that narrows)")  # fmt: skip
        return self

    def _funnel(self, n_dof):
        vecs = [self.vec("rho0", n_dof), self.vec("rho_inf", n_dof), self.vec("l", n_dof)]
        if not (vecs[1] <= vecs[0]).all():
            raise ControllerError(f"PPCParams.rho_inf: got {self.rho_inf!r}; expected rho_inf <= "
                                  f"rho0 = {self.rho0!r}")  # fmt: skip
        return vecs, 1.0

    def funnel_width(self, t, n_dof: int) -> np.ndarray:
        """``rho(t)`` for times ``t`` (s): shape ``(len(t), n_dof)``."""
        r0, ri, lam = (self.vec(f, n_dof) for f in ("rho0", "rho_inf", "l"))
        t = np.asarray(t, dtype=np.float64)[:, None]
        return (r0 - ri) * np.exp(-lam * t) + ri


_ADAPT_DIMS = (
    Float("j_rate", 1e-4, 0.1, log=True),
    Float("j_excitation", 1e-9, 1e-3, log=True),
    Float("j_max_ratio", 1.0, 1.9),
)
AdaptiveTDEParams.search_space = SearchSpace(
    dims=SEARCH_SPACE.dims + _ADAPT_DIMS,
    not_tuned=SEARCH_SPACE.not_tuned + "; J_min, J_max (the robot's box, from j_min_ratio and "
    "j_max_ratio), the gain adaptation (off)",
)
AdaptiveSlidingParams.search_space = SearchSpace(
    dims=SEARCH_SPACE.dims + (Float("j_rate", 1e-5, 0.01, log=True),) + _ADAPT_DIMS[1:],
    not_tuned=AdaptiveTDEParams.search_space.not_tuned,
)
AdaptiveGainParams.search_space = SearchSpace(
    dims=SEARCH_SPACE.dims
    + (
        Float("gain_rate", 0.01, 100.0, log=True),
        Float("gain_leak", 0.01, 100.0, log=True),
        Float("gain_layer", 1e-5, 1e-1, log=True),
        Float("gain_max", 1.0, 100.0, log=True),
    ),
    not_tuned=SEARCH_SPACE.not_tuned + "; gain_min (1: the default gains are the floor), the "
    "J_bar adaptation (off)",
)
PPCParams.search_space = SearchSpace(
    dims=SEARCH_SPACE.dims + (Float("l", 0.1, 20.0, log=True),),
    not_tuned=SEARCH_SPACE.not_tuned + "; rho0, rho_inf (the funnel the user prescribes)",
)
