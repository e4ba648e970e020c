"""Pinned behaviour of the study store, runner and export (issue 19, item 9), and the rule that a
refused study leaves its folder as it was (issue 19: no new lock file, store or folder).

The store's columns and cells against hand-written lists, SQLite failures against their result
codes, the lock (created, discarded, taken over, not shared through a deleted file), the
export against the stored rows. Tiny studies (0.2 s runs): fast in pure Python too.
"""

from __future__ import annotations

import csv
import math
import os
import sqlite3
import sys
from pathlib import Path

import numpy as np
import pytest

from _study_texts import BAD_DT, factor, tiny, tree
from tdsmc.studies import StudyError, load_study, make_plan, parse_study, run_study
from tdsmc.studies.export import compare_metrics, export_csv, rerun_scenario
from tdsmc.studies.store import (
    APPLICATION_ID,
    LOCK_NAME,
    PER_JOINT,
    Store,
    StoreDamaged,
    StudyLock,
    StudyLocked,
    _cell,
    _header_is_tdsmc,
    _primary,
    metric_columns,
    new_dirs,
    remove_new_dirs,
    remove_store,
    translate,
)

# --------------------------------------------------------------------------------- the store


def test_metric_columns_order():
    assert metric_columns(2) == [f"{m}_{j}" for m in PER_JOINT for j in (1, 2)] + [
        "wall_time_s", "funnel_exit_time_s"]  # fmt: skip
    assert metric_columns(1)[:2] == ["rmse_1", "max_abs_error_1"]


def test_cells_and_header_check(tmp_path):
    assert _cell(None) is None and _cell(1.5) == 1.5 and _cell("a") == "a" and _cell(True) is True
    assert _cell([1.0, 2.0]) == "[1.0, 2.0]" and _cell({"a": 1}) == '{"a": 1}'
    db = tmp_path / "x.db"
    con = sqlite3.connect(db)
    con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    con.execute("CREATE TABLE t (x)")
    con.commit()
    con.close()
    assert _header_is_tdsmc(db)
    data = db.read_bytes()
    (tmp_path / "short").write_bytes(data[:99])
    assert not _header_is_tdsmc(tmp_path / "short")
    (tmp_path / "h100").write_bytes(data[:100])
    assert _header_is_tdsmc(tmp_path / "h100")
    (tmp_path / "other").write_bytes(data[:68] + (APPLICATION_ID + 1).to_bytes(4, "big")
                                     + data[72:100])  # fmt: skip
    assert not _header_is_tdsmc(tmp_path / "other")
    assert not _header_is_tdsmc(tmp_path / "none")


def test_translate_maps_sqlite_codes(tmp_path):
    def err(code):
        e = sqlite3.OperationalError("x")
        e.sqlite_errorcode = code
        return e

    p = tmp_path / "study.db"
    full = translate(err(13), p)
    assert full.errno == 28 and "the disk is full" in str(full) and full.filename == str(p)
    io = translate(err(10 | (1 << 8)), p)  # an extended code: the primary code counts
    assert io.errno == 5 and "a disk I/O error" in str(io)
    assert "is not writable" in str(translate(err(8), p))
    assert "cannot be opened" in str(translate(err(14), p))
    other = translate(err(26), p)
    assert isinstance(other, StoreDamaged) and "not a tdsmc study store" in str(other)
    assert "--restart" not in str(other)  # no header of ours: never offered for deletion
    assert _primary(err(266)) == 10 and _primary(sqlite3.Error("y")) is None


def _run_tiny(tmp_path, samples=2, name="s.toml", extra=""):
    s = tmp_path / name
    s.write_text(tiny(samples=samples, extra=extra or factor(
        "uncertainty.inertia_scale", distribution="uniform", low=0.7, high=1.0)))  # fmt: skip
    out = tmp_path / "st"
    summary = run_study(s, out, workers=1, progress=False)
    return s, out, summary


