"""Studies (tdsmc.studies, `tdsmc study`): study files, plans, the SQLite store, resume after
kill -9, refusal of a changed study, export and rerun."""

from __future__ import annotations

import csv
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc.cli import app
from tdsmc.studies import StudyError, load_study, make_plan, parse_study, run_study
from tdsmc.studies.plan import condition_scenario
from tdsmc.studies.runner import _execute
from tdsmc.studies.store import Store, metric_columns

runner = CliRunner()
SRC = str(Path(tdsmc.__file__).resolve().parents[1])

SMALL = """\
[study]
scenario = "paper"
controllers = ["proposed", "ntsmc"]
samples = {samples}
seed = {seed}

[overrides]
"time.duration_s" = 2.5
"metrics.rmse_window_s" = [2.0, 2.5]
{extra}
[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "uniform"
low = 0.0
high = 5.0

[[factor]]
path = "uncertainty.inertia_scale"
distribution = "choice"
values = [0.7, 0.85, 1.0]
"""


def small(tmp_path, samples=3, seed=1, extra="", name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(SMALL.format(samples=samples, seed=seed, extra=extra))
    return p


def no_wall(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "wall_time_s"}


def stored_rows(d) -> dict[str, dict]:
    with Store(d, create=False) as st:
        cols, rows = st.rows()
    return {r[0]: no_wall(dict(zip(cols, r, strict=True))) for r in rows}


def fresh_row(study, plan, run) -> dict:
    """The stored values of a fresh, independent run of the planned run."""
    sc = condition_scenario(study.base, plan.conditions[run.condition])
    return no_wall(_execute(run.run_id, sc, run.controller, sc.n_dof)["row"])


# ------------------------------------------------------------------------------ study files


def test_study_file_errors_all_at_once(tmp_path):
    text = """
[study]
scenario = "paper"
controllers = ["proposd", "ntsmc", "ntsmc"]
samples = 4
[[factor]]
path = "time.sample_time_s"
distribution = "loguniform"
low = -1.0
high = 5e-3
[[factor]]
path = "limits.tau_mx"
distribution = "normal"
mean = 1.0
std = 0.5
[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "uniform"
low = 1.0
high = 2.0
values = [1, 2]
"""
    with pytest.raises(StudyError) as ei:
        parse_study(text, source="bad.toml")
    msg = str(ei.value)
    lines = msg.splitlines()
    assert all(ln.startswith("bad.toml: ") for ln in lines)
    assert "study.controllers[0]: got 'proposd'" in msg and "did you mean 'proposed'" in msg
    assert "study.controllers: " in msg and "ntsmc repeated" in msg
    assert "factor[0].low: got -1.0; expected > 0 for loguniform" in msg
    assert "factor[1] (limits.tau_mx = 1.0):" in msg and "tau_mx" in msg
    assert "factor[2].values: got [1, 2]; expected no values for uniform" in msg
    assert len(lines) >= 5


def test_unknown_keys_list_the_allowed_ones():
    text = '[study]\ncontrollers = ["proposed"]\nsampels = 3\n[[factor]]\npath = "seed"\nlow = 1\n'
    with pytest.raises(StudyError) as ei:
        parse_study(text)
    msg = str(ei.value)
    assert "study.sampels: unknown key 'sampels' (allowed: scenario, controllers, samples" in msg


def test_factor_value_checked_against_the_scenario():
    text = """
[study]
controllers = ["proposed"]
[[factor]]
path = "time.substeps"
distribution = "uniform"
low = 1.0
high = 4.0
[[factor]]
path = "seed"
distribution = "choice"
values = [1, 2]
"""
    with pytest.raises(StudyError) as ei:
        parse_study(text)
    msg = str(ei.value)
    assert "factor[0] (time.substeps = 1.0): time.substeps: got 1.0" in msg
    assert "factor[1].path: got 'seed'" in msg


def test_cli_bad_study_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[study]\ncontrollers = ["pid"]\nsamples = -1\n')
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert "study.samples: got -1" in r.output
    assert not (tmp_path / "o" / "study.db").exists()


def test_condition_failing_preflight_refuses_the_study(tmp_path):
    # a random sample time almost never divides the duration: the study does not start
    p = tmp_path / "k.toml"
    p.write_text(
        '[study]\ncontrollers = ["proposed"]\nsamples = 3\n[overrides]\n"time.duration_s" = 2.5\n'
        '"metrics.rmse_window_s" = [2.0, 2.5]\n[[factor]]\npath = "time.sample_time_s"\n'
        'distribution = "uniform"\nlow = 5e-4\nhigh = 1e-3\n'
    )
    with pytest.raises(StudyError) as ei:
        make_plan(load_study(p))
    msg = str(ei.value)
    assert "condition 0 (time.sample_time_s = " in msg
    assert "3 of 3 sampled conditions fail the pre-flight check" in msg
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "condition 1 (time.sample_time_s" in r.output
    assert not (tmp_path / "o" / "study.db").exists()


# ------------------------------------------------------------------------------------- plans


def test_plan_deterministic_and_paired(tmp_path):
    a = make_plan(load_study(small(tmp_path, samples=6, seed=7)))
    b = make_plan(parse_study(small(tmp_path, samples=6, seed=7, name="t.toml").read_text()))
    assert a.runs == b.runs and a.conditions == b.conditions
    assert [r.run_id for r in a.runs[:2]] == ["c00000-proposed", "c00000-ntsmc"]
    assert len({r.run_id for r in a.runs}) == 12
    for c in a.conditions:
        mine = [r for r in a.runs if r.condition == c.index]
        assert {r.controller for r in mine} == {"proposed", "ntsmc"}
        assert all(r.seed == c.seed and r.values == c.values for r in mine)
        assert a.scenarios[c.index].seed == c.seed  # the scenario carries the run's seed
        sc = a.scenarios[c.index]
        assert sc.disturbance.terms[0].amplitude == c.values["disturbance.terms.0.amplitude"]
    seeds = {c.seed for c in a.conditions}
    assert len(seeds) == 6 and all(0 <= s < 2**63 for s in seeds)
    amps = [c.values["disturbance.terms.0.amplitude"] for c in a.conditions]
    assert len(set(amps)) == 6 and all(0.0 <= x <= 5.0 for x in amps)
    # another study seed gives other conditions; a longer study extends the same prefix
    other = make_plan(load_study(small(tmp_path, samples=6, seed=8, name="u.toml")))
    assert other.conditions[0].values != a.conditions[0].values
    longer = make_plan(load_study(small(tmp_path, samples=9, seed=7, name="v.toml")))
    assert longer.conditions[:6] == a.conditions


def test_grid_mode(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(
        '[study]\ncontrollers = ["proposed", "ctc"]\nmode = "grid"\nsamples = 2\n'
        '[[factor]]\npath = "uncertainty.inertia_scale"\nvalues = [0.8, 1.0]\n'
        '[[factor]]\npath = "time.substeps"\nvalues = [1, 2, 4]\n'
    )
    plan = make_plan(load_study(p))
    assert len(plan.conditions) == 2 * 3 * 2 and len(plan.runs) == 24
    pts = [
        (c.values["uncertainty.inertia_scale"], c.values["time.substeps"]) for c in plan.conditions
    ]
    assert pts[:3] == [(0.8, 1), (0.8, 1), (0.8, 2)]
    assert len({c.seed for c in plan.conditions}) == 12  # repetitions differ by their seed


# ------------------------------------------------------------------- store, resume, workers


def test_run_store_and_independent_of_workers(tmp_path):
    p = small(tmp_path)
    s1 = run_study(p, tmp_path / "w1", workers=1, progress=False)
    s2 = run_study(p, tmp_path / "w2", workers=2, progress=False)
    assert s2.n_ok == 6
    assert (s1.n_planned, s1.n_ok, s1.n_failed) == (6, 6, 0)
    r1, r2 = stored_rows(tmp_path / "w1"), stored_rows(tmp_path / "w2")
    assert r1 == r2 and len(r1) == 6
    study = load_study(p)
    plan = make_plan(study)
    one = plan.runs[3]
    fresh = fresh_row(study, plan, one)
    assert all(r1[one.run_id][k] == v for k, v in fresh.items())
    con = sqlite3.connect(tmp_path / "w1" / "study.db")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    info = con.execute("SELECT study_toml, study_hash, tdsmc_version FROM study").fetchone()
    assert info[0] == p.read_text() and info[1] == study.hash and info[2] == tdsmc.__version__
    # resuming a complete study plans nothing and runs nothing
    s3 = run_study(p, tmp_path / "w1", progress=False)
    assert (s3.n_already_done, s3.n_run) == (6, 0)
    assert stored_rows(tmp_path / "w1") == r1


def test_changed_study_refused_unless_restart(tmp_path):
    p = small(tmp_path, samples=2)
    out = tmp_path / "o"
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    before = stored_rows(out)
    small(tmp_path, samples=2, seed=99)  # same file name, another seed
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"])
    assert r.exit_code == 2, r.output
    assert "holds a different study" in r.output and "--restart" in r.output
    assert stored_rows(out) == before
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q", "--restart"])
    assert r.exit_code == 0, r.output
    after = stored_rows(out)
    assert set(after) == set(before)
    assert all(after[k]["seed"] != before[k]["seed"] for k in after)


def _count(db: Path) -> int:
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return -1


def test_kill_9_then_resume(tmp_path):
    # runs made slower by many RK4 substeps, so that a kill lands in the middle of the study
    p = small(tmp_path, samples=10, extra='"time.substeps" = 40\n')
    study = load_study(p)
    plan = make_plan(study)
    total = len(plan.runs)
    out = tmp_path / "o"
    db = out / "study.db"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    cmd = [sys.executable, "-m", "tdsmc", "study", "run", str(p), "--out", str(out),
           "--workers", "1", "-q"]  # fmt: skip
    killed_at = []
    for target in (0, 3, 9):  # planned but nothing run yet; a few rows; about half
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and _count(db) < target:
            time.sleep(0.002)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        n = _count(db)
        killed_at.append((proc.returncode, n))
    # every kill landed before the study completed (the first one before any result)
    assert all(rc == -signal.SIGKILL and n < total for rc, n in killed_at), killed_at
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    ids = [r[0] for r in con.execute("SELECT run_id FROM results")]
    assert sorted(ids) == sorted(r.run_id for r in plan.runs) and len(ids) == total
    rows = stored_rows(out)
    for run in plan.runs:
        row = rows[run.run_id]
        assert row["seed"] == run.seed and row["status"] == "ok"
        for k, v in fresh_row(study, plan, run).items():
            assert row[k] == v, (run.run_id, k)


# ------------------------------------------------------------------------- export and rerun


def test_export_csv_columns(tmp_path):
    p = small(tmp_path, samples=2)
    out = tmp_path / "o"
    assert runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"]).exit_code == 0
    r = runner.invoke(app, ["study", "export", str(out), "--csv", str(tmp_path / "x.csv")])
    assert r.exit_code == 0, r.output
    with open(tmp_path / "x.csv") as f:
        rows = list(csv.DictReader(f))
    cols = list(rows[0])
    assert cols[:4] == ["run_id", "condition", "controller", "seed"]
    assert "status" in cols
    assert {"disturbance.terms.0.amplitude", "uncertainty.inertia_scale"} <= set(cols)
    for m in metric_columns(3):
        assert m in cols
    assert {"rmse_1", "rmse_2", "rmse_3", "peak_torque_3", "wall_time_s"} <= set(cols)
    assert len(rows) == 4
    stored = stored_rows(out)
    for row in rows:
        s = stored[row["run_id"]]
        assert float(row["rmse_2"]) == s["rmse_2"] and int(row["seed"]) == s["seed"]
    # no file option, or a folder without a study: exit 2
    assert runner.invoke(app, ["study", "export", str(out)]).exit_code == 2
    r = runner.invoke(app, ["study", "export", str(tmp_path), "--csv", str(tmp_path / "y.csv")])
    assert r.exit_code == 2 and "expected a study folder" in r.output


def test_rerun_bit_for_bit(tmp_path):
    p = small(tmp_path, samples=2)
    out = tmp_path / "o"
    assert runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"]).exit_code == 0
    rid = "c00001-ntsmc"
    r = runner.invoke(app, ["study", "rerun", str(out), rid, "--out", str(tmp_path / "d2"), "-q"])
    assert r.exit_code == 0, r.output
    assert "metrics equal the stored row exactly" in r.output
    metrics = tdsmc.io.loads_strict((tmp_path / "d2" / "metrics.json").read_text())
    stored = stored_rows(out)[rid]
    for name in ("rmse", "max_abs_error", "convergence_time_s", "chattering", "energy",
                 "saturation_share"):  # fmt: skip
        assert metrics[name] == [stored[f"{name}_{j}"] for j in (1, 2, 3)], name
    res = tdsmc.Result.load(tmp_path / "d2" / "result.npz")
    study = load_study(p)
    plan = make_plan(study)
    run = next(r for r in plan.runs if r.run_id == rid)
    fresh = tdsmc.simulate(plan.scenarios[run.condition], run.controller)
    for k in ("t", "q", "qd", "tau_cmd", "tau_applied"):
        assert np.array_equal(getattr(res, k), getattr(fresh, k)), k
    assert res.scenario == plan.scenarios[run.condition]
    assert not math.isnan(stored["rmse_1"])
    r = runner.invoke(
        app, ["study", "rerun", str(out), "c00001-ntsm", "--out", str(tmp_path / "d3")]
    )
    assert r.exit_code == 2 and "did you mean 'c00001-ntsmc'" in r.output


def test_overrides_set_fields_not_sections(tmp_path):
    # unquoted dotted keys are nested tables in TOML: each still sets one field of the base
    base = tmp_path / "base.toml"
    base.write_text(tdsmc.load_scenario("paper").with_overrides({"time.substeps": 3}).to_toml())
    p = tmp_path / "o.toml"
    p.write_text(
        '[study]\nscenario = "base.toml"\ncontrollers = ["ctc"]\n[overrides]\n'
        "time.duration_s = 2.5\nmetrics.rmse_window_s = [2.0, 2.5]\n"
    )
    study = load_study(p)
    assert study.base.time.duration_s == 2.5 and study.base.time.substeps == 3


def test_shipped_study_is_valid():
    study = load_study(Path(SRC).parent / "studies" / "montecarlo_paper.toml")
    plan = make_plan(study)
    assert len(plan.runs) == 1000 and study.controllers == ["proposed", "ntsmc", "nftsmc", "gntsmc"]


def test_failed_runs_exit_1_and_vector_factor(tmp_path):
    p = tmp_path / "f.toml"
    p.write_text(
        '[study]\ncontrollers = ["proposed"]\nmode = "grid"\n[overrides]\n'
        '"time.duration_s" = 2.5\n"metrics.rmse_window_s" = [2.0, 2.5]\n'
        '[[factor]]\npath = "divergence.max_abs_qd_rad_s"\nvalues = [1000.0, 1.0]\n'
        '[[factor]]\npath = "limits.tau_max"\nvalues = [[35.0, 55.0, 30.0]]\n'
    )
    out = tmp_path / "o"
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(out), "-q"])
    assert r.exit_code == 1, r.output
    rows = stored_rows(out)
    assert rows["c00000-proposed"]["status"] == "ok"
    bad = rows["c00001-proposed"]
    assert bad["status"] == "diverged" and bad["t_stop"] > 0 and bad["rmse_1"] is None
    assert rows["c00000-proposed"]["limits.tau_max"] == "[35.0, 55.0, 30.0]"
    r = runner.invoke(app, ["study", "rerun", str(out), "c00001-proposed", "--out",
                            str(tmp_path / "d"), "-q"])  # fmt: skip
    assert r.exit_code == 1 and "metrics equal the stored row exactly" in r.output
