"""Fuzz the study store and the output paths (issue 19).

* The store: a valid ``study.db`` truncated anywhere, with bytes overwritten anywhere, replaced by
  random bytes, or another program's SQLite database (random table names). Opening and reading
  it (:class:`tdsmc.studies.store.Store`, the export) either works or raises our own
  :class:`~tdsmc.studies.StudyError` naming the file; never a ``sqlite3`` error; a file that was
  refused is left byte for byte as it was.
* Output paths: a path built from real folders, files, links to folders, to files and to
  nothing, read-only folders (a read-only tmpfs where one can be mounted) and a full disk (a
  small tmpfs). The checks of every kind of output (run folder, study folder, file) never
  create anything; when they accept a path, writing a run there touches nothing outside it.

Bounded in CI by the hypothesis profile of tests/conftest.py.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _helpers import fill_disk, tmpfs
from tdsmc.io import (
    RunDir,
    atomic_write_text,
    output_dir_problems,
    output_file_problems,
    study_dir_problems,
)
from tdsmc.studies import StudyError, run_study
from tdsmc.studies.export import export_csv
from tdsmc.studies.store import Store

STUDY = """\
[study]
controllers = ["pdg", "ctc"]
samples = 3
[overrides]
"time.duration_s" = 0.2
"metrics.rmse_window_s" = [0.0, 0.2]
[[factor]]
path = "uncertainty.inertia_scale"
distribution = "uniform"
low = 0.7
high = 1.0
"""

SETTINGS = settings(deadline=None, suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module")
def good_db(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzzstore")
    (d / "s.toml").write_text(STUDY)
    run_study(d / "s.toml", d / "st", workers=1, progress=False)
    with sqlite3.connect(d / "st" / "study.db") as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return d / "st" / "study.db"  # a path: hypothesis would print the bytes of a failure


edits = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("overwrite"), st.floats(0, 1), st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("random"), st.binary(min_size=0, max_size=20000)),
    st.tuples(st.just("foreign"), st.lists(st.sampled_from(
        ["study", "planned", "results", "notes", "data", "x"]), min_size=1, max_size=3,
        unique=True)),
)  # fmt: skip


def _make(data: bytes, edit, db: Path) -> None:
    kind = edit[0]
    if kind == "truncate":
        db.write_bytes(data[: int(edit[1] * len(data))])
    elif kind == "overwrite":
        at = int(edit[1] * (len(data) - 1))
        db.write_bytes(data[:at] + edit[2] + data[at + len(edit[2]):])
    elif kind == "random":
        db.write_bytes(edit[1])
    else:
        con = sqlite3.connect(db)
        for t in edit[1]:
            con.execute(f"CREATE TABLE {t} (a, b)")
        con.commit()
        con.close()


@SETTINGS
@given(edit=edits)
def test_any_damaged_or_foreign_store_is_read_or_refused_cleanly(tmp_path_factory, good_db,
                                                                  edit):  # fmt: skip
    d = tmp_path_factory.mktemp("st")
    db = d / "study.db"
    _make(good_db.read_bytes(), edit, db)
    before = db.read_bytes()
    try:
        n = export_csv(d, d / "x.csv")
        with Store(d, create=False) as s:
            s.rows()
    except StudyError as exc:  # StoreDamaged, or "holds no study"
        assert str(db) in str(exc) or str(d) in str(exc), str(exc)
        assert db.read_bytes() == before, "a refused file was changed"
    else:
        assert n >= 0
    finally:
        shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------------------------ output paths

PIECES = ["dir", "file", "link-dir", "link-file", "dangling", "new"]


def _build(root: Path, pieces: list[str]) -> Path:
    """A path below ``root`` whose components are the given kinds (created as it goes)."""
    cur = root
    for i, kind in enumerate(pieces):
        nxt = cur / f"p{i}-{kind}"
        if not cur.is_dir() or os.path.islink(cur) and not cur.exists():
            return nxt  # below a file or a dangling link: the rest cannot exist
        if kind == "dir":
            nxt.mkdir(exist_ok=True)
        elif kind == "file":
            nxt.write_text("mine\n")
        elif kind == "link-dir":
            target = root / f"t{i}"
            target.mkdir(exist_ok=True)
            nxt.symlink_to(target)
        elif kind == "link-file":
            (root / f"f{i}").write_text("mine\n")
            nxt.symlink_to(root / f"f{i}")
        elif kind == "dangling":
            nxt.symlink_to(root / "nowhere" / f"d{i}")
        cur = nxt
    return cur


def _tree(root: Path) -> set[str]:
    out = set()
    for dirpath, dirs, files in os.walk(root):
        for n in dirs + files:
            out.add(os.path.relpath(os.path.join(dirpath, n), root))
    return out


@SETTINGS
@given(pieces=st.lists(st.sampled_from(PIECES), min_size=1, max_size=4))
def test_output_path_checks_create_nothing_and_runs_stay_inside(tmp_path_factory, pieces):
    root = tmp_path_factory.mktemp("paths")
    out = _build(root, pieces)
    before = _tree(root)
    dir_problems = output_dir_problems(out)
    study_problems = study_dir_problems(out)
    file_problems = output_file_problems(out)
    assert _tree(root) == before, "a check created something"
    assert not (root / "nowhere").exists()
    prefixes = [Path(*out.parts[: i + 1]) for i in range(len(out.parts))]
    dangling = any(os.path.islink(q) and not os.path.exists(q) for q in prefixes)
    if dangling or os.path.islink(out):  # the rule: no dangling link, no link as the output
        assert dir_problems and study_problems and file_problems, (pieces, dir_problems)
    for p in dir_problems + study_problems + file_problems:
        assert "\n" not in p and p.startswith("--out: "), p
    if not dir_problems:
        with RunDir(out, command="fuzz") as rd:
            atomic_write_text(rd.path / "a.txt", "x")
        real = Path(os.path.realpath(out))
        assert (real / "a.txt").is_file()
        outside = {p for p in _tree(root) - before
                   if not (root / p).resolve().is_relative_to(real)}  # fmt: skip
        parents = {os.path.relpath(q, root) for q in [real, *real.parents]
                   if q.is_relative_to(root)}  # mkdir -p of the named path's own parents
        assert outside <= parents, outside
    shutil.rmtree(root, ignore_errors=True)


def test_read_only_and_full_disks(tmp_path):
    with tmpfs(tmp_path / "ro", "64k", read_only=True) as ro:
        for check in (output_dir_problems, study_dir_problems, output_file_problems):
            problems = check(ro / "new" / "x")
            assert problems and "is not writable" in problems[0], problems
        assert "is not writable" in study_dir_problems(ro)[0]
    with tmpfs(tmp_path / "full", "256k") as full:
        fill_disk(full)
        assert output_dir_problems(full / "run") == []  # room is only known by writing
        with pytest.raises(OSError) as ei, RunDir(full / "run", command="fuzz") as rd:
            atomic_write_text(rd.path / "big.txt", "x" * 1_000_000)
        assert ei.value.errno == 28 and str(full) in str(ei.value.filename), ei.value
        assert sorted(p.name for p in full.iterdir()) == ["filler"]  # the staging folder went
