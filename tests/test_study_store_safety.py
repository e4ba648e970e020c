"""The study store and its folder under hostile conditions (issue 19): a study.db that is random
bytes, truncated or another program's SQLite database gets one clean error (exit 2) and is left
as it is; a full disk during a study ends with exit 1, every stored row kept, and resuming gives
what an uninterrupted run gives; two `tdsmc study run` on one folder never both compute (an
advisory lock naming the first one's pid; a lock left by a killed process is taken over)."""

from __future__ import annotations

import csv
import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import tdsmc
from _helpers import fill_disk, tmpfs
from tdsmc.cli import app
from tdsmc.studies import run_study
from tdsmc.studies.runner import StudyDiskFull
from tdsmc.studies.store import APPLICATION_ID, LOCK_NAME, Store, StoreDamaged

runner = CliRunner()
SRC = str(Path(tdsmc.__file__).resolve().parents[1])

STUDY = """\
[study]
controllers = ["proposed", "ntsmc"]
samples = {samples}
seed = 2

[overrides]
"time.duration_s" = {duration}
"metrics.rmse_window_s" = [0.0, {duration}]
"time.substeps" = {substeps}

[[factor]]
path = "uncertainty.inertia_scale"
distribution = "uniform"
low = 0.7
high = 1.0
"""


