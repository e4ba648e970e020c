"""Pinned behaviour of the report helpers (issue 19, item 9): the number formats of
``report/text.py``, the plain progress lines of ``report/progress.py``, the figure specs,
tables and templates of ``report/engine.py``, and the plotting helpers of ``report/figures.py``
(the computed numbers, axis contents and labels; not the pixels). Each value is checked
against a hand count or a hand-built expectation."""

from __future__ import annotations

import dataclasses
import io
import math
import multiprocessing as mp
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from markupsafe import Markup

from tdsmc.report import engine as E
from tdsmc.report import figures as F
from tdsmc.report import progress as P
from tdsmc.report import text as T

# ------------------------------------------------------------------------------ text


def test_finite_and_fmt():
    assert T._finite(1.5) and T._finite(0) and T._finite("2.5")
    assert not T._finite(None) and not T._finite(math.nan) and not T._finite(math.inf)
    assert not T._finite("abc") and not T._finite([1, 2])
    assert T._fmt(0.000123456) == "0.000123"
    assert T._fmt(None) == "n/a" and T._fmt(math.nan, none="-") == "-"
    assert T._fmt(2.0, ".2f") == "2.00"


def test_sci_plain_and_html():
    assert T._sci(3.8171e-5) == "3.817e-05"
    assert T._sci(math.nan) == "n/a" and T._sci(None) == "n/a"
    assert T._sci(1234.5, 1) == "1.2e+03"
    assert T._sci_html(3.8171e-5) == Markup("3.817×10<sup>−5</sup>")
    assert T._sci_html(2.5e7) == Markup("2.500×10<sup>7</sup>")
    assert T._sci_html(4.2) == Markup("4.200")  # exponent 0: the mantissa alone
    assert T._sci_html(0.0) == Markup("0")
    assert T._sci_html(0.25) == Markup("2.500×10<sup>−1</sup>")
    assert T._sci_html(math.inf) == Markup("n/a") and T._sci_html(None) == Markup("n/a")
    assert T._sci_html(12.0, 1) == Markup("1.2×10<sup>1</sup>")
    assert isinstance(T._sci_html(1.0), Markup)


def test_json_clean_replaces_every_non_finite():
    data = {1: [1.0, math.nan, (math.inf, 2)], "a": np.array([np.nan, 3.0]), "b": np.float64(-np.inf),
            "c": np.int64(4), "d": "x", "e": None}
    out = T._json_clean(data)
    assert out == {"1": [1.0, None, [None, 2]], "a": [None, 3.0], "b": None, "c": 4, "d": "x", "e": None}
    assert type(out["c"]) is int


def test_vec3_and_param_text():
    assert T._vec3(2.0).tolist() == [2.0, 2.0, 2.0]
    assert T._vec3([1.0]).tolist() == [1.0, 1.0, 1.0]
    assert T._vec3(5.0, n=2).tolist() == [5.0, 5.0]
    assert T._vec3([1.0, 2.0, 3.0]).tolist() == [1.0, 2.0, 3.0]
    assert T._fmt_param("auto") == "auto"
    assert T._fmt_param(0.5) == "0.5"
    assert T._fmt_param(0.5, diag=True) == "diag(0.5, 0.5, 0.5)"
    assert T._fmt_param(2, diag=True, n=2) == "diag(2, 2)"
    assert T._fmt_param([1.0, 2.0]) == "[1, 2]"
    assert T._fmt_param([3.0, 3.0, 3.0]) == "3"  # equal entries: one number
    assert T._fmt_param([3.0]) == "3"
    assert T._fmt_param((1, 2), diag=True) == "diag(1, 2)"
    assert T._strip_tags("a<sup>2</sup> <b>b</b>") == "a2 b"


# ------------------------------------------------------------------------------ progress


def test_null_progress_does_nothing(capsys):
    p = P.make_progress(False)
    assert type(p) is P._NullProgress
    with p as q:
        assert q is p
        assert q.add_task("x", total=3) == 0 and q.add_task("y") == 0
        q.advance(0)
        q.update(0, description="y")
    assert p.__exit__(None, None, None) is False
    assert capsys.readouterr() == ("", "")


def _lines(buf):
    return [ln.rsplit(" [", 1)[0] for ln in buf.getvalue().splitlines()]


