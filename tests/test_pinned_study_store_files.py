"""Pinned behaviour of the study store's file (issue 19, item 9): the header a store is known
by (its SQLite application id, which stores of earlier versions carry too), files that are not
SQLite refused and left byte for byte as they were (a file too short for a header included:
SQLite would take it for an empty database and write into it), and the funnel's exit time in a
result row against a hand-made error and funnel.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from _study_texts import tiny
from tdsmc.studies import make_plan, parse_study
from tdsmc.studies.store import Store, StoreDamaged, result_row


def test_a_new_store_carries_the_tdsS_application_id(tmp_path):
    study = parse_study(tiny(samples=1))
    with Store(tmp_path / "st") as st:
        st.initialise(study, make_plan(study), "x")
    head = (tmp_path / "st" / "study.db").read_bytes()[:100]
    assert head.startswith(b"SQLite format 3\x00")
    # offset 68 of the SQLite header: the application id, "tdsS" (0x74647353), the id every
    # store written by tdsmc carries (docs/reliability.md): a store of an earlier version reads
    assert head[68:72] == b"tdsS"


@pytest.mark.parametrize("size", [1, 50, 99, 100, 4096])
def test_a_file_that_is_not_sqlite_is_refused_and_left_as_it_was(tmp_path, size):
    d = tmp_path / "st"
    d.mkdir()
    data = bytes((7 * i + 3) % 256 for i in range(size))
    (d / "study.db").write_bytes(data)
    with pytest.raises(StoreDamaged, match=r"is not a tdsmc study store, or is damaged \(not an "
                       r"SQLite database\)"):  # fmt: skip
        Store(d)
    with pytest.raises(StoreDamaged, match=r"\(not an SQLite database\)"):
        Store(d, create=False)
    assert (d / "study.db").read_bytes() == data
    assert sorted(p.name for p in d.iterdir()) == ["study.db"]  # no -wal, no -shm


def test_a_sqlite_header_cut_short_is_refused(tmp_path):
    d = tmp_path / "st"
    Store(d).close()
    data = (d / "study.db").read_bytes()[:99]  # the magic, but not a whole header
    for p in d.iterdir():
        p.unlink()
    (d / "study.db").write_bytes(data)
    with pytest.raises(StoreDamaged, match=r"\(not an SQLite database\)"):
        Store(d)
    assert (d / "study.db").read_bytes() == data


def test_the_funnel_exit_time_of_a_row_is_the_first_sample_outside_the_funnel():
    sc = make_plan(parse_study(tiny(samples=1, controllers=("ppc",)))).scenarios[0]
    n = 6
    t = np.arange(n) * 0.01
    q_ref = np.zeros((n, 3))
    q = np.zeros((n, 3))
    rho = np.full((n, 3), 0.1)
    q[4, 0] = 0.1  # joint 1 reaches its funnel at t = 0.04 (|e| >= rho)
    q[2, 2] = -0.2  # joint 3 leaves it at t = 0.02: the row's value, the earliest
    q[1, 1] = 0.0999  # joint 2 stays inside
    res = SimpleNamespace(t=t, q=q, q_ref=q_ref, tau_cmd=np.zeros((n, 3)),
                          tau_demand=np.zeros((n, 3)),
                          tau_applied=np.zeros((n, 3)), status="ok", message=None, t_stop=0.05,
                          wall_time_s=0.5, internals={"rho": rho}, scenario=sc)  # fmt: skip
    assert result_row(res, 3, sc)["funnel_exit_time_s"] == 0.02
    q[2, 2] = 0.0
    assert result_row(res, 3, sc)["funnel_exit_time_s"] == 0.04
    q[4, 0] = 0.0
    assert result_row(res, 3, sc)["funnel_exit_time_s"] is None  # never left it
    res.internals = {"rho": rho[:, :2]}  # a funnel of another shape: not this run's
    q[2, 2] = -0.2
    assert result_row(res, 3, sc)["funnel_exit_time_s"] is None
    res.internals = None
    row = result_row(res, 3, sc)
    assert row["funnel_exit_time_s"] is None and row["wall_time_s"] == 0.5
    assert not math.isnan(row["rmse_3"])


def test_a_store_of_an_older_version_without_the_funnel_column_takes_rows(tmp_path):
    import sqlite3

    study = parse_study(tiny(samples=1))
    with Store(tmp_path / "st") as st:
        st.initialise(study, make_plan(study), "0.9")
    with sqlite3.connect(tmp_path / "st" / "study.db") as con:  # as written before the column
        con.execute("ALTER TABLE results DROP COLUMN funnel_exit_time_s")
    with Store(tmp_path / "st", create=False) as st:
        assert st.insert_result("c00000-proposed", {"status": "ok", "rmse_1": 0.25,
                                                    "funnel_exit_time_s": 0.5})  # fmt: skip
        assert st.result("c00000-proposed")["funnel_exit_time_s"] is None
        assert st.result("c00000-proposed")["rmse_1"] == 0.25
        cols, rows = st.rows()
        assert rows[0][cols.index("funnel_exit_time_s")] is None
    with Store(tmp_path / "new") as st:  # the current store keeps the value
        st.initialise(study, make_plan(study), "1.0")
        st.insert_result("c00000-proposed", {"status": "ok", "funnel_exit_time_s": 0.5})
        assert st.result("c00000-proposed")["funnel_exit_time_s"] == 0.5


def test_a_lock_not_taken_created_nothing(tmp_path):
    from tdsmc.studies.store import StudyLock, StudyLocked

    first = StudyLock(tmp_path)
    assert first.created is False and first.fd is None  # not acquired: it created no file
    first.acquire()
    second = StudyLock(tmp_path)
    with pytest.raises(StudyLocked):
        second.acquire()
    assert second.created is False and second.fd is None
    second.release(discard=True)  # refused: nothing of its own to delete
    assert (tmp_path / "study.db.lock").exists()
    first.release(discard=True)
    assert not (tmp_path / "study.db.lock").exists()


def test_same_file_is_the_file_at_the_path_not_a_link_to_it(tmp_path):
    import os

    from tdsmc.studies.store import _same_file

    p = tmp_path / "study.db.lock"
    p.write_text("")
    fd = os.open(p, os.O_RDWR)
    try:
        assert _same_file(fd, p)
        os.rename(p, tmp_path / "moved")
        os.symlink(tmp_path / "moved", p)  # the path now a link to the locked file: replaced
        assert not _same_file(fd, p)
        p.unlink()
        assert not _same_file(fd, p)  # deleted
        p.write_text("")  # another file at the path
        assert not _same_file(fd, p)
    finally:
        os.close(fd)
