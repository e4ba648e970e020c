"""`tdsmc study report`: the data from the store (summaries, binned medians and quartiles
checked against the CSV export by hand), the page and its PNGs, written atomically."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from tdsmc.cli import app
from tdsmc.io import verify_run_dir
from tdsmc.report.study import load_study_data, robustness
from tdsmc.studies import run_study

runner = CliRunner()

STUDY = """\
[study]
controllers = ["proposed", "gntsmc"]
samples = 8
seed = 9

[overrides]
"time.duration_s" = 2.5
"metrics.rmse_window_s" = [1.0, 2.5]

[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "loguniform"
low = 0.1
high = 30.0

[[factor]]
path = "divergence.max_abs_qd_rad_s"   # 0.5 rad/s: a run that stops (diverged)
distribution = "choice"
values = [0.5, 1000.0]
"""


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    p = d / "s.toml"
    p.write_text(STUDY)
    run_study(p, d / "o", workers=2, progress=False)
    assert runner.invoke(app, ["study", "export", str(d / "o"), "--csv", str(d / "x.csv")]
                         ).exit_code == 0  # fmt: skip
    return d


def _csv(d):
    with open(d / "x.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_summary_and_binning_equal_a_hand_computation(study_dir):
    data = load_study_data(study_dir / "o")
    rows = _csv(study_dir)
    assert data.n_runs == len(rows) == 16 and data.controllers == ["proposed", "gntsmc"]
    by_id = {r["run_id"]: r for r in rows}
    for i, rid in enumerate(data.run_id):
        r = by_id[rid]
        vals = [float(r[f"rmse_{j}"]) if r[f"rmse_{j}"] else math.nan for j in (1, 2, 3)]
        want = max(vals) if not any(math.isnan(v) for v in vals) else math.nan
        got = data.summary["rmse"][i]
        assert (math.isnan(want) and math.isnan(got)) or got == want, rid
    assert data.is_log("disturbance.terms.0.amplitude")
    assert data.is_log("divergence.max_abs_qd_rad_s")  # a choice spanning 3 decades
    # a choice factor: one bin per value; the median over the completed runs, by hand
    b = robustness(data, "divergence.max_abs_qd_rad_s", "rmse")
    assert list(b.centres) == [0.5, 1000.0] and b.edges is None
    for c in data.controllers:
        for k, v in enumerate(b.centres):
            sel = [r for r in rows if r["controller"] == c
                   and float(r["divergence.max_abs_qd_rad_s"]) == v]  # fmt: skip
            done = [r for r in sel if r["status"] != "pending"]
            ok = [max(float(r[f"rmse_{j}"]) for j in (1, 2, 3)) for r in done
                  if r["status"] == "ok"]  # fmt: skip
            n_fail = sum(r["status"] != "ok" for r in done)
            assert b.failed[c][k] == pytest.approx(n_fail / len(done))
            if ok:
                assert b.median[c][k] == np.median(ok)
                assert b.q25[c][k] == np.quantile(ok, 0.25)
            else:
                assert math.isnan(b.median[c][k])
    assert any(b.failed[c][0] > 0 for c in data.controllers)  # 0.5 rad/s: runs stop
    # a continuous factor: equal-count bins covering every run once
    b = robustness(data, "disturbance.terms.0.amplitude", "rmse", max_bins=3)
    assert b.edges is not None and len(b.centres) == 3
    assert sum(np.nansum(b.count[c]) for c in data.controllers) == int(
        np.isfinite(data.summary["rmse"][data.ok]).sum()
    )


def test_cli_report_writes_one_complete_folder(study_dir):
    out = study_dir / "rep"
    r = runner.invoke(app, ["study", "report", str(study_dir / "o"), "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    manifest = verify_run_dir(out)  # complete, every file as listed
    names = {f["path"] for f in manifest["files"]}
    for f in ("report.html", "distributions.png", "robustness_00.png", "robustness_01.png",
              "rates.csv", "summary.csv", "worst_runs.csv", "study.toml",
              "base_scenario.toml"):  # fmt: skip
        assert f in names, f
    html = (out / "report.html").read_text()
    assert "tdsmc study rerun" in html and "--out rerun-c0" in html
    assert "Study seed 9" in html and "loguniform" in html  # the configuration
    assert "&#34;numpy&#34;" in html  # the versions (escaped JSON)
    assert "diverged" in html
    with open(out / "rates.csv", newline="") as fh:
        rates = list(csv.DictReader(fh))
    assert [r["controller"] for r in rates] == ["Proposed", "GNTSMC"]
    assert all(int(r["runs"]) == 8 for r in rates)
    # the default folder is DIR/report; a folder holding other files is refused (exit 2)
    r = runner.invoke(app, ["study", "report", str(study_dir / "o"), "-q"])
    assert r.exit_code == 0 and (study_dir / "o" / "report" / "report.html").is_file()
    r = runner.invoke(app, ["study", "report", str(study_dir), "--out", str(study_dir / "z")])
    assert r.exit_code == 2 and "expected a study folder" in r.output


def test_report_of_an_unfinished_study_says_so(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(STUDY.replace("samples = 8", "samples = 6"))  # 2 conditions in flight
    seen = []

    def stop_after_two(run_id, row):
        seen.append(run_id)
        if len(seen) == 2:
            raise KeyboardInterrupt

    from tdsmc.studies.runner import StudyInterrupted

    with pytest.raises(StudyInterrupted):
        run_study(p, tmp_path / "o", workers=1, progress=False, on_result=stop_after_two)
    r = runner.invoke(app, ["study", "report", str(tmp_path / "o"), "--out",
                            str(tmp_path / "rep"), "-q"])  # fmt: skip
    assert r.exit_code == 0, r.output
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "runs have no result yet" in html


def test_the_report_shows_the_arm_of_each_controllers_worst_run(study_dir):
    """Issue 20: a study report shows the arm moving: each controller's worst completed run,
    rerun from the store (its metrics equal to the stored row) and animated in the page."""
    from tdsmc.report.study import chosen_runs

    data = load_study_data(study_dir / "o")
    chosen = chosen_runs(data)
    rmse = data.summary["rmse"]
    for c in data.controllers:  # the largest worst-joint RMSE among the completed runs
        ok = (data.controller == c) & data.ok
        worst = str(data.run_id[np.flatnonzero(ok)[np.argmax(rmse[ok])]])
        assert worst in [rid for rid, _ in chosen]
    out = study_dir / "rep_arm"
    r = runner.invoke(app, ["study", "report", str(study_dir / "o"), "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    html = (out / "report.html").read_text()
    for rid, _ in chosen:
        assert (out / f"arm_{rid}.gif").stat().st_size > 0
        assert f"id='arm-{rid}'" in html
    assert html.count("its metrics equal the stored row exactly") == len(chosen) == 2
    assert "tdsmc-player" in html and "data:image/png;base64," in html
    out2 = study_dir / "rep_noarm"
    r = runner.invoke(app, ["study", "report", str(study_dir / "o"), "--out", str(out2), "-q",
                            "--no-animation"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert not list(out2.glob("arm_*.gif")) and "tdsmc-player" not in (out2 / "report.html").read_text()