def test_plain_progress_lines():
    buf = io.StringIO()
    p = P._PlainProgress(stream=buf)
    with p as q:
        assert q is p
        a = p.add_task("simulating", total=4)
        b = p.add_task("writing", total=1)
        assert (a, b) == (0, 1)
        p.advance(a)
        p.advance(a, advance=2)
        p.update(a, completed=2)
        p.update(a, advance=1)
        p.update(a)  # the same line again: not repeated
        p.update(b, description="written")
        p.update(a, description="simulated", completed=4)
    assert p.__exit__(None, None, None) is False
    assert _lines(buf) == [
        "tdsmc: simulating 0/4",
        "tdsmc: writing",  # a total of 1: no count
        "tdsmc: simulating 1/4",
        "tdsmc: simulating 3/4",
        "tdsmc: simulating 2/4",
        "tdsmc: simulating 3/4",
        "tdsmc: written",
        "tdsmc: simulated 4/4",
    ]
    assert all(ln.endswith(" s]") for ln in buf.getvalue().splitlines())
    buf2 = io.StringIO()
    p2 = P._PlainProgress(stream=buf2)
    p2.add_task("no total")
    p2.add_task("two", total=2)
    assert _lines(buf2) == ["tdsmc: no total", "tdsmc: two 0/2"]


def test_plain_progress_flushes_each_line():
    """A pipe or a log gets each stage when it happens, not when a buffer fills."""

    class Stream(io.StringIO):
        flushed: list

        def flush(self):
            self.flushed.append(self.getvalue())

    st = Stream()
    st.flushed = []
    p = P._PlainProgress(stream=st)
    p.add_task("a", total=2)
    p.advance(0)
    assert [_lines(io.StringIO(v)) for v in st.flushed[-2:]] == [["tdsmc: a 0/2"], ["tdsmc: a 0/2", "tdsmc: a 1/2"]]


def test_plain_progress_defaults_to_stderr(capsys):
    p = P._PlainProgress()
    p.add_task("stage", total=2)
    err = capsys.readouterr().err
    assert err.startswith("tdsmc: stage 0/2 [")


def test_make_progress_in_a_pipe_is_plain(monkeypatch):
    import rich.console

    monkeypatch.setattr(rich.console.Console, "is_terminal", property(lambda self: False))
    assert isinstance(P.make_progress(True), P._PlainProgress)
    monkeypatch.setattr(rich.console.Console, "is_terminal", property(lambda self: True))
    bar = P.make_progress(True)
    import rich.progress

    assert isinstance(bar, rich.progress.Progress)
    assert bar.live.transient is False


def test_kernel_marker(tmp_path, monkeypatch):
    cache = tmp_path / "a" / "cache"  # not there yet, nor its parent
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert P._kernel_dir() == cache
    assert P._loop_marker("mujoco") == cache / "tdsmc-loop-mujoco.compiled"
    assert not P.kernels_cached("closed-form")
    P.mark_kernels_compiled("closed-form")  # creates the folders
    assert (cache / "tdsmc-loop-closed-form.compiled").is_file()
    assert not P.kernels_cached("closed-form")  # a marker without any cached kernel
    (cache / "sub").mkdir()
    (cache / "sub" / "k.nbi").write_bytes(b"")
    assert P.kernels_cached("closed-form") and not P.kernels_cached("mujoco")
    (cache / "tdsmc-loop-closed-form.compiled").unlink()
    assert not P.kernels_cached("closed-form")  # kernels without the loop's marker
    P.mark_kernels_compiled("closed-form")  # again, in the folder that exists now
    P.mark_kernels_compiled("mujoco")
    assert P.kernels_cached("closed-form") and P.kernels_cached("mujoco")
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")
    from tdsmc._jit import cache_dir

    assert P._kernel_dir() == __import__("pathlib").Path(cache_dir())
    # a cache that cannot be written: no error
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "file"))
    (tmp_path / "file").write_text("x")
    P.mark_kernels_compiled("closed-form")


# ------------------------------------------------------------------------------ engine


def _fig(data=None):
    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot([0, 1], [0, 1])
    return fig


def test_figure_spec_is_frozen_and_names_are_plain_stems():
    s = E.FigureSpec("fig1", _fig)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "other"
    for bad in ("", ".hidden", "a/b", "a\\b", "a:b", "a*b", "a?b", 'a"b', "a<b", "a>b", "a|b"):
        with pytest.raises(ValueError, match="plain file stem"):
            E.FigureSpec(bad, _fig)
    assert E.FigureSpec("a.b-c_d", _fig).name == "a.b-c_d"
    fo = E.FigureOut(s, {}, None, 0.0)
    with pytest.raises(ValueError, match="no PNG"):
        fo.data_uri
    assert fo.alt == "fig1" and fo.caption == "" and fo.name == "fig1"
    fo2 = E.FigureOut(E.FigureSpec("f", _fig, caption="c", alt="a"), {}, b"\x89PNG", 0.0)
    assert fo2.data_uri == "data:image/png;base64,iVBORw==" and fo2.alt == "a" and fo2.caption == "c"


