"""The scheduled TDE gain with an online adaptive scale: ``J_bar(t, q) = beta_hat(t) M0(q)``.

Beyond the paper (its section 5). :mod:`tdsmc.controllers.scheduled` takes the TDE gain
``J = beta M0(q)`` with ``beta`` fixed; here ``beta_hat`` is part of the controller state,
starts from ``beta`` (0.7, the schedule's default) and is adapted each sample by the
growth-outside / leak-inside law of the adaptive sliding-mode literature (Plestan, Shtessel,
Brégeault and Poznyak, Int. J. Control 83(9), 2010; with time-delay estimation: Baek, Jin and
Han, IEEE Trans. Ind. Electron. 63(6), 2016), applied to the TDE gain instead of the switching
gain (docs/adaptive.md, section 7, derives it):

    beta_hat' =  rate (||S||_inf / layer - 1)       for ||S||_inf > layer   (grows outside)
    beta_hat' = -leak (beta_hat - beta)             for ||S||_inf <= layer  (leaks inside)

Euler at the sampling period, then projected onto ``[beta_min, beta_max]``; frozen (no step)
on a sample where a torque is at its limit (conditional adaptation, the usual anti-windup of
adaptive laws under input saturation). ``S`` is the
sliding variable of eq. (47), per joint; its largest magnitude over the joints drives one scalar
``beta_hat`` (a scalar keeps ``J = beta_hat M0`` symmetric positive definite, so the TDE
condition of every value is the scheduled one, :func:`tdsmc.gains.scheduled_condition`).

Why grow ``beta_hat`` with ``|S|``: the TDE's estimation error obeys
``err_k = (I - M^-1 J_k) err_(k-1) + delta_k``; for ``J <= M`` its amplification
``1 / (1 - ||I - M^-1 J||)`` is ``1 / (beta lambda_min(M^-1 M0))``, which falls as ``beta``
rises, while the measurement noise the TDE injects (``J`` times a twice-differenced position)
rises with it. Outside the layer the error is taken to be the TDE's, and ``beta_hat`` grows;
inside it leaks back to the schedule's ``beta``. The law does **not** identify the plant's
``beta``: it settles where ``||S||`` meets the layer, or at a bound.

The interval is derived before the run (:func:`tdsmc.gains.scheduled_bounds`, in the resolve
stage): ``beta_min = beta`` unless given; ``beta_max = beta_max_ratio / lambda_max(M_d^-1 M0)``
along the path (``M_d`` the robot as described; ratio 1 keeps ``J <= M_d``, the non-alternating
regime ``choose_j_bar`` keeps), and both ends are checked on the true plant. The condition's
value ``max |1 - b lambda|`` is convex in ``b``, so both ends meeting it means every
``beta_hat`` of the interval does: the projection keeps the TDE condition at every sample by
construction. With ``beta_rate = 0`` the law is ``scheduled_tde`` bit for bit
(tests/test_adaptive_scheduled.py).
"""

from __future__ import annotations

import math
import warnings
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from .._jit import njit_inline
from .base import ControllerError, Number, PositiveFloat
from .proposed import N_SCALAR, N_VEC, S_K, V_TAUMAX
from .scheduled import N_SCRATCH, ScheduledTDEParams, scheduled_sample
from .search import Float, SearchSpace

__all__ = ["AdaptiveScheduledParams", "adaptive_scheduled_kernel", "beta_update"]

# packed after scheduled_tde's (N_VEC n + N_SCALAR, then beta): these scalars
B_RATE, B_LAYER, B_LEAK, B_MIN, B_MAX = range(5)
N_BSCALAR = 5


