"""Clean failures of `tdsmc study run`: Ctrl-C (SIGINT) keeps every stored row and exits 130;
a Dask scheduler that does not answer, and Dask workers that cannot run this tdsmc, get one
clear message and no traceback."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tdsmc
from _helpers import dask_cluster, free_port
from tdsmc.studies import StudyError, load_study, make_plan, run_study
from tdsmc.studies import runner as study_runner
from tdsmc.studies.plan import condition_scenario
from tdsmc.studies.runner import _execute, _probe_function, worker_problems
from tdsmc.studies.store import Store

SRC = str(Path(tdsmc.__file__).resolve().parents[1])

STUDY = """\
[study]
controllers = ["proposed", "ntsmc"]
samples = {samples}
seed = 2

[overrides]
"time.duration_s" = 2.5
"metrics.rmse_window_s" = [2.0, 2.5]
"time.substeps" = {substeps}

[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "uniform"
low = -3.0
high = -1.0
"""


def _env(pythonpath: str | None = SRC) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    return env


def _env_without_tdsmc(tmp_path: Path) -> dict:
    """An environment whose Python cannot import tdsmc, whether or not tdsmc is installed (CI
    installs it; a developer may only have PYTHONPATH): a package of that name first on the path
    that fails to import as a missing module does."""
    block = tmp_path / "no-tdsmc" / "tdsmc"
    block.mkdir(parents=True, exist_ok=True)
    (block / "__init__.py").write_text(
        'raise ModuleNotFoundError("No module named \'tdsmc\'", name="tdsmc")\n'
    )
    return _env(str(block.parent))


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:
        return 0


def test_sigint_keeps_rows_exit_130_then_resume(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(STUDY.format(samples=12, substeps=40))  # slow runs: SIGINT lands mid-study
    study = load_study(p)
    plan = make_plan(study)
    out = tmp_path / "o"
    db = out / "study.db"
    cmd = [sys.executable, "-m", "tdsmc", "study", "run", str(p), "--out", str(out),
           "--workers", "1", "-q"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and _count(db) < 2:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    n = _count(db)
    assert 2 <= n < len(plan.runs), (n, err)
    assert f"interrupted: {n} of {len(plan.runs)} runs are stored in {db}" in err, err
    assert "rerun the same command to resume" in err
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()
    with Store(out, create=False) as st:
        cols, rows = st.rows()
    stored = [dict(zip(cols, r, strict=True)) for r in rows if r[4] != "pending"]
    assert len(stored) == n and all(r["status"] == "ok" for r in stored)
    # the stored rows are those of fresh runs; rerunning the command resumes and completes
    first = stored[0]
    run = next(r for r in plan.runs if r.run_id == first["run_id"])
    sc = condition_scenario(study.base, plan.conditions[run.condition])
    fresh = _execute(run.run_id, sc, run.controller, sc.n_dof)["row"]
    assert all(first[k] == v for k, v in fresh.items() if k != "wall_time_s")
    done = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"{n} done before" in done.stdout, done.stdout
    assert _count(db) == len(plan.runs)


def test_unanswered_scheduler_clean_error(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(study_runner, "SCHEDULER_TIMEOUT_S", 2.0)
    p = tmp_path / "s.toml"
    p.write_text(STUDY.format(samples=1, substeps=1))
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    with pytest.raises(StudyError) as ei:
        run_study(p, tmp_path / "o", scheduler=address, progress=False)
    msg = str(ei.value)
    assert f"no Dask scheduler answered at {address!r} within 2 s" in msg, msg
    assert _count(tmp_path / "o" / "study.db") == 0


def test_worker_problems_name_each_worker():
    here = {"ok": True, "version": "0.1.0", "source": "abc", "file": "/x/tdsmc/__init__.py"}
    assert worker_problems({"tcp://a:1": here}, "0.1.0", "abc") == []
    probs = worker_problems(
        {"tcp://a:1": here,
         "tcp://b:2": {"ok": False, "error": "ModuleNotFoundError: No module named 'tdsmc'"},
         "tcp://c:3": {**here, "version": "0.0.9"},
         "tcp://d:4": {**here, "source": "other"}},
        "0.1.0", "abc",
    )  # fmt: skip
    assert len(probs) == 3
    assert probs[0].startswith("Dask worker tcp://b:2: cannot import tdsmc (ModuleNotFoundError")
    assert "runs tdsmc 0.0.9" in probs[1] and "expected the same tdsmc" in probs[1]
    assert probs[2].startswith("Dask worker tcp://d:4: runs tdsmc 0.1.0")
    assert "no workers" in worker_problems({}, "0.1.0", "abc")[0]


def test_probe_runs_where_tdsmc_cannot_be_imported(tmp_path):
    cloudpickle = pytest.importorskip("cloudpickle")
    blob = tmp_path / "probe.pkl"
    blob.write_bytes(cloudpickle.dumps(_probe_function()))
    code = ("import pickle, sys; f = pickle.loads(open(sys.argv[1], 'rb').read()); "
            "print(repr(f()))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code, str(blob)], env=_env_without_tdsmc(tmp_path),
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    answer = eval(r.stdout)  # noqa: S307 - our own repr of a dict of strings
    assert answer["ok"] is False and "No module named 'tdsmc'" in answer["error"]
    # and where it can, the probe reports this tdsmc
    r = subprocess.run([sys.executable, "-c", code, str(blob)], env=_env(), cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    answer = eval(r.stdout)  # noqa: S307
    from tdsmc._jit import _source_hash

    assert answer["ok"] and answer["version"] == tdsmc.__version__
    assert answer["source"] == _source_hash()


def test_cli_dask_worker_without_tdsmc_exit_2(tmp_path):
    pytest.importorskip("distributed")
    env = _env_without_tdsmc(tmp_path)  # the workers cannot import tdsmc
    with dask_cluster(tmp_path, env, 1) as address:
        p = tmp_path / "s.toml"
        p.write_text(STUDY.format(samples=1, substeps=1))
        r = subprocess.run(
            [sys.executable, "-m", "tdsmc", "study", "run", str(p), "--out", str(tmp_path / "o"),
             "--scheduler", address, "-q"],
            env=_env(), capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert r.returncode == 2, r.stderr
        assert "Traceback" not in r.stderr
        assert "cannot import tdsmc (ModuleNotFoundError: No module named 'tdsmc')" in r.stderr
        assert "nothing was run" in r.stderr
        assert _count(tmp_path / "o" / "study.db") == 0
