"""Figures and tables. ``overview_figure`` for one run; ``reproduce`` for the paper's section 4."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_savefig  # noqa: E402


def save_figure(fig, path, dpi=120) -> Path:
    """Save atomically and close."""
    p = atomic_savefig(fig, path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return p


def overview_figure(res):
    """Tracking error (log scale) and applied torque per joint for one run."""
    n = res.q.shape[1]
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6), sharex=True, squeeze=False)
    tau_max = res.scenario.tau_max_array()
    for i in range(n):
        ax = axes[0, i]
        ax.semilogy(res.t, np.abs(res.e[:, i]) + 1e-16, lw=0.8)
        ax.set_title(f"joint {i + 1}: |e| (rad)")
        ax.grid(True, which="both", alpha=0.3)
        ax = axes[1, i]
        ax.plot(res.t, res.tau_applied[:, i], lw=0.6, label="applied")
        ax.axhline(tau_max[i], color="k", ls=":", lw=0.8)
        ax.axhline(-tau_max[i], color="k", ls=":", lw=0.8)
        ax.set_title(f"joint {i + 1}: torque (N.m)")
        ax.set_xlabel("t (s)")
        ax.grid(True, alpha=0.3)
    rm = ", ".join(f"{v:.2e}" for v in res.rmse)
    fig.suptitle(
        f"{res.controller} on {res.plant}: {res.message}; RMSE {res.rmse_window} s = [{rm}] rad"
    )
    fig.tight_layout()
    return fig
