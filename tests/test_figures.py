"""Properties of the report's figures that a reader relies on (no pixel comparisons).

* Figure 10: every controller has its own panels (none hidden under another); in the saturation
  zoom no drawn data leaves the axes (commanded samples beyond are marked on the edge and
  counted in the title); the saturation marks sit outside the data area and mark exactly the
  method's own saturated samples.
* Figure 5: the zoom window is visible on the whole-run axes and fits gamma's active interval.
* Figure A1: the Proposed curve's step plateaus are explained by the switching-sequence
  agreement of the two runs, measured and drawn.
* overview.png: every axis has a quantity and unit, the limit lines are in a legend.
* Torque unit written N·m everywhere (figures, captions, tables), never "N.m".

A module-scoped context runs the paper's scenario shortened to 6 s on both plants.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from tdsmc import report as R
from tdsmc.controllers import PAPER_CONTROLLERS
from tdsmc.scenario import Scenario
from tdsmc.sim import simulate

DURATION = 6.0


def short_scenario():
    return Scenario().with_overrides(
        {"time.duration_s": DURATION, "metrics.rmse_window_s": [0.5, DURATION]}
    )


@pytest.fixture(scope="module")
def ctx():
    sc = short_scenario()
    c = R.ReproductionData(
        scenario=sc, plants=("closed-form", "mujoco"), controllers=PAPER_CONTROLLERS
    )
    c.runs = R._simulate_all(sc, c.controllers, c.plants, R._make_progress(False), None)
    c.metrics = {k: r.metrics() for k, r in c.runs.items()}
    R.analyse(c)
    return c


@pytest.fixture
def figure(ctx):
    figs = []

    def build(name):
        fig = R.FIGURES[name][0](ctx)
        figs.append(fig)
        fig.canvas.draw()  # layout and tick labels as in the saved file
        return fig

    yield build
    for f in figs:
        plt.close(f)


def texts_of(fig):
    """Every string a reader sees: titles, labels, legend entries, tick labels, free texts."""
    out = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    for lg in fig.legends:
        out += [t.get_text() for t in lg.get_texts()]
    for ax in fig.axes:
        out += [ax.get_title(loc) for loc in ("left", "center", "right")]
        out += [ax.get_xlabel(), ax.get_ylabel()]
        out += [t.get_text() for t in ax.texts]
        out += [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()]
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    return [t for t in out if t]


def axes_by_gid(fig, prefix):
    return {ax.get_gid(): ax for ax in fig.axes if (ax.get_gid() or "").startswith(prefix)}


# ------------------------------------------------------------------------------ Figure 10


def test_torques_every_controller_has_its_own_panels(ctx, figure):
    fig = figure("figure10_torques")
    n = ctx.scenario.n_dof
    for view in ("whole", "zoom"):
        panels = axes_by_gid(fig, view + ":")
        assert len(panels) == len(PAPER_CONTROLLERS) * n, sorted(panels)
        for c in PAPER_CONTROLLERS:
            for i in range(n):
                ax = panels[f"{view}:{c}:{i}"]
                labels = {ln.get_label() for ln in ax.get_lines()}
                others = {R.LABELS[o] for o in PAPER_CONTROLLERS if o != c}
                assert R.LABELS[c] in labels and not labels & others, (view, c, i, labels)
                drawn = [a for a in ax.get_lines() + list(ax.collections) if a.get_visible()]
                assert len(drawn) >= 2, (view, c, i)  # the method's data and the limits
    # the steady-state rows hold every controller too
    steady = axes_by_gid(fig, "steady:")
    for i in range(n):
        labels = set()
        for g in range(2):
            labels |= {ln.get_label() for ln in steady[f"steady:{g}:{i}"].get_lines()}
        assert {R.LABELS[c] for c in PAPER_CONTROLLERS} <= labels


def test_torque_zoom_keeps_data_on_the_axes_and_marks_what_is_clipped(ctx, figure):
    fig = figure("figure10_torques")
    tau_max = ctx.scenario.tau_max_array()
    n_clipped = 0
    for gid, ax in axes_by_gid(fig, "zoom:").items():
        _, c, i = gid.split(":")
        i = int(i)
        lo, hi = ax.get_ylim()
        for ln in ax.get_lines():
            y = np.asarray(ln.get_ydata(), dtype=float)
            assert y.size == 0 or (y.min() >= lo and y.max() <= hi), (gid, ln.get_gid())
        r = ctx.res(c)
        t0, t1 = ax.get_xlim()
        m = (r.t >= t0) & (r.t <= t1)
        beyond = int((np.abs(r.tau_cmd[m, i]) > hi).sum())
        marks = sum(len(ln.get_xdata()) for ln in ax.get_lines() if ln.get_gid() == "off_axis")
        assert marks == beyond, (gid, marks, beyond)
        if beyond:
            n_clipped += 1
            peak = float(np.abs(r.tau_cmd[m, i]).max())
            assert (
                f"off-axis: {beyond} sample" in ax.get_title() and f"{peak:.3g}" in ax.get_title()
            )
        assert hi == pytest.approx(R.TORQUE_ZOOM_YLIM * tau_max[i])
    assert n_clipped > 0  # the paper's run has commanded spikes beyond the axes (GNTSMC)


def test_torque_saturation_marks_are_the_methods_own_and_cover_no_data(ctx, figure):
    fig = figure("figure10_torques")
    K = ctx.scenario.time.sample_time_s
    tau_max = ctx.scenario.tau_max_array()
    seen = 0
    for gid, ax in axes_by_gid(fig, "zoom:").items():
        _, c, i = gid.split(":")
        i = int(i)
        # no shading inside the data area (the old grey axvspan covered most of each panel)
        assert not ax.patches, (gid, ax.patches)
        strips = [col for col in ax.collections if col.get_gid() == "saturation_strip"]
        r = ctx.res(c)
        t0, t1 = ax.get_xlim()
        m = (r.t >= t0) & (r.t <= t1)
        n_sat = int((np.abs(r.tau_cmd[m, i]) > tau_max[i]).sum())
        if not n_sat:
            assert not strips, gid
            continue
        (strip,) = strips
        seen += 1
        width = 0.0
        for path in strip.get_paths():
            v = path.vertices
            assert v[:, 1].min() >= 1.0 - 1e-12  # axes coordinates: above the data area
            width += v[:, 0].max() - v[:, 0].min()
        assert width == pytest.approx(n_sat * K, rel=1e-9), gid
    assert seen > 0


# ------------------------------------------------------------------------------ Figure 5


def test_gamma_zoom_window_is_visible_and_fits_gammas_activity(ctx, figure):
    info = ctx.data["gamma_info"]
    act = info["active_intervals"]
    assert act, "gamma is active in the paper's run (saturation at the start)"
    lo, hi = info["zoom"]
    a, b = act[0]
    assert lo <= a and hi >= b
    assert (b - a) / (hi - lo) >= 0.5  # the zoom is mostly gamma's activity
    fig = figure("figure05_gamma")
    n = ctx.scenario.n_dof
    for ax in fig.axes[:n]:  # the whole-run row
        assert "whole run" in ax.get_title()
        (span,) = [p for p in ax.patches if p.get_label() == "zoom window"]
        x = span.get_path().transformed(span.get_transform()).vertices[:, 0]
        bbox = ax.get_window_extent()
        assert (x.max() - x.min()) / bbox.width >= 0.2  # not a 1-pixel sliver
        # gamma's activity is drawn at full resolution: every sample up to the zoom's end
        (line,) = ax.get_lines()
        t = np.asarray(line.get_xdata())
        assert np.count_nonzero((t > 0) & (t <= hi)) >= round(hi / ctx.scenario.time.sample_time_s)


# ------------------------------------------------------------------------------ Figure A1


def test_plants_step_plateaus_are_explained_by_the_switching_sequences(ctx, figure):
    sync = R.plant_sync_info(ctx)
    levels = sync["proposed"]["levels"]
    for j, lv in enumerate(levels):
        assert 0.0 < lv["locked_share"] < 1.0, (j, lv)
        # locked (same sign(S) on every sample of a bucket): the plants' own difference;
        # unlocked: the switching limit cycle's size, at least 30x larger
        assert lv["unlocked_median"] > 30 * lv["locked_median"], (j, lv)
    caption = R._plateau_caption(ctx)
    assert "sign(S)" in caption and "locked" in caption
    fig = figure("figureA1_plants")
    n = ctx.scenario.n_dof
    lower = fig.axes[n : 2 * n]
    assert len(lower) == n
    for ax in lower:
        assert "sign(S" in ax.get_title() and "%" in ax.get_ylabel()
        assert any(ln.get_label() == "Proposed" for ln in ax.get_lines())


# ------------------------------------------------------------------------------ overview


def test_overview_labels_every_axis_and_the_limit_lines():
    sc = Scenario().with_overrides({"time.duration_s": 0.4, "metrics.rmse_window_s": [0.2, 0.4]})
    res = simulate(sc, "proposed")
    fig = R.overview_figure(res)
    try:
        tau_max = res.scenario.tau_max_array()
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert label and "(" in label and ")" in label, label  # quantity (unit)
        torque_axes = [ax for ax in fig.axes if "N·m" in ax.get_ylabel()]
        assert len(torque_axes) == res.q.shape[1]
        for i, ax in enumerate(torque_axes):
            entries = [t.get_text() for t in ax.get_legend().get_texts()]
            assert any("τ_max" in e and f"{tau_max[i]:g} N·m" in e for e in entries), entries
            assert any(ln.get_label().startswith("±τ_max") for ln in ax.get_lines())
    finally:
        plt.close(fig)


# ------------------------------------------------------------------------------ N·m


@pytest.mark.parametrize("name", ["figure05_gamma", "figure10_torques", "figureA1_plants"])
def test_figures_write_newton_metre_with_a_centred_dot(name, figure):
    texts = texts_of(figure(name))
    assert not [t for t in texts if "N.m" in t or "Nm" in t]
    if name == "figure10_torques":
        assert any("N·m" in t for t in texts)


def test_every_axis_of_the_touched_figures_has_labels(figure):
    for name in ("figure05_gamma", "figure10_torques", "figureA1_plants"):
        for ax in figure(name).axes:
            assert ax.get_xlabel() and ax.get_ylabel(), (name, ax.get_title())


def _page(ctx, agreement):
    """report.html of the module's run, rendered from its tables and figure specs (the figures
    not drawn: empty PNGs)."""
    from tdsmc.report import engine, reproduction

    figs = [engine.FigureOut(s, {}, b"", 0.0) for s in R.figure_specs(ctx)]
    timing = dict.fromkeys(("total_s", "simulation_s", "analysis_s", "figures_s", "writing_s"), 0.0)
    ctx.timing.update(timing)
    run = {"command_line": "tdsmc reproduce", "seed": ctx.scenario.seed, "versions": {},
           "controller_params": {c: {} for c in ctx.controllers}}  # fmt: skip
    tables = R.report_tables(ctx)
    context = reproduction.page_context(ctx, figs, tables, agreement, run)
    return tables, engine.render("reproduce.html.j2", **context)


def test_captions_and_tables_write_newton_metre_with_a_centred_dot(ctx):
    agreement = R._agreement(ctx)
    tables, html = _page(ctx, agreement)
    assert "N.m" not in html and "N·m" in html
    for it in agreement:
        assert "N.m" not in it["text"]
    for t in tables.values():
        assert not [h for h in t.columns + t.headers if "N.m" in str(h)]
    assert any("N·m" in str(h) for t in tables.values() for h in t.headers)


def test_page_escapes_the_scenario_name_and_description(ctx):
    """The page is rendered with autoescape: a scenario's own text never becomes markup."""
    import dataclasses

    evil = ctx.scenario.with_overrides(
        {"name": "<script>alert(1)</script>", "description": 'a <b>bold</b> & "quoted" claim'}
    )
    other = dataclasses.replace(ctx, scenario=evil, timing=dict(ctx.timing))
    agreement = R._agreement(ctx)
    _, html = _page(other, agreement)
    assert "<script>" not in html and "<b>bold</b>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "a &lt;b&gt;bold&lt;/b&gt; &amp; &#34;quoted&#34; claim" in html
