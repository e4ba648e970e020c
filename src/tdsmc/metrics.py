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
    "(|tau_cmd_i| > tau_max_i); for a law that applies the limits itself (scheduled_tde, "
    "adaptive_scheduled) its torque before them, the internal tau_demand.",
}


def _window(t, t0, t1):
    """The samples with ``t0 <= t <= t1`` (1e-12 s slack): a slice (a view, no copy) when ``t``
    increases, as every run's time grid does; else a boolean mask. Both select the same
    samples in the same order."""
    t = np.asarray(t)
    lo, hi = t0 - 1e-12, t1 + 1e-12
    if t.ndim == 1 and (t.shape[0] < 2 or bool(np.all(t[1:] > t[:-1]))):
        return slice(int(np.searchsorted(t, lo, side="left")),
                     int(np.searchsorted(t, hi, side="right")))  # fmt: skip
    return (t >= lo) & (t <= hi)


def _count(t, w) -> int:
    if isinstance(w, slice):
        return max(0, w.stop - w.start)
    return int(np.count_nonzero(w))


def rmse(t, e, t0, t1):
    """Root-mean-square error per joint over ``t0 <= t <= t1`` (the paper's Table 2 uses 2-20 s)."""
    w = _window(t, t0, t1)
    if not _count(t, w):
        return np.full(e.shape[1], np.nan)
    return np.sqrt(np.mean(e[w] ** 2, axis=0))


def max_abs_error(t, e, t0, t1):
    """max |e_i| over ``t0 <= t <= t1``."""
    w = _window(t, t0, t1)
    if not _count(t, w):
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


def funnel_exit_time(t, e, rho):
    """Per joint, the first sample time at which ``|e_i| >= rho_i`` (the error left its
    prescribed-performance funnel, docs/adaptive.md); NaN if it never did. ``e`` and ``rho``
    have shape ``(n_samples, n_dof)``."""
    e = np.asarray(e)
    out = np.full(e.shape[1], np.nan)
    outside = np.abs(e) >= np.asarray(rho)
    for i in range(e.shape[1]):
        idx = np.nonzero(outside[:, i])[0]
        if idx.size:
            out[i] = t[idx[0]]
    return out


def chattering(t, tau, t0, t1, cutoff_hz=50.0):
    """RMS of the torque content above ``cutoff_hz`` over the window (N·m).

    The definition: ``hp_i = irfft(X_i with the bins below the cutoff zeroed)``, ``X_i`` the
    FFT of ``tau_i - mean(tau_i)`` over the window's N samples, and the value
    ``sqrt(mean(hp_i^2))``. Evaluated without the inverse transform, by Parseval's theorem:
    ``mean(hp^2) = (|X_0|^2 + 2 sum_{0<k<N/2} |X_k|^2 + |X_{N/2}|^2) / N^2`` over the kept bins
    (the Nyquist bin once, for even N); and the joints' spectra two at a time, from one complex
    FFT of ``x_a + i x_b`` (``X_a,k = (Z_k + conj Z_{N-k}) / 2``,
    ``X_b,k = (Z_k - conj Z_{N-k}) / 2i``; a real FFT of a length with large prime factors,
    such as 18001 = 47 x 383, costs as much as a complex one). Equal to the inverse-transform
    form to rounding: within 1e-14 relative on the paper's runs (the rounding is relative to
    the torque's RMS, not to the chattering's, so it grows as the chattering gets small next
    to the torque); a third of the time.
    """
    import scipy.fft

    w = _window(t, t0, t1)
    n = _count(t, w)
    if n < 4:
        return np.full(tau.shape[1], np.nan)
    x = tau[w]
    x = np.ascontiguousarray((x - x.mean(axis=0)).T)  # one joint per row: contiguous FFTs
    d = x.shape[0]
    f = np.fft.rfftfreq(n, t[1] - t[0])
    keep = f >= cutoff_hz
    weight = np.where(keep, 2.0, 0.0)
    weight[0] = 1.0 if keep[0] else 0.0
    if n % 2 == 0:
        weight[-1] = 1.0 if keep[-1] else 0.0
    energy = np.empty(d)
    n_pairs = d // 2
    if n_pairs:
        Z = scipy.fft.fft(x[0 : 2 * n_pairs : 2] + 1j * x[1::2], axis=1,
                          workers=1)  # fmt: skip
        h = n // 2
        Zk = Z[:, : h + 1]
        Zc = np.conj(Z[:, (-np.arange(h + 1)) % n])
        a = Zk + Zc  # 2 X_a
        b = Zk - Zc  # 2i X_b
        energy[0 : 2 * n_pairs : 2] = ((a.real**2 + a.imag**2) @ weight) * 0.25
        energy[1::2] = ((b.real**2 + b.imag**2) @ weight) * 0.25  # the n_pairs odd rows
    if d % 2:
        X = scipy.fft.rfft(x[-1], workers=1)
        energy[-1] = (X.real**2 + X.imag**2) @ weight
    return np.sqrt(energy / (float(n) * n))


