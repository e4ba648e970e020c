"""The reproduction report (tdsmc.report.reproduce and `tdsmc reproduce`): every promised file,
summary.json's keys and shapes, the HTML's sections and embedded figures, and the helpers."""

from __future__ import annotations

import csv
import json
import math
import re
from html import escape as html_escape

import numpy as np
import pytest

from tdsmc import report as R
from tdsmc.controllers import PAPER_CONTROLLERS
from tdsmc.scenario import Scenario

FIGURES = (
    "figure01_remark1",
    "figure05_gamma",
    "figure06_end_effector",
    "figure07_joints",
    "figure08_errors",
    "figure09_rmse",
    "figure10_torques",
)
TABLES = (
    "remark1_settling_times",
    "table1_parameters",
    "settling_bounds",
    "convergence_time",
    "table2_rmse",
    "control_metrics",
    "saturation_intervals",
)
HEADINGS = (
    "Remark 1",
    "Figure 1",
    "Table 1",
    "T_max",
    "Figure 5",
    "Figure 6",
    "the arm in motion",
    "Figure 7",
    "Figure 8",
    "Table 2",
    "Figure 9",
    "Figure 10",
    "What agrees, what does not, and why",
    "Provenance",
)
SETTLING_KEYS = ("MT1", "MT2", "MT3", "T_s", "T_r", "T_c", "T_max")


def short_scenario(duration=2.0):
    """The paper's scenario, shortened; RMSE over its second half."""
    return Scenario().with_overrides(
        {"time.duration_s": duration, "metrics.rmse_window_s": [duration / 2, duration]}
    )


@pytest.fixture(scope="module")
def closed_form_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    summary = R.reproduce(short_scenario(), out, plants=("closed-form",), progress=False)
    return out, summary


# ------------------------------------------------------------------------------ files


def test_every_promised_file_exists_and_is_not_empty(closed_form_run):
    out, _ = closed_form_run
    for name in ("report.html", "summary.json", "run.json", "scenario.toml"):
        assert (out / name).stat().st_size > 0, name
    for name in FIGURES:
        for ext in ("png", "pdf"):
            p = out / "figures" / f"{name}.{ext}"
            assert p.stat().st_size > 1000, p
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / "figures" / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
    for name in TABLES:
        assert (out / "tables" / f"{name}.csv").stat().st_size > 0, name
    # the MuJoCo-only outputs are absent when the MuJoCo plant was not run
    assert not (out / "figures" / "figureA1_plants.png").exists()
    assert not (out / "tables" / "table2_rmse_mujoco.csv").exists()
    # atomic writes leave no temporary files behind
    assert not list(out.rglob("*.tmp"))


def test_scenario_toml_round_trips(closed_form_run):
    out, _ = closed_form_run
    assert Scenario.from_toml((out / "scenario.toml").read_text()) == short_scenario()


