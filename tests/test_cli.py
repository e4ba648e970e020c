"""The `tdsmc` command line, as a user runs it."""

from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from tdsmc.cli import app

runner = CliRunner()


def test_help_explains_itself():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    for cmd in ("simulate", "reproduce", "bounds", "export", "check"):
        assert cmd in r.output
    r = runner.invoke(app, ["simulate", "--help"])
    assert r.exit_code == 0 and "--controller" in r.output and "--plant" in r.output


def test_simulate_writes_three_files(tmp_path):
    sc = tmp_path / "short.toml"
    from tdsmc import Scenario

    short = Scenario().with_overrides({"time.duration_s": 0.5, "metrics.rmse_window_s": [0.2, 0.5]})
    sc.write_text(short.to_toml())
    out = tmp_path / "run"
    r = runner.invoke(
        app, ["simulate", "--controller", "ctc", "--scenario", str(sc), "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    for f in ("result.npz", "metrics.json", "overview.png", "scenario.toml", "run.json"):
        assert (out / f).stat().st_size > 0, f
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok"
    assert len(m["rmse"]) == 3 and all(np.isfinite(m["rmse"]))
    assert {"max_abs_error", "wall_time_s"} <= set(m)
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 0 and "numba" in run["versions"]
    with np.load(out / "result.npz") as z:
        for k in ("t", "q", "qd", "q_ref", "qd_ref", "tau_cmd", "tau_applied"):
            assert k in z.files


def test_bad_input_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[time]\nduration_s = -1\n")
    r = runner.invoke(app, ["simulate", "--scenario", str(bad), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "time.duration_s: got -1" in r.output
    assert not (tmp_path / "o").exists(), "nothing runs, nothing is written"
    r = runner.invoke(app, ["simulate", "--controller", "pid", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "expected one of" in r.output
    r = runner.invoke(app, ["check", str(bad)])
    assert r.exit_code == 2


def test_bounds_and_export(tmp_path):
    r = runner.invoke(app, ["bounds"])
    assert r.exit_code == 0 and "T_max" in r.output
    r = runner.invoke(app, ["export", "urdf", "--out", str(tmp_path / "f.urdf")])
    assert r.exit_code == 0 and (tmp_path / "f.urdf").read_text().startswith("<")