def total_variation_rate(t, tau, t0, t1):
    """Sum of |delta tau| over the window divided by its length (N·m/s)."""
    w = _window(t, t0, t1)
    if _count(t, w) < 2:
        return np.full(tau.shape[1], np.nan)
    x = tau[w]
    tw = np.asarray(t)[w]
    span = tw[-1] - tw[0]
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


# ------------------------------------------------------------------ one pass for many runs
def _pass_impl(q, q_ref, tau_cmd, tau_applied, tau_max, i0, i1, out):
    """One pass over a run for the sums of :func:`run_measures` (compiled below).

    ``out`` rows: sum of e^2 over the window, max |e| over the window, sum of tau_applied^2,
    count of |tau_cmd| > tau_max, max |tau_applied|. Sums run sample by sample in time order,
    as numpy's reduction over axis 0 of a time-major array does, so the values are the same
    bit for bit; a NaN propagates as in ``np.max``.
    """
    n, m = q.shape
    for j in range(m):
        s = 0.0
        mx = -1.0
        nan = False
        for i in range(i0, i1):
            e = q[i, j] - q_ref[i, j]
            s += e * e
            a = abs(e)
            if a != a:
                nan = True
            elif a > mx:  # pragma: no mutate (equivalent: >= keeps the same maximum)
                mx = a
        out[0, j] = s
        # (run_measures reports no maximum for an empty window whatever this row holds)
        empty = i1 <= i0  # pragma: no mutate (equivalent: i1 >= i0 always; see above)
        out[1, j] = np.nan if (nan or empty) else mx
        en = 0.0
        cnt = 0.0
        pk = -1.0
        nan = False
        for i in range(n):
            x = tau_applied[i, j]
            en += x * x
            if abs(tau_cmd[i, j]) > tau_max[j]:
                cnt += 1.0
            a = abs(x)
            if a != a:
                nan = True
            elif a > pk:  # pragma: no mutate (equivalent: >= keeps the same maximum)
                pk = a
        out[2, j] = en
        out[3, j] = cnt
        out[4, j] = np.nan if (nan or n == 0) else pk


_pass_compiled = None


def _run_pass(*args):
    global _pass_compiled
    if _pass_compiled is None:
        from ._jit import njit

        _pass_compiled = njit(_pass_impl)
    return _pass_compiled(*args)


def run_measures(t, q, q_ref, tau_cmd, tau_applied, tau_max, *, rmse_window, dt, tol,
                 cutoff_hz) -> dict:  # fmt: skip
    """The per-joint measures a study stores, each by its definition above (``rmse``,
    ``max_abs_error``, ``convergence_time``, ``chattering``, ``energy``, ``saturation_share``,
    and ``peak_torque``, max |tau_applied| over the run), from one compiled pass over the run
    plus the chattering FFT: the values of :meth:`tdsmc.result.Result.metrics` bit for bit
    (NaN where a value does not exist), in a fraction of the time."""
    t = np.asarray(t)
    n_dof = q.shape[1]
    t0, t1 = rmse_window
    w = _window(t, t0, t1)
    if not isinstance(w, slice):  # pragma: no cover - a run's time grid always increases
        raise ValueError("run_measures: t must increase")
    i0, i1 = w.start, max(w.start, w.stop)
    out = np.empty((5, n_dof))  # pragma: no mutate (equivalent: a larger work array)
    tm = np.ascontiguousarray(np.broadcast_to(np.asarray(tau_max, dtype=np.float64), (n_dof,)))
    _run_pass(np.ascontiguousarray(q), np.ascontiguousarray(q_ref),
              np.ascontiguousarray(tau_cmd), np.ascontiguousarray(tau_applied), tm, i0, i1,
              out)  # fmt: skip
    n_w = i1 - i0
    n = len(t)
    nan = np.full(n_dof, np.nan)
    with np.errstate(all="ignore"):
        return {
            "rmse": np.sqrt(out[0] / n_w) if n_w else nan,
            "max_abs_error": out[1] if n_w else nan,
            "convergence_time_s": convergence_time(t, q - q_ref, tol),
            "peak_torque": out[4] if n else nan,
            "saturation_share": out[3] / n if n else nan,
            "chattering": chattering(t, tau_applied, t0, t1, cutoff_hz),
            "energy": out[2] * dt,
        }