class AdaptiveScheduledParams(ScheduledTDEParams):
    """``adaptive_scheduled``: ``scheduled_tde`` with ``beta`` adapted online (module
    docstring). ``beta`` is where ``beta_hat`` starts and what it leaks back to."""

    name: ClassVar[str] = "adaptive_scheduled"
    internals: ClassVar[tuple[str, ...]] = ("S", "gamma", "W_hat", "Psi", "beta", "tau_demand")

    beta_rate: Number = Field(
        1.0,
        ge=0.0,
        allow_inf_nan=False,
        description="growth rate of beta_hat outside the layer, 1/s (0: scheduled_tde)",
    )
    beta_layer: PositiveFloat = Field(
        0.1, description="boundary layer ||S||_inf <= beta_layer, rad/s"
    )
    beta_leak: Number = Field(
        1.0,
        ge=0.0,
        allow_inf_nan=False,
        description="leak rate of beta_hat towards beta inside the layer, 1/s",
    )
    beta_min: PositiveFloat | None = Field(None, description="lower bound (None: beta)")
    beta_max: PositiveFloat | None = Field(
        None, description="upper bound (None: the robot's, from beta_max_ratio)"
    )
    beta_max_ratio: Number = Field(
        1.0,
        gt=0.0,
        lt=2.0,
        allow_inf_nan=False,
        description="beta_max lambda_max(M_described^-1 M0) on the path (< 2: TDE condition)",
    )

    @model_validator(mode="after")
    def _interval(self):
        lo, hi, b = self.beta_min, self.beta_max, self.beta
        if lo is not None and hi is not None and lo > hi:
            raise ValueError(
                f"AdaptiveScheduledParams.beta_min: got {lo!r} > beta_max = {hi!r}; expected "
                "beta_min <= beta <= beta_max (the interval of beta_hat)"
            )
        if lo is not None and not lo <= b:
            raise ValueError(
                f"AdaptiveScheduledParams.beta_min: got {lo!r} > beta = {b!r}; expected "
                "beta_min <= beta (beta_hat starts at beta, inside its interval)"
            )
        if hi is not None and not b <= hi:
            raise ValueError(
                f"AdaptiveScheduledParams.beta_max: got {hi!r} < beta = {b!r}; expected "
                "beta <= beta_max (beta_hat starts at beta, inside its interval)"
            )
        return self

    def bounds(self) -> tuple[float, float]:
        """``(beta_min, beta_max)`` as packed (a bound left as None is ``beta``)."""
        lo = self.beta if self.beta_min is None else self.beta_min
        hi = self.beta if self.beta_max is None else self.beta_max
        return float(lo), float(hi)

    def pack(self, n_dof, sample_time, tau_max):
        base = super().pack(n_dof, sample_time, tau_max)
        if self.beta_max is None and self.beta_rate > 0.0:
            warnings.warn(
                "AdaptiveScheduledParams: beta_max not given: beta_hat cannot grow above beta "
                "(tdsmc.gains.scheduled_bounds gives it for a scenario; simulate() fills it in)",
                stacklevel=2,
            )
        lo, hi = self.bounds()
        extra = np.array([self.beta_rate, self.beta_layer, self.beta_leak, lo, hi], np.float64)
        packed = np.concatenate([base, extra])
        if packed.shape[0] != N_VEC * n_dof + N_SCALAR + 1 + N_BSCALAR:
            raise RuntimeError("AdaptiveScheduledParams.pack: layout mismatch")  # pragma: no cover
        return packed

    def state_size(self, n_dof):
        return super().state_size(n_dof) + 1

    def init(self, n_dof: int) -> np.ndarray:
        """A fresh state: no history, gamma = 0, ``beta_hat = beta``."""
        state = super().init(n_dof)
        n = int(n_dof)
        if state.shape[0] != 6 * n + 1 + N_SCRATCH * n + 1:
            raise ControllerError("AdaptiveScheduledParams.init: layout mismatch")  # pragma: no cover
        state[-1] = self.beta
        return state


@njit_inline
def beta_update(beta, s_norm, beta0, rate, layer, leak, lo, hi, K):
    """One Euler step of the law (module docstring) from ``beta`` with ``s_norm = ||S||_inf``,
    projected onto ``[lo, hi]``; a non-finite step is refused (``beta`` kept, projected)."""
    if s_norm > layer:
        b = beta + K * rate * (s_norm / layer - 1.0)
    else:
        b = beta - K * leak * (beta - beta0)
    if not math.isfinite(b):
        b = beta
    return min(max(b, lo), hi)


@njit_inline
def adaptive_scheduled_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out,
                              int_out):  # fmt: skip
    """One sample: :func:`~tdsmc.controllers.scheduled.scheduled_sample` with ``J = beta_hat
    M0(q)``, ``beta_hat`` from the state, then its update (:func:`beta_update`). Internals
    written: S, gamma, W_hat, Psi, beta (the value used at this sample, on every joint) and
    tau_demand (the torque before the limits)."""
    n = q.shape[0]
    o = N_VEC * n + N_SCALAR
    x = o + 1
    sb = 6 * n + 1 + N_SCRATCH * n
    beta = state[sb]
    scheduled_sample(p, state, q, qd, q_ref, qd_ref, qdd_ref, M0, beta, tau_out, int_out)
    s_norm = 0.0
    at_limit = False
    for i in range(n):
        int_out[4, i] = beta
        a = abs(int_out[0, i])
        # a NaN is passed over (the loop reports a non-finite run)
        if a > s_norm:  # equivalent (>=): a tie assigns the same value  # pragma: no mutate
            s_norm = a
        if abs(tau_out[i]) >= p[V_TAUMAX * n + i]:
            at_limit = True
    rate = p[x + B_RATE]  # equivalent (x - B_RATE): B_RATE = 0  # pragma: no mutate
    # conditional adaptation: frozen while a torque is at its limit (|S| is then the limit's
    # doing, not the TDE error's; measured: growing through the saturated start-up diverged the
    # Tiago arm, whose every fixed beta of the interval tracks)
    if rate > 0.0 and not at_limit:
        state[sb] = beta_update(beta, s_norm, p[o], rate, p[x + B_LAYER], p[x + B_LEAK],
                                p[x + B_MIN], p[x + B_MAX], p[N_VEC * n + S_K])  # fmt: skip


AdaptiveScheduledParams.kernel = staticmethod(adaptive_scheduled_kernel)

AdaptiveScheduledParams.search_space = SearchSpace(
    dims=ScheduledTDEParams.search_space.dims
    + (
        Float("beta_rate", 0.01, 100.0, log=True),
        Float("beta_layer", 1e-4, 1.0, log=True),
        Float("beta_leak", 0.01, 100.0, log=True),
    ),
    not_tuned=ScheduledTDEParams.search_space.not_tuned
    + "; beta_min, beta_max (the robot's interval, from beta_max_ratio)",
)
