"""Performance measures of a run. Each function's docstring is its definition, printed by the report.

All take time-major arrays ``(n_steps, n_dof)`` and return one value per joint, NaN where the
value does not exist (no sample in the window, a run stopped at its first sample); they never
raise on an empty or short run. :meth:`tdsmc.result.Result.metrics` turns those NaN into
``None`` with the reason beside them.
"""

from __future__ import annotations

import numpy as np

#: printed beside every figure and table that uses them
DEFINITIONS = {
    "rmse": "RMSE_i = sqrt(mean over t in [t0, t1] of e_i(t)^2), e = q - q_d (rad), samples at the "
    "sampling period; the paper's window is [2, 20] s.",
    "max_abs_error": "max over t in [t0, t1] of |e_i(t)| (rad).",
    "convergence_time": "first sample time after which |e_i(t)| stays below the tolerance "
    "(default 1e-3 rad) until the end of the run (s); none (null) if it never does.",
    "chattering": "RMS of the part of the applied torque above the cutoff frequency (default 50 Hz), "
    "over the RMSE window (N·m): the FFT of tau_i - mean(tau_i) with the bins below the cutoff zeroed.",
    "total_variation_rate": "sum over the window of |tau_i(t_k+1) - tau_i(t_k)| divided by the "
    "window's length (N·m/s).",
    "energy": "integral over the whole run of tau_applied_i(t)^2 dt (N^2.m^2.s), by the rectangle "
    "rule at the sampling period (the torque is held over each period).",
    "saturation_share": "share of samples whose commanded torque exceeds the actuator limit "
    "(|tau_cmd_i| > tau_max_i).",
}


def _window(t, t0, t1):
    return (t >= t0 - 1e-12) & (t <= t1 + 1e-12)


def rmse(t, e, t0, t1):
    """Root-mean-square error per joint over ``t0 <= t <= t1`` (the paper's Table 2 uses 2-20 s)."""
    w = _window(t, t0, t1)
    if not w.any():
        return np.full(e.shape[1], np.nan)
    return np.sqrt(np.mean(e[w] ** 2, axis=0))


def max_abs_error(t, e, t0, t1):
    """max |e_i| over ``t0 <= t <= t1``."""
    w = _window(t, t0, t1)
    if not w.any():
        return np.full(e.shape[1], np.nan)
    return np.max(np.abs(e[w]), axis=0)


def convergence_time(t, e, tol=1e-3):
    """First time after which |e_i| stays below ``tol`` for the rest of the run (NaN if never,
    or if the run has no sample)."""
    out = np.full(e.shape[1], np.nan)
    if len(t) == 0:
        return out
    for i in range(e.shape[1]):
        above = np.nonzero(np.abs(e[:, i]) >= tol)[0]
        if above.size == 0:
            out[i] = t[0]
        elif above[-1] < len(t) - 1:
            out[i] = t[above[-1] + 1]
    return out


def chattering(t, tau, t0, t1, cutoff_hz=50.0):
    """RMS of the torque content above ``cutoff_hz`` over the window (N·m)."""
    w = _window(t, t0, t1)
    if w.sum() < 4:
        return np.full(tau.shape[1], np.nan)
    x = tau[w] - tau[w].mean(axis=0)
    dt = t[1] - t[0]
    X = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(x.shape[0], dt)
    X[f < cutoff_hz] = 0.0
    hp = np.fft.irfft(X, n=x.shape[0], axis=0)
    return np.sqrt(np.mean(hp**2, axis=0))


def total_variation_rate(t, tau, t0, t1):
    """Sum of |delta tau| over the window divided by its length (N·m/s)."""
    w = _window(t, t0, t1)
    if w.sum() < 2:
        return np.full(tau.shape[1], np.nan)
    x = tau[w]
    span = t[w][-1] - t[w][0]
    return np.sum(np.abs(np.diff(x, axis=0)), axis=0) / span


def energy(t, tau, dt=None):
    """Integral of tau^2 dt, rectangle rule at the sampling period (zero-order hold).

    ``dt`` is the sampling period (default ``t[1] - t[0]``; give it for a run of one sample).
    """
    if dt is None:
        dt = t[1] - t[0] if len(t) > 1 else 0.0
    return np.sum(tau**2, axis=0) * dt


def saturation_share(tau_cmd, tau_max):
    """Share of samples with |tau_cmd_i| > tau_max_i (NaN for a run without samples)."""
    if len(tau_cmd) == 0:
        return np.full(np.shape(tau_max)[0], np.nan)
    return np.mean(np.abs(tau_cmd) > np.asarray(tau_max)[None, :], axis=0)