def test_lighten_drops_minor_ticks_from_two_decades_on():
    from matplotlib.ticker import NullLocator

    for lim, dropped in (((1.0, 100.0), True), ((1.0, 99.0), False), ((1e-3, 1.0), True),
                         ((100.0, 1.0), True), ((1.0, 10.0), False)):  # fmt: skip
        fig, ax = plt.subplots()
        ax.set_yscale("log")
        ax.set_ylim(*lim)
        ax.set_xscale("log")
        ax.set_xlim(1.0, 5.0)
        E.lighten(fig)
        assert isinstance(ax.yaxis.get_minor_locator(), NullLocator) is dropped, lim
        assert not isinstance(ax.xaxis.get_minor_locator(), NullLocator)
        plt.close(fig)
    fig, ax = plt.subplots()  # a linear axis keeps its minor locator
    ax.set_ylim(1.0, 1000.0)
    before = type(ax.yaxis.get_minor_locator())
    E.lighten(fig)
    assert type(ax.yaxis.get_minor_locator()) is before
    plt.close(fig)


def _child_worker_init(parent, conn):
    import ctypes
    import signal

    E._worker_init(parent)
    sig = ctypes.c_int(-1)
    ctypes.CDLL(None).prctl(2, ctypes.byref(sig), 0, 0, 0)  # PR_GET_PDEATHSIG
    conn.send((sig.value == signal.SIGKILL, signal.getsignal(signal.SIGINT) == signal.SIG_IGN))
    os._exit(7)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork and prctl: Linux")
def test_worker_init_ends_with_a_missing_parent():
    ctx = mp.get_context("fork")
    for parent_is_me, code in ((True, 7), (False, 0)):
        a, b = ctx.Pipe()
        pid = os.getpid() if parent_is_me else 1  # pid 1 is never our parent
        pr = ctx.Process(target=_child_worker_init, args=(pid, b))
        pr.start()
        pr.join(20)
        assert pr.exitcode == code, parent_is_me
        assert a.poll() is parent_is_me
        if parent_is_me:  # it dies with its parent (SIGKILL), and leaves Ctrl-C to the parent
            assert a.recv() == (True, True)


def test_draw_figures_order_callback_and_formats(tmp_path):
    seen = []
    specs = [E.FigureSpec("cheap", _fig, cost=1.0), E.FigureSpec("slow", _fig, cost=5.0),
             E.FigureSpec("mid", _fig, cost=2.0)]  # fmt: skip
    outs = E.draw_figures(specs, None, tmp_path / "new", progress=lambda fo: seen.append(fo.name),
                          workers=1)  # fmt: skip
    assert seen == ["slow", "mid", "cheap"]  # slow figures first
    assert [o.name for o in outs] == ["cheap", "slow", "mid"]  # returned in the specs' order
    assert all(o.png.startswith(b"\x89PNG") for o in outs)
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["cheap.png", "mid.png", "slow.png"]
    outs = E.draw_figures(specs[:1], None, tmp_path / "pdf", formats=("pdf",))  # no progress
    assert outs[0].png is None and outs[0].paths["pdf"].read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError, match="at least one format"):
        E.draw_figures(specs, None, tmp_path / "x", formats=())
    with pytest.raises(ValueError, match="repeated: cheap"):
        E.draw_figures(specs + specs[:1], None, tmp_path / "x")


def test_one_worker_draws_in_this_process_and_the_first_format_fixes_the_layout(tmp_path,
                                                                                monkeypatch):
    """workers=1 never starts a pool (a pool of one is a fork for nothing), and the layout
    computed for the first format is kept for the others (the PNG and the PDF agree)."""

    def no_pool(*a, **k):
        raise AssertionError("a pool was started for one worker")

    monkeypatch.setattr(mp, "get_context", no_pool)  # engine imports multiprocessing lazily
    drawn = []

    def constrained(data=None):
        fig, ax = plt.subplots(figsize=(2, 1.5), layout="constrained")
        ax.plot([0, 1], [0, 1])
        drawn.append(fig)
        return fig

    specs = [E.FigureSpec("a", constrained), E.FigureSpec("b", constrained)]
    E.draw_figures(specs, None, tmp_path, formats=("png", "pdf"), workers=1)
    assert [type(f.get_layout_engine()).__name__ for f in drawn] == ["PlaceHolderLayoutEngine"] * 2
    E.draw_figures(specs[:1], None, tmp_path / "one", formats=("png",), workers=1)
    assert type(drawn[-1].get_layout_engine()).__name__ == "PlaceHolderLayoutEngine"