def study_file(tmp_path, samples=2, duration=0.2, substeps=2, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(STUDY.format(samples=samples, duration=duration, substeps=substeps))
    return p


@pytest.fixture(scope="module")
def good_store(tmp_path_factory):
    """A complete small study folder (its bytes are copied, truncated, corrupted below)."""
    d = tmp_path_factory.mktemp("good")
    out = d / "st"
    run_study(study_file(d), out, workers=1, progress=False)
    with sqlite3.connect(out / "study.db") as con:  # fold the WAL in: one self-contained file
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return out / "study.db"


def _foreign(db: Path) -> None:
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    con.execute("INSERT INTO notes (text) VALUES ('mine')")
    con.commit()
    con.close()


def _bad_store(kind: str, good: Path, folder: Path) -> Path:
    folder.mkdir()
    db = folder / "study.db"
    data = good.read_bytes()
    if kind == "random":
        db.write_bytes(os.urandom(8192))
    elif kind == "truncated":
        db.write_bytes(data[:3000])
    elif kind == "truncated-half":
        db.write_bytes(data[: len(data) // 2])
    elif kind == "zeroed-page":  # the header intact, a page of the results table zeroed
        db.write_bytes(data[:4096] + b"\xff" * 4096 + data[8192:])
    elif kind == "foreign":
        _foreign(db)
    elif kind == "foreign-study-table":  # another program's table named like ours
        con = sqlite3.connect(db)
        for t in ("study", "planned", "results"):
            con.execute(f"CREATE TABLE {t} (x)")
        con.commit()
        con.close()
    elif kind == "text":
        db.write_text("these are my notes\n")
    return db


#: damaged copies of a tdsmc store whose header still carries its application id
OURS_DAMAGED = {"truncated", "truncated-half", "zeroed-page"}
KINDS = ["random", "truncated", "truncated-half", "zeroed-page", "foreign",
         "foreign-study-table", "text"]  # fmt: skip


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("command", ["run", "run --restart", "export", "report", "rerun"])
def test_a_bad_store_is_a_clean_error_and_left_alone(tmp_path, good_store, kind, command):
    d = tmp_path / "st"
    db = _bad_store(kind, good_store, d)
    before = _sha(db)
    s = study_file(tmp_path)
    args = {
        "run": ["study", "run", str(s), "--out", str(d), "-q"],
        "run --restart": ["study", "run", str(s), "--out", str(d), "-q", "--restart"],
        "export": ["study", "export", str(d), "--csv", str(tmp_path / "x.csv")],
        "report": ["study", "report", str(d), "--out", str(tmp_path / "rep"), "-q"],
        "rerun": ["study", "rerun", str(d), "c00000-proposed", "--out", str(tmp_path / "rr"),
                  "-q"],
    }[command]  # fmt: skip
    r = runner.invoke(app, args)
    out = r.output
    if command == "run --restart" and kind in OURS_DAMAGED:  # ours: --restart starts over
        assert r.exit_code == 0 and "4 runs, 4 ok" in out, out
        return
    assert r.exit_code == 2, out
    assert "Traceback" not in out and "sqlite3." not in out, out
    assert "not a tdsmc study store" in out or "damaged" in out, out
    assert str(db) in out and "nothing was changed" in out, out
    assert "give another --out" in out, out  # how to start over without deleting anything else
    assert _sha(db) == before, "the file was changed"
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "rep").exists()
    assert sorted(p.name for p in d.iterdir()) == ["study.db"]  # no lock file left either


def test_restart_deletes_a_damaged_tdsmc_store_only(tmp_path):
    s = study_file(tmp_path)
    out = tmp_path / "st"
    run_study(s, out, workers=1, progress=False)
    with sqlite3.connect(out / "study.db") as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    db = out / "study.db"
    db.write_bytes(db.read_bytes()[:5000])  # ours, damaged: the header still says so
    r = runner.invoke(app, ["study", "run", str(s), "--out", str(out), "-q"])
    assert r.exit_code == 2 and "start over with --restart" in r.output, r.output
    r = runner.invoke(app, ["study", "run", str(s), "--out", str(out), "-q", "--restart"])
    assert r.exit_code == 0, r.output
    assert "4 runs, 4 ok" in r.output


def test_an_empty_sqlite_file_or_empty_file_becomes_a_store(tmp_path):
    s = study_file(tmp_path)
    for i, make in enumerate([lambda p: p.write_bytes(b""),
                              lambda p: sqlite3.connect(p).close()]):  # fmt: skip
        d = tmp_path / f"e{i}"
        d.mkdir()
        make(d / "study.db")
        summary = run_study(s, d, workers=1, progress=False)
        assert summary.n_ok == 4


def test_store_opening_never_writes_a_foreign_database(tmp_path):
    db = tmp_path / "study.db"
    _foreign(db)
    with sqlite3.connect(db) as con:
        mode = con.execute("PRAGMA journal_mode").fetchone()[0]
    with pytest.raises(StoreDamaged, match="another program"):
        Store(tmp_path)
    with sqlite3.connect(db) as con:  # still in its own journal mode, its rows intact
        assert con.execute("PRAGMA journal_mode").fetchone()[0] == mode
        assert con.execute("SELECT text FROM notes").fetchall() == [("mine",)]


# ------------------------------------------------------------------------------ full disk


def _rows(csv_path: Path) -> list[dict]:
    rows = list(csv.DictReader(csv_path.open()))
    for r in rows:
        r.pop("wall_time_s")
    return rows


def test_full_disk_mid_study_keeps_rows_and_resume_matches(tmp_path):
    s = study_file(tmp_path, samples=6)
    with tmpfs(tmp_path / "disk", "2M") as disk:
        out = disk / "st"
        n = [0]

        def fill(run_id, row):
            n[0] += 1
            if n[0] == 3:
                fill_disk(disk)

        with pytest.raises(StudyDiskFull) as ei:
            run_study(s, out, workers=1, progress=False, on_result=fill)
        msg = str(ei.value)
        assert "the disk is full" in msg and str(out / "study.db") in msg, msg
        assert "3 of 12 runs are stored" in msg and "rerun the same command" in msg, msg
        (disk / "filler").unlink()
        r = runner.invoke(app, ["study", "run", str(s), "--out", str(out), "-q"])
        assert r.exit_code == 0, r.output
        assert "(9 run now, 3 done before)" in r.output, r.output
        runner.invoke(app, ["study", "export", str(out), "--csv", str(tmp_path / "a.csv")])
    ref = tmp_path / "ref"
    run_study(s, ref, workers=1, progress=False)
    runner.invoke(app, ["study", "export", str(ref), "--csv", str(tmp_path / "b.csv")])
    assert _rows(tmp_path / "a.csv") == _rows(tmp_path / "b.csv")


def test_full_disk_study_run_cli_exit_1_no_traceback(tmp_path, monkeypatch):
    s = study_file(tmp_path, samples=4)
    with tmpfs(tmp_path / "disk", "2M") as disk:
        out = disk / "st"
        orig = Store.insert_result
        calls = [0]

        def insert(self, run_id, row):
            calls[0] += 1
            if calls[0] == 2:
                fill_disk(disk)
            return orig(self, run_id, row)

        monkeypatch.setattr(Store, "insert_result", insert)
        r = runner.invoke(app, ["study", "run", str(s), "--out", str(out), "-q", "--workers", "1"])
        assert r.exit_code == 1, r.output
        assert "Traceback" not in r.output and "sqlite3." not in r.output, r.output
        assert "the disk is full" in r.output and "1 of 8 runs are stored" in r.output, r.output


def test_full_disk_while_storing_the_plan_exit_1(tmp_path):
    s = study_file(tmp_path, samples=400)
    with tmpfs(tmp_path / "disk", "64k") as disk:
        out = disk / "st"
        r = runner.invoke(app, ["study", "run", str(s), "--out", str(out), "-q"])
        assert r.exit_code == 1, r.output
        assert "Traceback" not in r.output and "free some space" in r.output, r.output


def test_simulate_on_a_full_disk_names_the_path_exit_1(tmp_path):
    sc = tmp_path / "short.toml"
    sc.write_text("[time]\nduration_s = 0.2\n[metrics]\nrmse_window_s = [0.0, 0.2]\n")
    with tmpfs(tmp_path / "disk", "64k") as disk:
        out = disk / "run"
        r = runner.invoke(app, ["simulate", "-s", str(sc), "--out", str(out), "-q"])
        assert r.exit_code == 1, r.output
        assert "Traceback" not in r.output and "No space left on device" in r.output, r.output
        assert str(disk) in r.output, r.output  # the path it could not write
        assert not out.exists() and [p.name for p in disk.iterdir()] == []  # nothing half-written


# ------------------------------------------------------------------------------ the lock


def _env() -> dict:
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": SRC}


def _count(db: Path) -> int:
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def test_a_second_study_run_refuses_at_once_naming_the_first_pid(tmp_path):
    # long enough (96 short runs) that the first is still running when the second has started
    # at load 10 (12 runs raced: the first finished during the second's start-up)
    s = study_file(tmp_path, samples=96, duration=2.5, substeps=60)
    out = tmp_path / "st"
    cmd = [sys.executable, "-m", "tdsmc", "study", "run", str(s), "--out", str(out),
           "--workers", "1", "-q"]  # fmt: skip
    first = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while _count(out / "study.db") < 1 and first.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert first.poll() is None, "the first run ended before the second started"
        t0 = time.monotonic()
        second = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
        waited = time.monotonic() - t0
        assert first.poll() is None, "the first run ended while the second ran: inconclusive"
        assert second.returncode == 2, second.stderr
        assert f"pid {first.pid}" in second.stderr and "in use" in second.stderr, second.stderr
        assert "Traceback" not in second.stderr
        assert waited < 30, waited  # at once: no planning, no simulation
        # the stale lock of a killed process is taken over, and the study resumes
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=60)
        assert (out / LOCK_NAME).read_text().strip() == str(first.pid)
        n = _count(out / "study.db")
        third = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=900)
        assert third.returncode == 0, third.stderr
        assert f"{n} done before" in third.stdout, third.stdout
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()