def test_store_round_trip_rows_and_result(tmp_path):
    s, out, summary = _run_tiny(tmp_path)
    assert (summary.n_planned, summary.n_already_done, summary.n_run) == (4, 0, 4)
    assert summary.n_ok + summary.n_failed == 4
    with Store(out, create=False) as st:
        info = st.info()
        assert info["n_dof"] == 3 and info["factor_paths"] == ["uncertainty.inertia_scale"]
        assert info["study_hash"] == load_study(s).hash
        cols, rows = st.rows()
        assert cols[:7] == ["run_id", "condition", "controller", "seed", "status", "message",
                            "t_stop"]  # fmt: skip
        assert cols[7] == "uncertainty.inertia_scale" and cols[8:] == metric_columns(3)
        assert [r[0] for r in rows] == sorted(r[0] for r in rows) and len(rows) == 4
        assert st.done_ids() == {r[0] for r in rows}
        assert st.count() == 4 and st.count("ok") == summary.n_ok
        res = st.result("c00000-proposed")
        assert list(res)[:3] == ["status", "message", "t_stop"] and res["status"] == "ok"
        assert st.result("c09999-proposed") is None
        assert st.insert_result("c00000-proposed", {"status": "ok"}) is False
        planned = st.planned()
        assert [p["run_id"] for p in planned] == [r[0] for r in rows]
        assert planned[0]["factors"] == {"uncertainty.inertia_scale": rows[0][7]}
    # a second run resumes: nothing left to do
    again = run_study(s, out, workers=1, progress=False)
    assert (again.n_already_done, again.n_run, again.n_planned) == (4, 0, 4)


def test_export_csv_writes_repr_floats_and_empty_cells(tmp_path):
    s, out, _ = _run_tiny(tmp_path)
    n = export_csv(out, tmp_path / "x.csv")
    rows = list(csv.reader((tmp_path / "x.csv").open()))
    assert n == 4 and len(rows) == 5
    with Store(out, create=False) as st:
        cols, stored = st.rows()
    assert rows[0] == cols
    for got, want in zip(rows[1:], stored, strict=True):
        assert got == ["" if v is None else repr(v) if isinstance(v, float) else str(v)
                       for v in want]  # fmt: skip


def test_rerun_scenario_is_the_planned_scenario(tmp_path):
    s, out, _ = _run_tiny(tmp_path)
    st = load_study(s)
    p = make_plan(st)
    sc, ctrl, stored = rerun_scenario(out, "c00001-ntsmc")
    assert sc.to_toml() == p.scenarios[1].to_toml() and ctrl == "ntsmc"
    assert stored["status"] == "ok"
    with pytest.raises(StudyError, match=r"did you mean 'c00001-ntsmc'"):
        rerun_scenario(out, "c00001-ntsmd")


def test_compare_metrics_names_each_difference():
    stored = {"status": "ok", "rmse_1": 1.0, "rmse_2": float("nan"), "peak_torque_1": 3.0,
              "energy_1": None}  # fmt: skip
    m = {"status": "ok", "rmse": [1.0, float("nan")], "energy": [None]}
    assert compare_metrics(m, stored) == []
    assert compare_metrics(m, stored, peak_torque=[3.0]) == []
    assert compare_metrics(m, stored, peak_torque=[3.5]) == ["peak_torque_1"]
    assert compare_metrics({**m, "rmse": [1.5, 0.0]}, stored) == ["rmse_1", "rmse_2"]
    assert compare_metrics({**m, "status": "diverged", "energy": [0.0]}, stored) == [
        "status", "energy_1"]  # fmt: skip


def test_remove_store_deletes_ours_and_refuses_others(tmp_path):
    s, out, _ = _run_tiny(tmp_path)
    remove_store(out)
    assert not any(p.name.startswith("study.db") and p.name != LOCK_NAME for p in out.iterdir())
    (tmp_path / "f").mkdir()
    con = sqlite3.connect(tmp_path / "f" / "study.db")
    con.execute("CREATE TABLE notes (x)")
    con.commit()
    con.close()
    with pytest.raises(StoreDamaged):
        remove_store(tmp_path / "f")
    assert (tmp_path / "f" / "study.db").exists()
    remove_store(tmp_path / "nothing-here")  # nothing to delete


# --------------------------------------------------------- refusals leave the folder as it was


def _foreign_db(p: Path) -> None:
    con = sqlite3.connect(p)
    con.execute("CREATE TABLE notes (x)")
    con.commit()
    con.close()


@pytest.mark.parametrize("kind", ["foreign", "random", "other-study", "preflight-new",
                                  "preflight-existing", "preflight-nested"])  # fmt: skip
