"""One run's self-contained page (``report.html`` of ``tdsmc simulate`` and ``tdsmc animate``):
what ran, the arm animated (:mod:`tdsmc.report.animation`), the overview figure when given."""

from __future__ import annotations

import base64
from pathlib import Path

from markupsafe import Markup

from . import engine
from .animation import Animation, player_html


def run_page_context(res, anim: Animation, scenario=None, overview_png: bytes | None = None,
                     links: dict[str, str] | None = None, provenance: str = "") -> dict:  # fmt: skip
    """What ``run.html.j2`` shows for the run ``res`` (a :class:`~tdsmc.result.Result`)."""
    import numpy as np

    sc = scenario if scenario is not None else res.scenario
    rmse = ""
    if res.ok and len(res.t):
        vals = np.asarray(res.rmse, dtype=float)
        rmse = ", ".join("n/a" if not np.isfinite(v) else f"{v:.3e}" for v in vals)
    ctrl = res.controller or "?"
    return {
        "title": f"tdsmc run: {ctrl} on {sc.robot.display_name}",
        "controller": ctrl,
        "robot": sc.robot.display_name,
        "plant": res.plant,
        "scenario_name": sc.name,
        "seed": sc.seed,
        "status": res.status,
        "message": res.message,
        "rmse": rmse,
        "window": tuple(sc.metrics.rmse_window_s),
        "player": Markup(player_html(anim, "arm", links=links)),
        "overview": None if overview_png is None
        else "data:image/png;base64," + base64.b64encode(overview_png).decode("ascii"),
        "provenance": provenance,
    }


def write_run_page(out_dir, res, anim: Animation, **kw) -> Path:
    """Write ``out_dir/report.html`` (see :func:`run_page_context`); return its path."""
    return engine.write_page(out_dir, "run.html.j2", run_page_context(res, anim, **kw))