def test_lock_is_released_on_every_exit(tmp_path):
    from tdsmc.studies.store import StudyLock, StudyLocked

    with StudyLock(tmp_path) as lk:
        assert (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())
        with pytest.raises(StudyLocked, match=f"pid {os.getpid()}"):
            StudyLock(tmp_path).acquire()  # another open file description: refused
        assert lk.fd is not None
    StudyLock(tmp_path).acquire().release()  # free again
    s = study_file(tmp_path)
    with pytest.raises(Exception):  # noqa: B017 - any failure of a run must release the lock
        run_study(s, tmp_path / "st", workers=1, progress=False,
                  on_result=lambda *a: (_ for _ in ()).throw(RuntimeError("boom")))  # fmt: skip
    StudyLock(tmp_path / "st").acquire().release()


# ------------------------------------------------------------------------------ study files

BASE = '[study]\ncontrollers = ["proposed"]\n'


@pytest.mark.parametrize("text, expected", [
    (BASE + "[overrides]\nx = " + "[" * 5000 + "]" * 5000, "nested too deeply to parse"),
    (BASE + "[overrides]\nx = " + "{a = " * 3000 + "1" + "}" * 3000, "nested too deeply to parse"),
    (BASE + "[overrides]\nx = " + "[" * 100 + "]" * 100, "overrides.x"),
    (BASE + '[[factor]]\npath = "time.duration_s"\ndistribution = "choice"\nvalues = '
     + "[" * 60 + "1" + "]" * 60, "factor[0].values"),
])  # fmt: skip
def test_deeply_nested_study_file_clean_error(tmp_path, text, expected):
    p = tmp_path / "deep.toml"
    p.write_text(text)
    r = runner.invoke(app, ["study", "run", str(p), "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and "RecursionError" not in r.output
    assert f"{p}: " in r.output and expected in r.output, r.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("field, other", [("low", "high = 2.0"), ("high", "low = 0.5")])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_non_finite_factor_bound_is_blamed_on_itself(tmp_path, field, other, value):
    from tdsmc.studies import StudyError, parse_study

    text = (BASE + '[[factor]]\npath = "uncertainty.inertia_scale"\ndistribution = "uniform"\n'
            f"{field} = {value}\n{other}\n")  # fmt: skip
    with pytest.raises(StudyError) as ei:
        parse_study(text)
    lines = ei.value.problems
    assert any(field in ln and value.lstrip("-") in ln for ln in lines), lines
    assert not any((("high" if field == "low" else "low") + ":") in ln for ln in lines), lines