def test_a_refused_study_leaves_the_folder_as_it_was(tmp_path, kind):
    s = tmp_path / "s.toml"
    s.write_text(tiny(extra=factor("uncertainty.inertia_scale", distribution="uniform",
                                   low=0.7, high=1.0)))  # fmt: skip
    bad = tmp_path / "bad.toml"  # valid, but every condition fails the pre-flight
    bad.write_text(tiny(extra=BAD_DT))
    out = tmp_path / "st"
    study = s
    if kind == "foreign":
        out.mkdir()
        _foreign_db(out / "study.db")
    elif kind == "random":
        out.mkdir()
        (out / "study.db").write_bytes(os.urandom(4096))
    elif kind == "other-study":
        run_study(s, out, workers=1, progress=False)
        (out / LOCK_NAME).unlink()  # (a store written before locks existed)
        study = tmp_path / "s2.toml"
        study.write_text(tiny(seed=9))
    elif kind == "preflight-existing":
        out.mkdir()
        study = bad
    elif kind == "preflight-nested":
        out = tmp_path / "a" / "b" / "st"
        study = bad
    else:
        study = bad
    before = tree(tmp_path)
    with pytest.raises(StudyError):
        run_study(study, out, workers=1, progress=False)
    assert tree(tmp_path) == before


def test_a_refused_study_keeps_an_existing_lock_file(tmp_path):
    out = tmp_path / "st"
    out.mkdir()
    _foreign_db(out / "study.db")
    (out / LOCK_NAME).write_text("")
    before = tree(tmp_path)
    s = tmp_path / "s.toml"
    s.write_text(tiny())
    before = tree(tmp_path)
    with pytest.raises(StudyError):
        run_study(s, out, workers=1, progress=False)
    assert tree(tmp_path) == before


def test_a_study_refused_by_the_lock_touches_nothing(tmp_path):
    s = tmp_path / "s.toml"
    s.write_text(tiny())
    out = tmp_path / "st"
    out.mkdir()
    with StudyLock(out):
        before = tree(tmp_path)
        with pytest.raises(StudyLocked, match=f"pid {os.getpid()}"):
            run_study(s, out, workers=1, progress=False)
        assert tree(tmp_path) == before