def test_draw_figures_default_workers_in_parallel(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(E.os, "cpu_count", lambda: 2)
    specs = [E.FigureSpec(f"f{k}", _fig) for k in range(2)]
    outs = E.draw_figures(specs, None, tmp_path, progress=lambda fo: seen.append(fo.name))
    assert sorted(seen) == ["f0", "f1"] and [o.name for o in outs] == ["f0", "f1"]
    assert all(o.png.startswith(b"\x89PNG") for o in outs)


def test_html_text_and_table_cells():
    assert E.html_text(Markup("3.8×10<sup>−5</sup>")) == "3.8×10^−5"
    assert E.html_text(Markup("τ<sub>max</sub><br>x")) == "τ_max x"
    assert E.html_text(2.5) == "2.5"
    t = E.Table(("a", "b", "c", "d"), [("x", 1.23456, None, 2.0), ("y", math.nan, 3, "text")],
                formats=(None, ".2f", lambda v: f"<{v}>", ".1f"), missing="—")  # fmt: skip
    assert t.display_rows() == [["x", "1.23", "<None>", "2.0"], ["y", "—", "<3>", "text"]]
    t2 = E.Table(("a", "b"), [(None, Markup("<b>m</b>"))])
    assert t2.display_rows() == [["n/a", Markup("<b>m</b>")]]
    assert t2.cell(0, 5) == "5"
    assert t2.headers == ("a", "b")
    t3 = E.Table(["a", "b"], [[1, 2]], labels=["A", "B"], notes="one note")
    assert t3.headers == ("A", "B") and t3.notes == ("one note",) and t3.rows == ((1, 2),)


def test_table_shape_checks():
    with pytest.raises(ValueError, match=r"rows \[1\] do not have 2 values"):
        E.Table(("a", "b"), [(1, 2), (1,)])
    with pytest.raises(ValueError, match="labels has 1 entries; expected 2"):
        E.Table(("a", "b"), [(1, 2)], labels=("A",))
    with pytest.raises(ValueError, match="formats has 3 entries; expected 2"):
        E.Table(("a", "b"), [(1, 2)], formats=(None, None, None))
    E.Table(("a", "b"), [(1, 2)], labels=("A", "B"), formats=(None, None))  # the right lengths


def test_table_markdown_and_csv():
    t = E.Table(("name", "x|y", "z"), [("a|b", 1.5, math.inf), ("c\nd", None, 2)],
                formats=(None, ".1f", ".0f"), left=(0, 2))  # fmt: skip
    assert t.to_markdown() == (
        "| name | x\\|y | z |\n"
        "|:---|---:|:---|\n"
        "| a\\|b | 1.5 | n/a |\n"
        "| c d | n/a | 2 |\n"
    )
    assert t.to_csv() == 'name,x|y,z\na|b,1.5,\n"c\nd",,2\n'


def test_write_tables_and_page(tmp_path):
    t = E.Table(("a",), [(1,)], name="t1")
    paths = E.write_tables([t], tmp_path)
    assert paths == [tmp_path / "t1.csv"] and (tmp_path / "t1.csv").read_text() == "a\n1\n"
    assert E.write_tables({"other": t}, tmp_path) == [tmp_path / "other.csv"]
    with pytest.raises(ValueError, match="without a name"):
        E.write_tables([E.Table(("a",), [(1,)])], tmp_path)
    env = E.environment()
    assert env.from_string("{{ x }}").render(x="<b>") == "&lt;b&gt;"  # autoescape
    assert env.from_string("{% if 1 %}\nx{% endif %}").render() == "x"  # trim_blocks
    assert env.from_string("  {% if 1 %}x{% endif %}").render() == "x"  # lstrip_blocks
    assert env.from_string("{{ v | fmt('.2f') }} {{ n | fmt }}").render(v=1.234, n=None) == "1.23 n/a"
    p = E.write_page(tmp_path, "base.html.j2", {"title": "T"}, name="p.html")
    assert p == tmp_path / "p.html" and "<html" in p.read_text()


# ------------------------------------------------------------------------------ figures


def test_limit_on_scale():
    assert F._limit_on_scale(10.0, [0.5, -0.1])  # 10 <= 50 * 0.5
    assert not F._limit_on_scale(30.0, [0.5, -0.1])  # 30 > 25
    assert F._limit_on_scale(25.0, [-0.5])  # exactly 50 times: drawn
    assert not F._limit_on_scale(math.inf, [1.0]) and not F._limit_on_scale(math.nan, [1.0])
    assert F._limit_on_scale(1e6, np.zeros(4)) and not F._limit_on_scale(1.5e6, np.zeros(4))
    assert F._limit_on_scale(5.0, [math.nan, 0.2])  # non-finite samples ignored
    assert F._limit_on_scale(100.0, [])


def test_decimate_minmax_keeps_the_envelope():
    t = np.arange(2500.0)
    y = np.sin(t)
    tt, yy = F.decimate_minmax(t, y)
    assert tt is t and yy is y  # at most MAX_POINTS: untouched
    rng = np.random.default_rng(3)
    for n, mp_ in ((2501, F.MAX_POINTS), (10_007, 100), (1000, 10), (1001, 1)):
        t = np.linspace(0.0, 1.0, n)
        y = rng.standard_normal(n)
        tt, yy = F.decimate_minmax(t, y, mp_) if mp_ != F.MAX_POINTS else F.decimate_minmax(t, y)
        assert len(tt) < n and len(tt) <= max(2, mp_) + 2
        assert np.all(np.diff(tt) > 0)  # time order, no repeats
        assert tt[0] == t[0] and tt[-1] == t[-1]
        assert yy.max() == y.max() and yy.min() == y.min()
        # every bucket keeps its own min and max
        nb = max(1, mp_ // 2)
        b = math.ceil(n / nb)
        for k in range(0, n, b):
            seg = y[k:k + b]
            assert seg.max() in yy and seg.min() in yy
        np.testing.assert_array_equal(yy, y[np.searchsorted(t, tt)])


def test_intervals_by_hand():
    t = np.arange(10) * 0.1
    m = [0, 1, 1, 0, 0, 1, 0, 0, 1, 1]
    assert F.intervals(t, m) == [(0.1, 0.2), (0.5, 0.5), (0.8, 0.9)]
    assert F.intervals(t, np.zeros(10)) == []
    gap = float(t[5] - t[2])  # 0.3: merged at exactly the gap
    assert F.intervals(t, m, merge_gap=gap) == [(0.1, 0.5), (0.8, 0.9)]
    assert F.intervals(t, m, merge_gap=np.nextafter(gap, 0)) == [(0.1, 0.2), (0.5, 0.5), (0.8, 0.9)]
    assert F.intervals(t, np.ones(10)) == [(0.0, 0.9)]


def test_legend_handles():
    h = F._legend_handles(["proposed", "ntsmc"])
    assert [x.get_label() for x in h] == ["reference", "Proposed", "NTSMC"]
    assert h[0].get_linestyle() == "--" and h[1].get_color() == "tab:red"
    assert [x.get_label() for x in F._legend_handles(["gntsmc"], ref=False)] == ["GNTSMC"]


def test_beta_axes_draw_the_data_the_layer_and_one_legend():
    """adaptive_scheduled's row of the overview: beta_hat on the left, |S| on a log twin axis
    (a floor of 1e-16 only for the exact zeros), the boundary layer when the parameters give
    one, and one legend for both axes."""
    t = np.linspace(0.0, 1.0, 6)
    beta = np.linspace(0.5, 0.9, 6)[:, None] * np.ones((1, 2))
    S = np.array([[0.0, 1e-3], [-2e-3, 0.0], [0.5, -0.1], [1e-8, 1e-8], [-1.0, 2.0], [3e-5, 0.0]])
    res = SimpleNamespace(t=t, internals={"beta": beta, "S": S},
                          controller_params={"beta_layer": 0.05})  # fmt: skip
    fig, ax = plt.subplots()
    F._beta_axes(ax, res, 1)
    (b_line,) = ax.get_lines()
    np.testing.assert_array_equal(b_line.get_ydata(), beta[:, 1])
    tw = [a for a in fig.axes if a is not ax][0]
    s_line, layer = tw.get_lines()
    y = np.asarray(s_line.get_ydata())
    zero = S[:, 1] == 0.0
    assert (y[zero] == 1e-16).all() and zero.sum() == 2  # the exact zeros at the floor, drawn
    np.testing.assert_allclose(y[~zero], np.abs(S[~zero, 1]), rtol=1e-7, atol=0)  # + 1e-16 at most
    assert tw.get_yscale() == "log" and list(layer.get_ydata()) == [0.05, 0.05]
    labels = [x.get_text() for x in ax.get_legend().get_texts()]
    assert labels == ["β̂ (J̄ = β̂ M0(q))", "|S2|", "layer 0.05 rad/s"]
    assert ax.get_title() == "joint 2: adaptive TDE scale β̂"
    plt.close(fig)
    fig, ax = plt.subplots()  # no layer in the parameters: no line for it
    F._beta_axes(ax, SimpleNamespace(t=t, internals={"beta": beta, "S": S}), 0)
    assert len([a for a in fig.axes if a is not ax][0].get_lines()) == 1
    plt.close(fig)


def test_log_floor():
    assert F._log_floor([]) == 1e-12 and F._log_floor([], default=2.0) == 2.0
    assert F._log_floor([np.zeros(5), [-1.0, math.nan]]) == 1e-12  # nothing positive
    assert F._log_floor([np.r_[np.zeros(10), np.full(10, 2e-3)]]) == 1e-3  # zeros ignored
    assert F._log_floor([[3.5e-7] * 3]) == pytest.approx(1e-7)
    assert F._log_floor([[1e-20]]) == pytest.approx(1e-15)  # floored at 1e-15
    v = np.logspace(-6, 0, 1001)  # the 0.5 % percentile: 10 ** -5.97
    assert F._log_floor([v]) == pytest.approx(1e-6)


def test_buckets_and_envelope():
    t = np.arange(7.0)
    y = np.array([3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0])
    tc, lo, hi = F._buckets(t, y, 3)  # b = 3 samples a bucket, the last padded with y[-1]
    assert tc.tolist() == [1.0, 4.0, 6.0]
    assert lo.tolist() == [1.0, 1.0, 2.0] and hi.tolist() == [4.0, 9.0, 2.0]
    tc, lo, hi = F._buckets(t[:5], y[:5], 10)  # fewer samples than buckets: one each
    assert tc.tolist() == t[:5].tolist() and lo.tolist() == y[:5].tolist()
    fig, ax = plt.subplots()
    F._envelope(ax, np.arange(20.0), np.arange(20.0), "r", n_buckets=10)  # 20 <= 2 * 10: a line
    assert len(ax.lines) == 1 and not ax.collections and ax.lines[0].get_linewidth() == 0.9
    F._envelope(ax, np.arange(21.0), np.arange(21.0), "r", n_buckets=10, lw=2.0)
    assert len(ax.lines) == 2 and len(ax.collections) == 1 and ax.lines[1].get_linewidth() == 2.0
    F._envelope(ax, np.arange(21.0), np.arange(21.0), "b", n_buckets=10, upper=False, lw=2.0)
    assert len(ax.lines) == 4 and ax.lines[2].get_linewidth() == 1.0 == ax.lines[3].get_linewidth()
    np.testing.assert_array_equal(ax.lines[3].get_ydata(), F._buckets(np.arange(21.0), np.arange(21.0), 10)[1])
    plt.close(fig)


def test_shade_and_zoom_window():
    fig, ax = plt.subplots()
    F._shade(ax, [(1.0, 2.0), (3.0, 3.0)], label="sat")
    assert len(ax.patches) == 2
    assert [p.get_label() for p in ax.patches][0] == "sat"
    # each span from its start to its end; a one-sample interval 1 ms wide, to the right of it
    spans = [(p.get_x(), p.get_x() + p.get_width()) for p in ax.patches]
    assert spans == [(1.0, 2.0), (3.0, pytest.approx(3.001, abs=1e-12))]
    plt.close(fig)
    assert F._zoom_window([(1.0, 1.4)], 10.0) == (pytest.approx(0.9), pytest.approx(1.5))
    assert F._zoom_window([(1.0, 1.04)], 10.0) == (pytest.approx(0.98), pytest.approx(1.06))
    assert F._zoom_window([(0.01, 9.99)], 10.0) == (0.0, 10.0)
    assert F._zoom_window([(1.0, 5.0)], 10.0, max_len=2.0) == (0.0, 2.0)
    assert F._zoom_window([(2.0, 2.4)], 10.0, max_len=2.0) == (pytest.approx(1.9), pytest.approx(2.5))


def _fake_result(n=2, adaptive=False, tau_max=5.0, rho=False, payload_at=0.0):
    t = np.linspace(0.0, 1.0, 11)
    e = np.outer(np.exp(-t), np.arange(1, n + 1)) * 1e-3
    tau = np.outer(np.sin(t), np.ones(n))
    internals = {}
    if adaptive:
        internals = {"J_bar": np.ones((11, n)), "kappa": np.full((11, n), 2.0)}
    if rho:
        internals["rho"] = np.full((11, n), 0.1)
    sc = SimpleNamespace(tau_max_array=lambda: np.full(n, tau_max),
                         uncertainty=SimpleNamespace(payload_added_at_s=payload_at),
                         time=SimpleNamespace(sample_time_s=0.1))  # fmt: skip
    return SimpleNamespace(q=np.zeros((11, n)), e=e, t=t, tau_applied=tau, internals=internals,
                           scenario=sc, controller="proposed", plant="closed-form",
                           message="completed", rmse=[1e-3] * n, rmse_window=(0.0, 1.0))  # fmt: skip


def test_overview_figure_axes_and_labels():
    import warnings

    with warnings.catch_warnings():  # nothing for the user's terminal (issue 19, item 8)
        warnings.simplefilter("error")
        fig = F.overview_figure(_fake_result(n=2))
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_yscale() == "log" and axes[0, 1].get_ylabel() == "|e2| (rad, log scale)"
    assert axes[1, 1].get_ylabel() == "τ2 (N·m)" and axes[1, 0].get_xlabel() == "t (s)"
    assert axes[0, 0].get_title() == "joint 1: tracking error"
    assert axes[1, 0].get_title() == "joint 1: applied torque"
    limit = [ln for ln in axes[1, 0].lines if ln.get_linestyle() == ":"]
    assert sorted(float(ln.get_ydata()[0]) for ln in limit) == [-5.0, 5.0]
    assert all(ln.get_linewidth() == 0.8 for ln in limit)
    labels = [t.get_text() for t in axes[1, 0].get_legend().get_texts()]
    assert labels == ["applied τ1", "±τ_max = ±5 N·m"]
    np.testing.assert_allclose(axes[0, 1].lines[0].get_ydata(), np.exp(-np.linspace(0, 1, 11)) * 2e-3 + 1e-16)
    for ax in axes.ravel():
        assert ax.xaxis.get_gridlines()[0].get_visible()
        assert ax.xaxis.get_gridlines()[0].get_alpha() == 0.3
    assert "RMSE (0.0, 1.0) s = [1.00e-03, 1.00e-03] rad" in fig._suptitle.get_text()
    plt.close(fig)
    fig = F.overview_figure(_fake_result(n=1, tau_max=1e9, rho=True))  # off scale; the funnel
    ax0, ax1 = fig.axes
    assert [t.get_text() for t in ax1.get_legend().get_texts()] == ["applied τ1", "±τ_max = ±1e+09 N·m (off scale)"]
    assert [t.get_text() for t in ax0.get_legend().get_texts()] == ["|e1| = |q1 − q1,d|", "funnel ρ1(t)"]
    plt.close(fig)


def test_overview_figure_marks_a_payload_added_mid_run():
    fig = F.overview_figure(_fake_result(n=2, payload_at=0.5))
    axes = np.array(fig.axes).reshape(2, 2)
    for ax in axes.ravel():  # every axis, the error's legend names it
        marks = [ln for ln in ax.lines if ln.get_linestyle() == "-."]
        assert len(marks) == 1 and marks[0].get_xdata()[0] == 0.5
    assert "payload added at 0.5 s" in [t.get_text() for t in axes[0, 1].get_legend().get_texts()]
    assert "; payload added at 0.5 s;" in fig._suptitle.get_text()
    plt.close(fig)
    # between samples: marked where the loop changes the plant, the next sample
    fig = F.overview_figure(_fake_result(n=1, payload_at=0.55))
    assert fig.axes[0].lines[-1].get_xdata()[0] == pytest.approx(0.6, abs=1e-15)
    assert "; payload added at 0.6 s;" in fig._suptitle.get_text()
    plt.close(fig)
    # none, or after the run's last sample (a run that ended early): nothing marked
    for res in (_fake_result(n=2), _fake_result(n=2, payload_at=1.05)):
        fig = F.overview_figure(res)
        assert not [ln for ax in fig.axes for ln in ax.lines if ln.get_linestyle() == "-."]
        assert "payload" not in fig._suptitle.get_text()
        assert fig.axes[0].get_xlim()[1] < 1.1  # the axis is the run's
        plt.close(fig)


def test_overview_figure_of_an_adaptive_run():
    import warnings

    with warnings.catch_warnings():  # nothing for the user's terminal
        warnings.simplefilter("error")
        fig = F.overview_figure(_fake_result(n=2, adaptive=True))
    assert len(fig.axes) == 3 * 2 + 2  # three rows, a twin axis for kappa on each joint
    ax = fig.axes[4]
    assert ax.get_ylabel() == "J̄1 (kg·m²)" and ax.get_title() == "joint 1: adaptive J̄ and gain factor κ"
    assert ax.lines[0].get_linewidth() == 0.8 and ax.lines[0].get_color() == "tab:purple"
    assert ax.xaxis.get_gridlines()[0].get_alpha() == 0.3
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["J̄1 (kg·m²)", "κ1"]
    plt.close(fig)


def test_save_figure_is_atomic_and_closes(tmp_path):
    fig = _fig()
    p = F.save_figure(fig, tmp_path / "a.png")
    assert p.read_bytes().startswith(b"\x89PNG") and not plt.fignum_exists(fig.number)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.png"]


def test_templates_is_the_packages_template_folder():
    folder = E.templates()
    names = sorted(p.name for p in folder.iterdir() if not p.name.startswith("__"))
    src = Path(E.__file__).parent / "templates"
    assert names == sorted(p.name for p in src.iterdir() if not p.name.startswith("__"))
    assert "base.html.j2" in names and folder.joinpath("base.html.j2").is_file()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the pool forks: Linux")
def test_two_workers_and_two_figures_draw_in_a_pool(tmp_path, monkeypatch):
    """Two workers and two figures are the smallest case that forks: each figure is drawn in a
    child process (the pid that drew it written next to the output), not in this one."""
    pids = {}
    real = E._draw_one

    def spy(spec, *a, **k):
        out = real(spec, *a, **k)
        (tmp_path / f"pid_{spec.name}").write_text(str(os.getpid()))
        return out

    monkeypatch.setattr(E, "_draw_one", spy)
    specs = [E.FigureSpec(f"g{k}", _fig) for k in range(2)]
    E.draw_figures(specs, None, tmp_path / "out", workers=2)
    for k in range(2):
        pids[k] = int((tmp_path / f"pid_g{k}").read_text())
    assert os.getpid() not in pids.values()
    # one figure, or one worker: drawn here
    E.draw_figures(specs[:1], None, tmp_path / "one", workers=2)
    assert int((tmp_path / "pid_g0").read_text()) == os.getpid()
    E.draw_figures(specs, None, tmp_path / "w1", workers=1)
    assert int((tmp_path / "pid_g1").read_text()) == os.getpid()


def test_overview_figure_marks_where_the_error_left_the_funnel():
    """A ppc run: the exit time (the run's funnel_exit_time_s) is a red line on that joint's
    error plot and the title says the funnel was left; a joint that stayed inside has none."""
    res = _fake_result(n=2, rho=True)
    res.e = res.e.copy()
    res.e[4:, 0] = 0.5  # joint 1 leaves the 0.1 rad funnel at t = 0.4 s; joint 2 stays inside
    fig = F.overview_figure(res)
    ax1, ax2 = fig.axes[0], fig.axes[1]
    red = [ln for ln in ax1.lines if ln.get_color() == "tab:red"]
    assert len(red) == 1 and list(red[0].get_xdata()) == [0.4, 0.4]
    assert "left the funnel at 0.4 s" in [t.get_text() for t in ax1.get_legend().get_texts()]
    assert not [ln for ln in ax2.lines if ln.get_color() == "tab:red"]
    assert "completed; the error left the funnel; RMSE" in fig._suptitle.get_text()
    plt.close(fig)
    fig = F.overview_figure(_fake_result(n=2, rho=True))  # inside throughout
    assert "funnel" not in fig._suptitle.get_text()
    plt.close(fig)


def test_a_ppc_run_draws_its_adaptive_row_only_if_J_bar_or_kappa_moved():
    res = _fake_result(n=2, adaptive=True, rho=True)  # constant J_bar and kappa (ppc's default)
    fig = F.overview_figure(res)
    assert len(fig.axes) == 2 * 2
    plt.close(fig)
    res.internals["kappa"] = res.internals["kappa"].copy()
    res.internals["kappa"][5:, 1] = 2.5  # the gain factor moved on joint 2
    fig = F.overview_figure(res)
    assert len(fig.axes) == 3 * 2 + 2
    plt.close(fig)
    fig = F.overview_figure(_fake_result(n=2, adaptive=True))  # no funnel: always drawn
    assert len(fig.axes) == 3 * 2 + 2
    plt.close(fig)
