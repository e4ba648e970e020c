"""Plotting helpers shared by the reports' figures, and the one-run overview of ``tdsmc simulate``.

Every function here draws from data it is given (arrays, a :class:`tdsmc.result.Result`); none
runs a simulation. The colours and labels of the paper's controllers are the same in every
report.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from ..io import atomic_savefig  # noqa: E402
from ..metrics import funnel_exit_time  # noqa: E402

LABELS = {"ntsmc": "NTSMC", "nftsmc": "NFTSMC", "gntsmc": "GNTSMC", "proposed": "Proposed"}
COLORS = {
    "ntsmc": "tab:blue",
    "nftsmc": "tab:orange",
    "gntsmc": "tab:green",
    "proposed": "tab:red",
}
MT_COLORS = {"MT1": "tab:blue", "MT2": "tab:orange", "MT3": "tab:green"}
PLANT_LABELS = {"closed-form": "closed-form plant", "mujoco": "MuJoCo plant"}

#: most points per line in full-length plots (zooms are never decimated)
MAX_POINTS = 2500
#: buckets of the min-max bands drawn for dense (chattering) series over a whole run
ENVELOPE_BUCKETS = 800


def save_figure(fig, path, dpi=120) -> Path:
    """Save atomically and close."""
    p = atomic_savefig(fig, path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return p


def overview_figure(res):
    """Tracking error (log scale) and applied torque per joint for one run, every axis labelled
    with its quantity and unit, the torque limits in the legend; a payload added mid-run is
    marked on every axis (and in the title), a ppc funnel and where the error left it on the
    error axes."""
    n = res.q.shape[1]
    adaptive = "J_bar" in res.internals and "kappa" in res.internals
    scaled = "beta" in res.internals  # adaptive_scheduled: J_bar = beta_hat M0(q)
    rho = res.internals.get("rho")
    if adaptive and rho is not None:  # ppc: its J_bar and kappa are drawn only if they moved
        adaptive = bool(np.ptp(res.internals["J_bar"], axis=0).any()
                        or np.ptp(res.internals["kappa"], axis=0).any())  # fmt: skip
    rows = 3 if adaptive or scaled else 2
    fig, axes = plt.subplots(rows, n, figsize=(4.2 * n, 3.2 * rows), sharex=True, squeeze=False)
    tau_max = res.scenario.tau_max_array()
    exits = funnel_exit_time(res.t, res.e, rho) if rho is not None else None
    payload_at = _payload_time(res)
    for i in range(n):
        ax = axes[0, i]
        ax.semilogy(
            res.t,
            np.abs(res.e[:, i]) + 1e-16,
            lw=0.8,
            label=f"|e{i + 1}| = |q{i + 1} − q{i + 1},d|",
        )
        if rho is not None:  # the prescribed-performance funnel (ppc)
            ax.semilogy(res.t, rho[:, i], "k--", lw=0.8, label=f"funnel ρ{i + 1}(t)")
            if np.isfinite(exits[i]):  # where the error left it (the run's funnel_exit_time_s)
                ax.axvline(exits[i], color="tab:red", lw=0.9,
                           label=f"left the funnel at {exits[i]:.4g} s")  # fmt: skip
        if payload_at is not None:
            for a in axes[:, i]:
                a.axvline(payload_at, color="tab:gray", ls="-.", lw=0.9,
                          label=f"payload added at {payload_at:.6g} s" if a is ax else None)  # fmt: skip
        ax.set_title(f"joint {i + 1}: tracking error")
        ax.set_ylabel(f"|e{i + 1}| (rad, log scale)")
        ax.set_xlabel("t (s)")
        ax.tick_params(labelbottom=True)  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
        ax = axes[1, i]
        ax.plot(res.t, res.tau_applied[:, i], lw=0.6, label=f"applied τ{i + 1}")
        if _limit_on_scale(tau_max[i], res.tau_applied[:, i]):
            ax.axhline(tau_max[i], color="k", ls=":", lw=0.8,
                       label=f"±τ_max = ±{tau_max[i]:g} N·m")  # fmt: skip
            ax.axhline(-tau_max[i], color="k", ls=":", lw=0.8)
        else:  # drawn, the limit would flatten the torque to a line (or overflow the axis)
            ax.plot([], [], " ", label=f"±τ_max = ±{tau_max[i]:g} N·m (off scale)")
        ax.set_title(f"joint {i + 1}: applied torque")
        ax.set_ylabel(f"τ{i + 1} (N·m)")
        ax.set_xlabel("t (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        if adaptive:
            _adaptive_axes(axes[2, i], res, i)
        elif scaled:
            _beta_axes(axes[2, i], res, i)
    rm = ", ".join(f"{v:.2e}" for v in res.rmse)
    left = "; the error left the funnel" if exits is not None and np.isfinite(exits).any() else ""
    payload = f"; payload added at {payload_at:.6g} s" if payload_at is not None else ""
    fig.suptitle(
        f"{res.controller} on {res.plant}: {res.message}{left}{payload}; RMSE {res.rmse_window} s"
        f" = [{rm}] rad"
    )
    fig.tight_layout()
    return fig


def _payload_time(res) -> float | None:
    """The time the plant took on a payload added mid-run (``uncertainty.payload_added_at_s``):
    the first sample at or after it, where the loop changes the plant
    (:func:`tdsmc.resolve.tables.change_step`); None without one, or when the run ended before
    it (diverged, or stopped)."""
    from ..resolve.tables import change_step

    t_at = float(res.scenario.uncertainty.payload_added_at_s)
    if not t_at > 0.0:
        return None
    k = change_step(t_at, float(res.scenario.time.sample_time_s))
    if k >= len(res.t):
        return None
    return float(res.t[k])


def _adaptive_axes(ax, res, i):
    """The adaptive state of joint ``i`` (docs/adaptive.md): J_bar (left axis) and the
    switching-gain factor kappa (right axis) over the run."""
    ax.plot(res.t, res.internals["J_bar"][:, i], color="tab:purple", lw=0.8,
            label=f"J̄{i + 1} (kg·m²)")  # fmt: skip
    ax.set_ylabel(f"J̄{i + 1} (kg·m²)")
    ax.set_xlabel("t (s)")
    ax.set_title(f"joint {i + 1}: adaptive J̄ and gain factor κ")
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelbottom=True)  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
    tw = ax.twinx()
    tw.plot(res.t, res.internals["kappa"][:, i], color="tab:green", lw=0.8, label=f"κ{i + 1}")
    tw.set_ylabel(f"κ{i + 1} (1)")
    lines = [ln for ln in ax.get_lines() + tw.get_lines() if not ln.get_label().startswith("_")]
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper right")


def _beta_axes(ax, res, i):
    """The adapted scale of ``J_bar = beta_hat M0(q)`` (``adaptive_scheduled``, one value for
    every joint, drawn on each joint's column) and the sliding variable's magnitude that drives
    it."""
    ax.plot(res.t, res.internals["beta"][:, i], color="tab:purple", lw=0.8,  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
            label="β̂ (J̄ = β̂ M0(q))")  # fmt: skip
    ax.set_ylabel("β̂ (1)")
    ax.set_xlabel("t (s)")
    ax.set_title(f"joint {i + 1}: adaptive TDE scale β̂")
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelbottom=True)  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
    tw = ax.twinx()
    tw.semilogy(res.t, np.abs(res.internals["S"][:, i]) + 1e-16, color="tab:green", lw=0.5,
                alpha=0.7, label=f"|S{i + 1}|")  # fmt: skip
    layer = (getattr(res, "controller_params", None) or {}).get("beta_layer")
    if layer:
        tw.axhline(layer, color="tab:green", ls="--", lw=0.8, label=f"layer {layer:g} rad/s")  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
    tw.set_ylabel(f"|S{i + 1}| (rad/s, log scale)")
    lines = [ln for ln in ax.get_lines() + tw.get_lines() if not ln.get_label().startswith("_")]
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper right")


# ------------------------------------------------------------------------------ small helpers

#: a limit line is drawn when it is at most this many times the largest value plotted
LIMIT_SCALE = 50.0


def _limit_on_scale(limit: float, y) -> bool:
    """Whether a horizontal limit line at ``±limit`` fits the plot of ``y`` readably (within
    :data:`LIMIT_SCALE` times its largest finite magnitude; always for an all-zero signal
    with a limit below 1e6)."""
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    peak = float(np.max(np.abs(y))) if y.size else 0.0
    if not math.isfinite(limit):  # pragma: no mutate (equivalent: inf and NaN also fail both comparisons below; said for the reader)
        return False
    return limit <= LIMIT_SCALE * peak if peak > 0 else limit <= 1e6


def decimate_minmax(t, y, max_points: int = MAX_POINTS):
    """At most ~``max_points`` samples of ``y(t)`` keeping each bucket's min and max (in time
    order), so the drawn envelope of a dense (chattering) signal is the same as undecimated."""
    t = np.asarray(t)
    y = np.asarray(y)
    n = y.shape[0]
    if n <= max_points:
        return t, y
    nb = max(1, max_points // 2)
    b = int(math.ceil(n / nb))
    nb = int(math.ceil(n / b))
    pad = nb * b - n
    yp = np.concatenate([y, np.full(pad, y[-1])]) if pad else y
    Y = yp.reshape(nb, b)
    base = np.arange(nb) * b
    idx = np.concatenate([base + np.argmin(Y, axis=1), base + np.argmax(Y, axis=1), [0, n - 1]])
    idx = np.unique(np.minimum(idx, n - 1))
    return t[idx], y[idx]


def intervals(t, mask, merge_gap: float = 0.0) -> list[tuple[float, float]]:
    """``[(t_start, t_end), ...]`` of the runs of True in ``mask`` (sample times), runs closer
    than ``merge_gap`` merged."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():  # pragma: no mutate (equivalent: an all-False mask has no starts below, so the loop returns [] too)
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.nonzero(d == 1)[0]
    ends = np.nonzero(d == -1)[0] - 1
    out: list[list[float]] = []
    for s, e in zip(starts, ends, strict=True):  # equivalent: starts and ends come from one mask, always the same length  # pragma: no mutate
        if out and t[s] - out[-1][1] <= merge_gap:
            out[-1][1] = float(t[e])
        else:
            out.append([float(t[s]), float(t[e])])
    return [(a, b) for a, b in out]


