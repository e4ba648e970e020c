"""The report engine (tdsmc.report.engine): tables as data rendered through the templates with
escaping, figure specs written as files, a failing figure named in a clean error, the templates
found as package resources."""

from __future__ import annotations

import csv
import io
import struct

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from tdsmc.report import engine as E
from tdsmc.report.engine import FigureError, FigureSpec, Markup, Table


def _line_figure(data):
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot(data["x"], data["y"])
    ax.set_xlabel("time (s)")
    return fig


def _broken_figure(data):
    return data["missing key"]


#: a page as a user would write one: the shared layout and the macros
PAGE = """{% extends "base.html.j2" %}
{% from "macros.html.j2" import table as render_table, figure %}
{% block content %}{{ render_table(table) }}
{% for f in figures|default([]) %}{{ figure(f) }}{% endfor %}{% endblock %}
"""


def _page(**context) -> str:
    return E.environment().from_string(PAGE).render(**context)


def _png_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", png[16:24])


# ------------------------------------------------------------------------------ templates


def test_templates_are_package_resources():
    """The templates are found through importlib.resources (as in an installed wheel), and
    pyproject ships them as package data."""
    from importlib.resources import files

    folder = files("tdsmc.report") / "templates"
    names = {p.name for p in folder.iterdir()}
    assert {"base.html.j2", "macros.html.j2", "style.css"} <= names
    assert (folder / "base.html.j2").read_text(encoding="utf-8").startswith("{#")
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    data = pyproject["tool"]["setuptools"]["package-data"]["tdsmc"]
    assert "report/templates/*.j2" in data and "report/templates/*.css" in data
    assert any(d.startswith("jinja2") for d in pyproject["project"]["dependencies"])


def test_table_macro_escapes_text_and_keeps_markup():
    """Plain cells and names are escaped (a scenario name is user input); Markup cells stay."""
    t = Table(
        columns=("name <i>", Markup("τ<sub>max</sub> (N·m)")),
        rows=(("<script>alert(1)</script>", Markup("3.8×10<sup>−5</sup>")), ("a & b", None)),
        caption="rows & columns",
        notes=(Markup("<b>note</b>"),),
    )
    page = _page(title="<t>", table=t)
    assert "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "name &lt;i&gt;" in page and "τ<sub>max</sub> (N·m)" in page
    assert "3.8×10<sup>−5</sup>" in page and "a &amp; b" in page
    assert "rows &amp; columns" in page and '<div class="def"><b>note</b></div>' in page
    assert "<title>&lt;t&gt;</title>" in page
    assert page.count("<tr>") == 3  # the header and two rows
    assert "n/a" in page  # None shown as missing


def test_undefined_names_in_a_template_are_errors():
    import jinja2

    with pytest.raises(jinja2.UndefinedError):
        _page(title="x")  # no `table`
    assert "<title>x</title>" in E.render("base.html.j2", title="x")


def test_table_formats_csv_and_markdown():
    t = Table(
        ("controller", "rmse (rad)", "converged"),
        (("proposed", 3.82e-8, True), ("ntsmc", float("nan"), False)),
        formats=(None, ".2e", lambda v: "yes" if v else "no"),
        name="t",
    )
    assert t.display_rows() == [["proposed", "3.82e-08", "yes"], ["ntsmc", "n/a", "no"]]
    rows = list(csv.reader(io.StringIO(t.to_csv())))
    assert rows == [
        ["controller", "rmse (rad)", "converged"],
        ["proposed", "3.82e-08", "True"],
        ["ntsmc", "", "False"],
    ]  # raw values; NaN empty
    md = t.to_markdown().splitlines()
    assert md[0] == "| controller | rmse (rad) | converged |"
    assert md[1] == "|:---|---:|---:|"
    assert md[3] == "| ntsmc | n/a | no |"
    assert E.html_text(Markup("3.8×10<sup>−5</sup>")) == "3.8×10^−5"


def test_table_rejects_ragged_rows():
    with pytest.raises(ValueError, match=r"rows \[1\] do not have 2 values"):
        Table(("a", "b"), ((1, 2), (3,)), name="ragged")


def test_write_tables_and_page(tmp_path):
    t = Table(("a",), ((1,),), name="one")
    (p,) = E.write_tables([t], tmp_path / "tables")
    assert p.read_text() == "a\n1\n"
    page = E.write_page(tmp_path, "base.html.j2", {"title": "T & U"}, name="p.html")
    assert page == tmp_path / "p.html" and "<title>T &amp; U</title>" in page.read_text()
    assert not list(tmp_path.glob(".*.tmp"))


# ------------------------------------------------------------------------------ figures


@pytest.mark.parametrize("workers", [1, 2])
def test_figure_spec_writes_png_and_pdf(tmp_path, workers):
    data = {"x": [0, 1, 2], "y": [0, 1, 4]}
    specs = [
        FigureSpec("b_line", lambda d: _line_figure(d), caption="B", cost=1.0),  # not picklable
        FigureSpec("a_line", _line_figure, caption=Markup("A<sub>1</sub>"), cost=2.0),
    ]
    seen = []
    outs = E.draw_figures(
        specs,
        data,
        tmp_path,
        formats=("png", "pdf"),
        progress=lambda f: seen.append(f.name),
        workers=workers,
    )
    assert [o.name for o in outs] == ["b_line", "a_line"]  # the specs' order
    assert sorted(seen) == ["a_line", "b_line"]
    for o in outs:
        png = (tmp_path / f"{o.name}.png").read_bytes()
        assert png == o.png and _png_size(png) == (3 * E.PNG_DPI, 2 * E.PNG_DPI)
        assert (tmp_path / f"{o.name}.pdf").read_bytes()[:5] == b"%PDF-"
        assert o.data_uri.startswith("data:image/png;base64,iVBOR")
    html = _page(title="f", table=Table(("a",), ()), figures=outs)
    assert "<figcaption>A<sub>1</sub></figcaption>" in html and 'alt="a_line"' in html
    assert plt.get_fignums() == []  # every figure closed


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failing_figure_is_named(tmp_path, workers):
    specs = [FigureSpec("fine", _line_figure), FigureSpec("figure_x_broken", _broken_figure)]
    with pytest.raises(
        FigureError, match=r"figure 'figure_x_broken' failed: KeyError: 'missing key'"
    ) as ei:
        E.draw_figures(specs, {"x": [0, 1], "y": [1, 2]}, tmp_path, workers=workers)
    assert ei.value.figure == "figure_x_broken"


def test_a_draw_that_returns_no_figure_is_named(tmp_path):
    with pytest.raises(FigureError, match=r"figure 'nothing' failed: draw returned NoneType"):
        E.draw_figures([FigureSpec("nothing", lambda d: None)], None, tmp_path)


def test_figure_names_are_checked():
    with pytest.raises(ValueError, match="plain file stem"):
        FigureSpec("../up", _line_figure)
    with pytest.raises(ValueError, match="repeated: same"):
        E.draw_figures([FigureSpec("same", _line_figure)] * 2, {}, "unused")