def test_tables_have_the_papers_rows(closed_form_run):
    out, summary = closed_form_run
    with open(out / "tables" / "table2_rmse.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "controller" and len(rows[0]) == 10
    assert [r[0] for r in rows[1:]] == ["NTSMC", "NFTSMC", "GNTSMC", "Proposed"]
    for r, c in zip(rows[1:], PAPER_CONTROLLERS, strict=True):
        assert [float(x) for x in r[1:4]] == pytest.approx(summary["rmse"][c], rel=1e-12)
        assert [float(x) for x in r[4:7]] == pytest.approx(R.PAPER_RMSE[c])
    with open(out / "tables" / "table1_parameters.csv") as f:
        t1 = list(csv.DictReader(f))
    # every numeric parameter of Table 1 is read from the parameter objects and equals the paper's
    paper_rows = [r for r in t1 if r["same"] != "not in paper"]
    assert len(paper_rows) == 5 + 6 + 7 + 3 + 7 + 8 + 8
    assert all(r["same"] == "yes" for r in paper_rows), [
        r for r in paper_rows if r["same"] != "yes"
    ]


# ------------------------------------------------------------------------------ summary.json


def test_summary_has_every_key_with_the_right_shapes(closed_form_run):
    out, summary = closed_form_run
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["rmse"] == summary["rmse"]
    for key in ("rmse", "paper_rmse", "convergence_time_s", "chattering", "rmse_ratio"):
        assert set(on_disk[key]) == set(PAPER_CONTROLLERS), key
        for c in PAPER_CONTROLLERS:
            assert len(on_disk[key][c]) == 3, (key, c)
    for c in PAPER_CONTROLLERS:
        assert all(isinstance(v, float) and v > 0 for v in on_disk["rmse"][c])
        assert on_disk["status"][c] == {"closed-form": "ok"}
    assert on_disk["paper_rmse"]["proposed"] == [3.822e-8, 1.065e-7, 9.174e-8]
    assert "rmse_mujoco" not in on_disk
    sb = on_disk["settling_bounds_s"]
    assert set(SETTLING_KEYS) <= set(sb)
    assert sb["MT1"] == pytest.approx(2.67, abs=0.005)
    assert sb["MT2"] == pytest.approx(1.73, abs=0.005)
    # MT3's bound is 1.2048 s: the paper prints 1.21 (test_fixedtime shows why); the bound is
    # closed-form, so the only tolerance is the 4 digits quoted here, and 1.21 must NOT pass
    assert sb["MT3"] == pytest.approx(1.2048, abs=5e-5)
    assert abs(sb["MT3"] - 1.21) > 0.005
    assert sb["T_max"] == pytest.approx(sb["T_s"] + sb["T_r"] + sb["T_c"])
    assert sb["T_max"] == pytest.approx(5.21, abs=0.01)
    assert on_disk["settling_bounds_literal_s"]["T_r"] > sb["T_r"]  # lambda_max(M) > 0.4
    assert on_disk["wall_time_s"] > 0
    t = on_disk["timing_s"]
    for k in ("simulation_s", "analysis_s", "figures_s", "writing_s", "total_s"):
        assert t[k] >= 0
    verdicts = {"agrees", "partly", "differs", "not tested"}
    assert on_disk["agreement"] and all(
        set(a) == {"id", "topic", "claim", "evidence", "verdict", "text"}
        and a["verdict"] in verdicts
        for a in on_disk["agreement"]
    )
    by_id = on_disk["verdicts"]
    assert list(by_id) == [a["id"] for a in on_disk["agreement"]]
    assert {"scenario", "rmse_ordering", "saturation", "gamma", "energy", "chattering"} <= set(by_id)
    # this short run is not the paper's experiment, and says so
    assert by_id["scenario"]["verdict"] == "differs"
    assert "time.duration_s = 2 (paper 20)" in by_id["scenario"]["text"]


def test_summary_json_is_strict_json(closed_form_run):
    out, _ = closed_form_run
    text = (out / "summary.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_run_json_provenance(closed_form_run):
    out, _ = closed_form_run
    run = json.loads((out / "run.json").read_text())
    for key in ("command_line", "scenario", "seed", "controller_params", "versions", "wall_time_s"):
        assert key in run, key
    assert set(run["controller_params"]) == set(PAPER_CONTROLLERS)
    assert run["controller_params"]["proposed"]["J_bar"] == [0.4, 0.4, 0.2]
    assert {"numpy", "matplotlib", "numba"} <= set(run["versions"])
    t = run["timing_s"]
    assert t["simulation_s"] + t["figures_s"] <= t["total_s"] + 1e-9


# ------------------------------------------------------------------------------ report.html


def _html_without_images(html):
    return re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "data:image/png;base64,...", html)


def test_html_has_every_section_and_embedded_figure(closed_form_run):
    out, _ = closed_form_run
    html = (out / "report.html").read_text()
    assert html.lstrip().startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
    headings = re.findall(r"<h2[^>]*>(.*?)</h2>", html)
    for h in HEADINGS:
        assert any(h in x for x in headings), h
    # in the paper's order
    pos = [next(i for i, x in enumerate(headings) if h in x) for h in HEADINGS]
    assert pos == sorted(pos)
    # every figure embedded once (the arm's player embeds its frames apart, in a script)
    assert html.count('<img src="data:image/png;base64,') == len(FIGURES)
    assert "class='tdsmc-player'" in html and "figures/arm.gif" in html
    assert '<img src="figures/' not in html  # self-contained
    # definitions printed beside the measures that use them
    from tdsmc.metrics import DEFINITIONS

    for key in ("convergence_time", "chattering", "rmse", "energy", "saturation_share"):
        assert DEFINITIONS[key][:40] in html, key


def test_html_has_no_nan_looking_garbage(closed_form_run):
    out, _ = closed_form_run
    from tdsmc.metrics import DEFINITIONS

    text = _html_without_images((out / "report.html").read_text())
    for d in DEFINITIONS.values():  # "NaN if it never does" is part of a definition
        text = text.replace(html_escape(d, quote=False), "")
    for bad in (r"\bnan\b", r"\binf\b", r"\bNone\b", r"\{[a-z_]+\}"):
        assert not re.search(bad, text, flags=re.IGNORECASE), bad


def test_report_describes_the_scenario_it_ran(closed_form_run):
    """The header is generated from the scenario (2 s here), not the paper's description."""
    from tdsmc.verdicts import describe_scenario

    out, summary = closed_form_run
    html = (out / "report.html").read_text()
    desc = describe_scenario(short_scenario())
    assert summary["scenario_description"] == desc
    assert "for 2 s at a 1 ms sampling time" in desc
    assert html_escape(desc, quote=False) in html
    # the paper's description, inherited, is not shown as this run's (only in the scenario.toml
    # listed under Provenance)
    assert "for 20 s at 1 ms" not in html.split('id="provenance"')[0]
    assert "time.duration_s = 2 (paper 20)" in html


def test_generated_agreement_text_uses_this_runs_numbers(closed_form_run):
    out, summary = closed_form_run
    text = " ".join(a["text"] for a in summary["agreement"])
    # the proposed controller's RMSE of this run appears in the text
    for v in summary["rmse"]["proposed"]:
        assert f"{v:.3e}" in text
    html = (out / "report.html").read_text()
    for a in summary["agreement"]:
        assert a["topic"] in html


# ------------------------------------------------------------------------------ helpers


def test_decimate_minmax_keeps_extremes_and_bounds_size():
    t = np.arange(100_001) * 1e-3
    rng = np.random.default_rng(0)
    y = np.sin(t) + 0.1 * rng.standard_normal(t.size)
    tt, yy = R.decimate_minmax(t, y, 2000)
    assert len(tt) <= 2002
    assert yy.max() == y.max() and yy.min() == y.min()
    assert np.all(np.diff(tt) > 0)
    assert tt[0] == t[0] and tt[-1] == t[-1]
    short = np.arange(10.0)
    assert R.decimate_minmax(short, short, 2000)[1] is short


def test_intervals():
    t = np.arange(10) * 0.1
    m = np.array([0, 1, 1, 0, 0, 1, 0, 0, 0, 1], dtype=bool)
    assert R.intervals(t, m) == [(0.1, 0.2), (0.5, 0.5), (0.9, 0.9)]
    assert R.intervals(t, m, merge_gap=0.35) == [(0.1, 0.5), (0.9, 0.9)]
    assert R.intervals(t, np.zeros(10, bool)) == []


def test_json_clean_and_formatting():
    assert R._json_clean({"a": [1.0, math.nan], "b": np.float64(math.inf)}) == {
        "a": [1.0, None],
        "b": None,
    }
    assert R._sci_html(3.817e-5) == "3.817×10<sup>−5</sup>"
    assert R._sci_html(math.nan) == "n/a"
    assert R._printed_match(2.6667, 2.67) == (True, True)
    assert R._printed_match(1.2048, 1.21) == (True, False)
    assert R._printed_match(1.19, 1.21) == (False, False)


def test_reproduce_rejects_unknown_plant(tmp_path):
    with pytest.raises(ValueError, match="plants"):
        R.reproduce(short_scenario(), tmp_path, plants=("simscape",), progress=False)


def test_overview_figure_still_works(tmp_path):
    from tdsmc.sim import simulate

    res = simulate(short_scenario(0.2), "proposed")
    p = R.save_figure(R.overview_figure(res), tmp_path / "overview.png")
    assert p.stat().st_size > 1000


# ------------------------------------------------------------------------------ both plants, CLI


@pytest.mark.slow
def test_cli_reproduce_both_plants(tmp_path):
    from typer.testing import CliRunner

    from tdsmc.cli import app

    sc_file = tmp_path / "short.toml"
    sc_file.write_text(short_scenario().to_toml())
    out = tmp_path / "out"
    r = CliRunner().invoke(
        app,
        [
            "reproduce",
            "--out",
            str(out),
            "--plant",
            "both",
            "--scenario",
            str(sc_file),
            "--no-progress",
        ],  # fmt: skip
    )
    assert r.exit_code == 0, r.output
    assert "report.html" in r.output and "proposed" in r.output
    summary = json.loads((out / "summary.json").read_text())
    for c in PAPER_CONTROLLERS:
        assert len(summary["rmse_mujoco"][c]) == 3
        assert summary["status"][c] == {"closed-form": "ok", "mujoco": "ok"}
        cmp = summary["plant_comparison"][c]
        assert len(cmp["rmse_ratio_mujoco_over_closed_form"]) == 3
        # the two plants agree: measured max |q_cf - q_mj| 1.9e-4 rad on the 20 s paper run
        # (its start, the largest errors, is in this 2 s run too); 1e-3 leaves a factor 5
        assert max(cmp["max_abs_dq_rad"]) < 1e-3
        ratio = cmp["rmse_ratio_mujoco_over_closed_form"]
        assert all(0.9 < x < 1.1 for x in ratio), ratio  # measured within 3.3 % (20 s run)
    for f in ("figures/figureA1_plants.png", "figures/figureA1_plants.pdf",
              "tables/table2_rmse_mujoco.csv", "tables/plant_comparison.csv"):  # fmt: skip
        assert (out / f).stat().st_size > 0, f
    html = (out / "report.html").read_text()
    assert "MuJoCo plant" in html
    assert html.count('<img src="data:image/png;base64,') == len(FIGURES) + 1
    assert any("MuJoCo" in a["topic"] for a in summary["agreement"])


def test_header_of_a_2ms_0p7_run_describes_that_run():
    """Issue: a report at 2 ms with inertia_scale 0.7 described itself as '1 ms, 0.85-scaled'
    (the paper's description, inherited by a partial scenario file)."""
    from tdsmc import verdicts as V

    sc = Scenario().with_overrides({"time.sample_time_s": 0.002, "uncertainty.inertia_scale": 0.7})
    item = V.scenario_verdict(V.scenario_differences(sc.to_dict(), Scenario().to_dict()))
    # the paper's description is never shown for it: either nothing, or the scenario's own
    # (with_overrides now writes one that lists the changes)
    shown = R._own_description(sc, item)
    assert Scenario().description not in shown
    assert "0.85-scaled" not in shown and "at 1 ms" not in shown
    inherited = sc.replace("description", Scenario().description)
    assert R._own_description(inherited, item) == ""
    note = R._paper_setup_note(item)
    assert "time.sample_time_s = 0.002 (paper 0.001)" in note
    assert "uncertainty.inertia_scale = 0.7 (paper 0.85)" in note
    desc = R._describe(sc)
    assert "2 ms" in desc and "1 ms" not in desc and "0.85-scaled" not in desc
    paper = Scenario()
    ok = V.scenario_verdict([])
    assert R._own_description(paper, ok).startswith(" (its description: ‘Section 4")
    assert R._paper_setup_note(ok) == "This is the paper's set-up (section 4)."
    own = sc.replace("description", "my 2 ms variant")
    assert "my 2 ms variant" in R._own_description(own, item)