def _legend_handles(controllers, ref=True):
    h = [Line2D([], [], color=COLORS[c], lw=1.5, label=LABELS[c]) for c in controllers]
    if ref:
        h.insert(0, Line2D([], [], color="k", ls="--", lw=1.2, label="reference"))  # style only (line width, tick labels): the look, not the data  # pragma: no mutate
    return h


def _log_floor(values, default=1e-12) -> float:
    v = np.concatenate([np.ravel(x) for x in values]) if values else np.array([])
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return default
    lo = np.percentile(v, 0.5)
    return float(10.0 ** math.floor(math.log10(max(lo, 1e-15))))


def _line(ax, t, y, **kw):
    """A long series, min/max-decimated to at most MAX_POINTS points."""
    tt, yy = decimate_minmax(t, y)
    return ax.plot(tt, yy, **kw)


def _buckets(t, y, n_buckets):
    n = len(y)
    b = max(1, int(math.ceil(n / n_buckets)))
    nb = int(math.ceil(n / b))
    pad = nb * b - n
    yp = np.concatenate([y, np.full(pad, y[-1])]) if pad else y
    Y = yp.reshape(nb, b)
    tc = t[np.minimum(np.arange(nb) * b + b // 2, n - 1)]
    return tc, Y.min(axis=1), Y.max(axis=1)


def _envelope(
    ax, t, y, color, n_buckets=ENVELOPE_BUCKETS, alpha=0.35, upper=True, lw=0.9, zorder=2
):
    """A dense (chattering) series over a long span: its per-bucket min..max band (what a
    line of every sample would fill), plus the per-bucket maximum as a line when ``upper``."""
    t = np.asarray(t)
    y = np.asarray(y)
    if len(y) <= 2 * n_buckets:
        return ax.plot(t, y, color=color, lw=lw, zorder=zorder)
    tc, lo, hi = _buckets(t, y, n_buckets)
    ax.fill_between(tc, lo, hi, color=color, alpha=alpha, lw=0, zorder=zorder)
    if upper:
        ax.plot(tc, hi, color=color, lw=lw, zorder=zorder)
    else:  # the band's edges, so that a narrow band (a smooth signal) stays visible
        ax.plot(tc, hi, color=color, lw=0.5 * lw, zorder=zorder)
        ax.plot(tc, lo, color=color, lw=0.5 * lw, zorder=zorder)


def _shade(ax, ivs, color="0.5", alpha=0.18, label=None):
    for k, (a, b) in enumerate(ivs):
        ax.axvspan(
            a,
            b if b > a else a + 1e-3,
            color=color,
            alpha=alpha,
            lw=0,
            label=label if k == 0 else None,
        )


def _zoom_window(ivs, t_end, min_pad=0.02, max_len=None):
    """A window around the first cluster of intervals."""
    a, b = ivs[0]
    pad = max(min_pad, 0.25 * (b - a))
    lo, hi = max(0.0, a - pad), min(t_end, b + pad)
    if max_len is not None and hi - lo > max_len:
        hi = lo + max_len
    return lo, hi