def test_lock_created_flag_and_discard(tmp_path):
    lk = StudyLock(tmp_path).acquire()
    assert lk.created and (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    lk.release(discard=True)
    assert not (tmp_path / LOCK_NAME).exists() and lk.fd is None
    (tmp_path / LOCK_NAME).write_text("4242\n")  # a stale lock of a killed process
    lk = StudyLock(tmp_path).acquire()
    assert not lk.created and (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    lk.release(discard=True)  # not ours: kept (emptied)
    assert (tmp_path / LOCK_NAME).read_text() == ""
    lk = StudyLock(tmp_path, "tune.lock", "tdsmc tune", "tuning").acquire()
    with pytest.raises(StudyLocked) as ei:
        StudyLock(tmp_path, "tune.lock", "tdsmc tune", "tuning").acquire()
    msg = str(ei.value)
    assert "another 'tdsmc tune'" in msg and "one run of a tuning at a time" in msg
    assert f"pid {os.getpid()}" in msg and f"kill {os.getpid()}" in msg
    assert str(tmp_path / "tune.lock") in msg and ei.value.pid == os.getpid()
    lk.release()
    assert StudyLocked(tmp_path, None).pid is None
    assert "(kill" not in str(StudyLocked(tmp_path, None))


def test_a_lock_file_deleted_while_held_is_not_shared(tmp_path):
    """The file a refused run deletes may have been opened by another process meanwhile:
    the lock it then takes on the deleted file must not count (it starts again)."""
    a = StudyLock(tmp_path).acquire()
    fd = os.open(tmp_path / LOCK_NAME, os.O_RDWR)  # a second process's open, before the delete
    a.release(discard=True)
    import fcntl

    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # it holds the deleted file's lock...
    b = StudyLock(tmp_path).acquire()  # ...which does not stop a new lock at the path
    assert b.created
    with pytest.raises(StudyLocked):
        StudyLock(tmp_path).acquire()
    b.release()
    os.close(fd)


def test_new_dirs_and_their_removal(tmp_path):
    d = tmp_path / "a" / "b" / "c"
    made = new_dirs(d)
    assert made == [d, d.parent, d.parent.parent]
    assert new_dirs(tmp_path) == []
    d.mkdir(parents=True)
    (tmp_path / "a" / "keep").write_text("x")
    remove_new_dirs(made)
    assert not (tmp_path / "a" / "b").exists() and (tmp_path / "a" / "keep").exists()


def test_an_empty_store_holds_no_study(tmp_path):
    d = tmp_path / "st"
    d.mkdir()
    (d / "study.db").write_bytes(b"")
    with pytest.raises(StudyError, match="its study.db holds no study"):
        export_csv(d, tmp_path / "x.csv")
    with pytest.raises(StudyError, match="its study.db holds no study"):
        rerun_scenario(d, "c00000-proposed")
    assert not (tmp_path / "x.csv").exists() and (d / "study.db").read_bytes() == b""
    with pytest.raises(FileNotFoundError):
        Store(tmp_path / "none", create=False)
    assert not (tmp_path / "none").exists()


def test_rerun_scenario_of_a_controller_factor_run(tmp_path):
    s, out, _ = _run_tiny(tmp_path, extra=factor("controllers.proposed.m7",
                                                 distribution="uniform", low=2.0, high=3.0))  # fmt: skip
    p = make_plan(load_study(s))
    sc, ctrl, stored = rerun_scenario(out, "c00001-proposed")
    assert ctrl == p.controller_params["c00001-proposed"] and ctrl.m7 == p.conditions[1].values[
        "controllers.proposed.m7"]  # fmt: skip
    assert rerun_scenario(out, "c00001-ntsmc")[1] == "ntsmc"
    with Store(out, create=False) as st:
        cols, rows = st.rows()
    assert "controllers.proposed.m7" in cols
    i = cols.index("controllers.proposed.m7")
    assert {r[0]: r[i] for r in rows}["c00001-ntsmc"] is None  # not that controller's factor


def test_export_parquet_has_the_csv_rows(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from tdsmc.studies.export import export_parquet, parquet_problem

    assert parquet_problem() == []
    s, out, _ = _run_tiny(tmp_path)
    assert export_parquet(out, tmp_path / "x.parquet") == 4
    t = pq.read_table(tmp_path / "x.parquet").to_pydict()
    with Store(out, create=False) as st:
        cols, rows = st.rows()
    assert list(t) == cols
    assert [tuple(t[c][i] for c in cols) for i in range(4)] == [tuple(r) for r in rows]


# ------------------------------------------------------------------------------ the runner


def test_worker_problems_one_line_per_worker():
    from tdsmc.studies.runner import worker_problems

    assert worker_problems({}, "1.0", "abc") == [
        "--scheduler: the Dask cluster has no workers; expected at least one ('dask worker "
        "ADDRESS')"]  # fmt: skip
    ok = {"ok": True, "version": "1.0", "source": "abc", "file": "/x"}
    assert worker_problems({"tcp://a": ok, "tcp://b": ok}, "1.0", "abc") == []
    probs = worker_problems({"tcp://c": {"ok": False, "error": "ImportError: no"},
                             "tcp://b": "weird", "tcp://a": {**ok, "version": "0.9"},
                             "tcp://d": {**ok, "source": "zzz"}, "tcp://e": ok}, "1.0", "abc")  # fmt: skip
    assert [p.split(":")[0] + ":" + p.split(":")[1] for p in probs] == [
        "Dask worker tcp://a", "Dask worker tcp://b", "Dask worker tcp://c", "Dask worker tcp://d"]  # fmt: skip
    assert "runs tdsmc 0.9 from /x (source abc)" in probs[0]
    assert "cannot import tdsmc ('weird')" in probs[1]
    assert "cannot import tdsmc (ImportError: no)" in probs[2]
    assert "(source zzz)" in probs[3]


def test_progress_lines(capsys):
    from tdsmc.studies.runner import _Progress

    p = _Progress(4, 1, True, stream=sys.stderr)
    p.update(True)  # the first: more than a second since none
    p.update(False)  # within the second, not the last: quiet
    p.update(True)  # the last: always
    assert capsys.readouterr().err.splitlines() == ["study: 2/4 done, 0 failed",
                                                    "study: 4/4 done, 1 failed"]  # fmt: skip
    q = _Progress(10, 0, True, stream=sys.stderr)
    q.update(True)
    q.update(True, force=True)
    assert capsys.readouterr().err.splitlines() == ["study: 1/10 done, 0 failed",
                                                    "study: 2/10 done, 0 failed"]  # fmt: skip
    r = _Progress(1, 0, False, stream=sys.stderr)
    r.update(False)
    assert capsys.readouterr().err == "" and (r.done, r.failed) == (1, 1)


def test_run_one_and_a_failing_run_is_a_row(tmp_path, monkeypatch):
    from tdsmc.studies import runner as rn

    st = parse_study(tiny(samples=1, controllers=("proposed",), extra=factor(
        "controllers.proposed.m7", distribution="uniform", low=2.0, high=3.0)))  # fmt: skip
    p = make_plan(st)
    sc = p.scenarios[0]
    prm = p.controller_params["c00000-proposed"]
    got = rn.run_one({"run_id": "c00000-proposed", "scenario_toml": sc.to_toml(),
                      "controller": "proposed", "n_dof": 3,
                      "controller_params": prm.model_dump(mode="python")})  # fmt: skip
    want = rn._execute("c00000-proposed", sc, prm, 3)
    assert got["run_id"] == "c00000-proposed"
    drop = lambda r: {k: v for k, v in r.items() if k != "wall_time_s"}  # noqa: E731
    assert drop(got["row"]) == drop(want["row"]) and got["row"]["status"] == "ok"
    plain = rn.run_one({"run_id": "x", "scenario_toml": sc.to_toml(), "controller": "proposed",
                        "n_dof": 3})  # fmt: skip
    assert drop(plain["row"]) == drop(rn._execute("x", sc, "proposed", 3)["row"])

    def boom(*a, **k):
        raise ValueError("bad luck")

    monkeypatch.setattr("tdsmc.sim.simulate", boom)
    assert rn._execute("y", sc, "proposed", 3) == {
        "run_id": "y", "row": {"status": "error", "message": "ValueError: bad luck"}}  # fmt: skip
    monkeypatch.setattr("tdsmc.sim.simulate_many", boom)  # the batch fails: one run at a time
    assert rn._execute_condition([("a", "proposed"), ("b", "ntsmc")], sc, 3) == [
        {"run_id": "a", "row": {"status": "error", "message": "ValueError: bad luck"}},
        {"run_id": "b", "row": {"status": "error", "message": "ValueError: bad luck"}}]  # fmt: skip


def test_run_study_says_what_it_plans(tmp_path, capsys):
    s = tmp_path / "s.toml"
    s.write_text(tiny(samples=2, extra=factor("uncertainty.inertia_scale",
                                              distribution="uniform", low=0.7, high=1.0)))  # fmt: skip
    run_study(s, tmp_path / "st", workers=1, progress=True)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "study: 4 runs planned (2 conditions x 2 controllers), 0 already done, 4 to run"
    assert err[-1] == "study: 4/4 done, 0 failed"
    run_study(s, tmp_path / "st", workers=2, progress=True)
    assert capsys.readouterr().err.splitlines() == [
        "study: 4 runs planned (2 conditions x 2 controllers), 4 already done, 0 to run"]  # fmt: skip


def test_interrupted_and_disk_full_messages(tmp_path):
    from tdsmc.studies.runner import StudyDiskFull, StudyInterrupted

    e = StudyInterrupted(3, 8, tmp_path / "study.db")
    assert str(e) == (f"interrupted: 3 of 8 runs are stored in {tmp_path / 'study.db'}; rerun "
                      "the same command to resume") and (e.n_stored, e.n_planned) == (3, 8)  # fmt: skip
    full = StudyDiskFull(OSError(28, "No space left on device"), 5, 8, "DB")
    assert str(full) == ("DB: writing the study store failed: No space left on device; 5 of 8 "
                         "runs are stored; free some space and rerun the same command to resume")
    unknown = StudyDiskFull(OSError(5, "I/O error"), None, 8, "DB")
    assert "every run stored before is kept" in str(unknown)


# ------------------------------------------------------------------- stores that are not ours


def _sqlite(p: Path, *sql: str, app: int | None = None) -> None:
    con = sqlite3.connect(p)
    if app is not None:
        con.execute(f"PRAGMA application_id = {app}")
    for q in sql:
        con.execute(q)
    con.commit()
    con.close()


def test_check_ours_refuses_each_kind_of_foreign_database(tmp_path):
    def refused(name, *sql, app=None, match=""):
        d = tmp_path / name
        d.mkdir()
        _sqlite(d / "study.db", *sql, app=app)
        before = (d / "study.db").read_bytes()
        with pytest.raises(StoreDamaged, match=match):
            Store(d)
        assert (d / "study.db").read_bytes() == before
        assert sorted(p.name for p in d.iterdir()) == ["study.db"]

    refused("app", "CREATE TABLE study (x)", app=APPLICATION_ID + 1,
            match=f"another program \\(application id {APPLICATION_ID + 1}, tables study\\)")
    refused("tables", "CREATE TABLE study (x)", "CREATE TABLE planned (x)",
            match="another program")  # results missing
    refused("columns", "CREATE TABLE study (study_toml, study_hash, base_scenario_toml, "
            "factor_paths)", "CREATE TABLE planned (x)", "CREATE TABLE results (x)",
            match="'study' table without the columns")  # n_dof missing  # fmt: skip
    many = [f"CREATE TABLE t{i} (x)" for i in range(7)]
    refused("many", *many, match=r"tables t0, t1, t2, t3, t4\)")
    # an empty SQLite file of ours (application id set, no tables) becomes a store
    d = tmp_path / "ours-empty"
    d.mkdir()
    _sqlite(d / "study.db", app=APPLICATION_ID)
    with Store(d) as st:
        assert st.info() is None


def _good_store(tmp_path) -> Path:
    s, out, _ = _run_tiny(tmp_path)
    with sqlite3.connect(out / "study.db") as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return out


@pytest.mark.parametrize("sql, what", [
    ("UPDATE study SET n_dof = 0", "does not read back"),
    ("UPDATE study SET n_dof = 'x'", "does not read back"),
    ("UPDATE study SET factor_paths = '{\"a\": 1}'", "does not read back"),
    ("UPDATE study SET factor_paths = '[1]'", "does not read back"),
    ("UPDATE study SET study_toml = 'x = = 1'", "does not read back"),
    ("UPDATE study SET base_scenario_toml = '[a'", "does not read back"),
    ("UPDATE study SET factor_paths = 'not json'", "JSONDecodeError"),
])  # fmt: skip
def test_a_study_row_that_does_not_read_back_is_damaged(tmp_path, sql, what):
    out = _good_store(tmp_path)
    with sqlite3.connect(out / "study.db") as con:
        con.execute(sql)
    with Store(out, create=False) as st, pytest.raises(StoreDamaged, match=what) as ei:
        st.info()
    assert "start over with --restart" in str(ei.value)  # ours (its header says so)


def test_a_store_with_one_row_is_ours_and_an_n_dof_of_1_reads(tmp_path):
    out = _good_store(tmp_path)
    with sqlite3.connect(out / "study.db") as con:
        con.execute("UPDATE study SET n_dof = 1")
    with Store(out, create=False) as st:
        assert st.info()["n_dof"] == 1
        assert metric_columns(1) == [c for c in st.rows()[0] if c[-2:] == "_1"] + [
            "wall_time_s", "funnel_exit_time_s"]  # fmt: skip


def test_result_row_writes_none_for_values_that_do_not_exist(tmp_path):
    from types import SimpleNamespace

    from tdsmc.metrics import run_measures
    from tdsmc.studies.store import result_row

    st = parse_study(tiny(samples=1, controllers=("proposed",)))
    sc = make_plan(st).scenarios[0]
    from tdsmc.sim import simulate

    res = simulate(sc, "proposed")
    row = result_row(res, 3, sc)
    m = run_measures(res.t, res.q, res.q_ref, res.tau_cmd, res.tau_applied, sc.tau_max_array(),
                     rmse_window=tuple(map(float, sc.metrics.rmse_window_s)),
                     dt=sc.time.sample_time_s, tol=sc.metrics.convergence_tol_rad,
                     cutoff_hz=sc.metrics.chattering_cutoff_hz)  # fmt: skip
    assert list(row) == ["status", "message", "t_stop"] + metric_columns(3)
    for name in PER_JOINT:
        for j in range(3):
            v = float(m[name][j])
            assert row[f"{name}_{j + 1}"] == (v if math.isfinite(v) else None)
    assert row["wall_time_s"] == float(res.wall_time_s)
    assert row["funnel_exit_time_s"] is None  # no funnel: the proposed law
    assert result_row(res, 3)["rmse_1"] == row["rmse_1"]  # the scenario parsed from the result
    fake = SimpleNamespace(**{k: getattr(res, k) for k in ("t", "q", "q_ref", "tau_cmd", "tau_demand",
                                                            "tau_applied", "status", "message",
                                                            "t_stop", "internals")},
                           wall_time_s=float("nan"), scenario=sc)  # fmt: skip
    assert result_row(fake, 3, sc)["wall_time_s"] is None
    fake.wall_time_s = None
    assert result_row(fake, 3, sc)["wall_time_s"] is None
    fake.q = res.q * np.nan  # every error metric undefined
    assert result_row(fake, 3, sc)["rmse_1"] is None


def test_remove_store_refuses_a_link_or_a_folder(tmp_path):
    d = tmp_path / "st"
    d.mkdir()
    (d / "study.db").mkdir()
    with pytest.raises(StoreDamaged, match="is not a regular file; refusing to delete it"):
        remove_store(d)
    (d / "study.db").rmdir()
    (tmp_path / "elsewhere.db").write_bytes(b"x")
    os.symlink(tmp_path / "elsewhere.db", d / "study.db")
    with pytest.raises(StoreDamaged, match="is not a regular file"):
        remove_store(d)
    assert (tmp_path / "elsewhere.db").read_bytes() == b"x"
    (d / "study.db").unlink()
    (d / "study.db").write_bytes(b"")  # empty: nothing of anyone's
    (d / "study.db-wal").write_bytes(b"")
    remove_store(d)
    assert list(d.iterdir()) == []


def test_planned_rows_and_close(tmp_path):
    s, out, _ = _run_tiny(tmp_path)
    p = make_plan(load_study(s))
    st = Store(out, create=False)
    assert [(r["run_id"], r["condition"], r["controller"], r["seed"], r["factors"])
            for r in st.planned()] == sorted(
        (r.run_id, r.condition, r.controller, r.seed, r.values) for r in p.runs)  # fmt: skip
    con = st.con
    st.close()
    assert st.con is None
    with pytest.raises(sqlite3.ProgrammingError):  # closed
        con.execute("SELECT 1")
    st.close()  # twice: nothing to do


def test_a_study_table_with_exactly_the_required_columns_is_accepted(tmp_path):
    d = tmp_path / "st"
    d.mkdir()
    _sqlite(d / "study.db", "CREATE TABLE study (study_toml, study_hash, base_scenario_toml, "
            "factor_paths, n_dof)", "CREATE TABLE planned (x)", "CREATE TABLE results (x)")  # fmt: skip
    Store(d).close()  # the columns check passes (what is missing shows when it is read)


def test_progress_every_second_not_more_often(capsys):
    import time as _time

    from tdsmc.studies.runner import _Progress

    p = _Progress(10, 0, True, stream=sys.stderr)
    p.last = _time.monotonic() - 1.2  # 1.2 s since the last line: due
    p.update(True)
    p.last = _time.monotonic() - 0.5  # half a second: not yet
    p.update(True)
    assert capsys.readouterr().err.splitlines() == ["study: 1/10 done, 0 failed"]


def test_run_study_defaults_and_refusals(tmp_path, capsys, monkeypatch):
    from tdsmc.studies.runner import StudyDiskFull
    from tdsmc.studies.store import StoreWriteError

    s = tmp_path / "s.toml"
    s.write_text(tiny(samples=1))
    (tmp_path / "file").write_text("")
    with pytest.raises(StudyError, match="is an existing file"):
        run_study(load_study(s), tmp_path / "file", workers=1)  # a Study object, a bad --out
    summary = run_study(s, tmp_path / "st", workers=1)  # progress by default
    assert "study: 2 runs planned" in capsys.readouterr().err
    assert 0 < summary.wall_time_s < 600
    out = tmp_path / "full" / "st"

    def full(self, *a, **k):
        raise StoreWriteError(28, "the disk is full", str(self.path))

    monkeypatch.setattr(Store, "initialise", full)
    before = tree(tmp_path)
    with pytest.raises(StudyDiskFull, match="writing the study store failed: the disk is full"):
        run_study(s, out, workers=1, progress=False)
    assert tree(tmp_path) == before  # nothing stored: no store, no lock, no folder left
