"""Figures, tables and pages: the report engine and its uses.

* :mod:`tdsmc.report.engine`: the engine. Figures as functions of data
  (:class:`~tdsmc.report.engine.FigureSpec`, :func:`~tdsmc.report.engine.draw_figures`), tables
  as data (:class:`~tdsmc.report.engine.Table`), pages from the Jinja2 templates of
  ``tdsmc/report/templates`` (:func:`~tdsmc.report.engine.render`,
  :func:`~tdsmc.report.engine.write_page`).
* :func:`reproduce` (:mod:`tdsmc.report.reproduction`): section 3.1 (Remark 1, Figure 1) and
  section 4 (Tables 1-2, T_max, Figures 5-10) of the paper for its four controllers, on the
  closed-form plant and/or the MuJoCo plant, written to one folder::

      DIR/report.html        one file: figures embedded (base64 PNG), tables inline
      DIR/figures/<name>.png and .pdf
      DIR/tables/<name>.csv
      DIR/summary.json       the numbers, for machines (see :func:`reproduce`)
      DIR/scenario.toml      the scenario that was run
      DIR/run.json           config, controller parameters, versions, seed, timings, command

  Its data (:mod:`~tdsmc.report.analysis`), figures (:mod:`~tdsmc.report.paper_figures`) and
  page (``templates/reproduce.html.j2``) are separate; the paper's numbers are quoted in
  :mod:`~tdsmc.report.paper`.
* :func:`overview_figure` / :func:`save_figure` (:mod:`tdsmc.report.figures`, with the plotting
  helpers every report shares): one run (used by ``tdsmc simulate``).

Everything the reproduction report concludes ("what agrees, what does not") is computed from
the numbers of the run by the small functions of :mod:`tdsmc.verdicts` (listed in
``summary.json`` under ``verdicts``), and the description of the experiment from the
scenario's fields. The numbers written in the code are the paper's own (its Tables 1-2, the
printed settling-time bounds, the ~0.3 s convergence time of section 4), the named criteria of
:mod:`tdsmc.verdicts` (e.g. "within a factor 3") and one documented figure quoted as such
(docs/substeps.md's substep sensitivity, used only when the run does not measure it).
"""

from __future__ import annotations

from .analysis import (
    ReproductionData,
    _agreement,
    _describe,
    _own_description,
    _paper_setup_note,
    _printed_match,
    _simulate_all,
    analyse,
    gamma_activity,
    plant_sync_info,
    steady_window,
)
from .figures import (
    COLORS,
    LABELS,
    PLANT_LABELS,
    decimate_minmax,
    intervals,
    overview_figure,
    save_figure,
)
from .paper import PAPER_BOUNDS, PAPER_CONVERGENCE_S, PAPER_RMSE, REMARK1_Y0, ZOOM_S
from .paper_figures import TORQUE_ZOOM_YLIM
from .progress import kernels_cached as _kernels_cached
from .progress import make_progress as _make_progress
from .reproduction import (
    FIGURES,
    _plateau_caption,
    figure_specs,
    report_tables,
    reproduce,
)
from .text import _fmt, _json_clean, _sci, _sci_html

__all__ = [
    "PAPER_RMSE",
    "PAPER_BOUNDS",
    "overview_figure",
    "reproduce",
    "save_figure",
]
