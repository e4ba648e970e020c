"""Pinned behaviour of tdsmc.io (issue 19, item 9): tests that notice wrong code.

Atomic writes (mode, no temp file left, the failing file named), strict JSON (where a
non-finite value is), the output-path rules on both sides of each boundary (a link as the
last component or dangling anywhere, the file-system root, a file in the way, a folder that
is not writable, foreign files and the "and N more" list), the run folder's manifest, the
atomic exchange and the stale-sibling clean-up. The file system is real (tmp_path); the
permission checks are driven through ``os.access`` (the tests may run as root).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdsmc import io as tio
from tdsmc.io import (
    OutputPathError,
    RunDir,
    RunDirError,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    dumps_strict,
    link_problems,
    loads_strict,
    output_dir_problems,
    output_file_problems,
    study_dir_problems,
    verify_run_dir,
)


@pytest.fixture
def no_write(monkeypatch):
    """``os.access`` says the given folders are not writable (root writes anywhere)."""
    denied: set[str] = set()
    real = os.access

    def access(path, mode, *a, **kw):
        if str(path) in denied and mode & os.W_OK:
            return False
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(os, "access", access)
    return denied


# ------------------------------------------------------------------------------- atomic writes


def test_atomic_write_mode_parents_and_no_temp_left(tmp_path):
    p = tmp_path / "a" / "b" / "f.bin"
    assert atomic_write_bytes(p, b"xyz") == p
    assert p.read_bytes() == b"xyz"
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~tio._UMASK
    assert sorted(x.name for x in p.parent.iterdir()) == ["f.bin"]
    atomic_write_text(p, "é")
    assert p.read_bytes() == "é".encode()
    atomic_write_json(tmp_path / "j.json", {"a": [1, 2]})
    assert (tmp_path / "j.json").read_text() == '{\n  "a": [\n    1,\n    2\n  ]\n}\n'
    mask = os.umask(0)
    os.umask(mask)
    assert tio._UMASK == tio._read_umask() == mask


def test_a_failed_write_names_the_file_and_leaves_no_temp(tmp_path, monkeypatch):
    p = tmp_path / "f.bin"

    def fail(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError) as ei:
        atomic_write_bytes(p, b"x")
    assert ei.value.errno == 28 and ei.value.filename == str(p)
    assert list(tmp_path.iterdir()) == []

    def fail_named(fd):
        raise OSError(5, "I/O error", "/some/where")

    monkeypatch.setattr(os, "fsync", fail_named)
    with pytest.raises(OSError) as ei:
        atomic_write_bytes(p, b"x")
    assert ei.value.filename == "/some/where"  # already named: kept
    monkeypatch.setattr(os, "fsync", lambda fd: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(p, b"x")
    assert list(tmp_path.iterdir()) == []


def test_strict_json_names_where_a_non_finite_value_is():
    with pytest.raises(ValueError, match=r"^\$\.a\[1\]\.b: got nan; expected a finite number"):
        dumps_strict({"a": [1, {"b": math.nan}]})
    with pytest.raises(ValueError, match=r"^\$\[0\]\[2\]: got inf"):
        dumps_strict([np.array([1.0, 2.0, np.inf])])
    with pytest.raises(TypeError, match=r"^\$\.x: not JSON serialisable: object"):
        dumps_strict({"x": object()})
    assert dumps_strict({"a": (1, 2.5), 3: Path("p"), "n": np.int32(4), "z": None, "t": True},
                        indent=None) == '{"a": [1, 2.5], "3": "p", "n": 4, "z": null, "t": true}'  # fmt: skip
    assert dumps_strict([1]) == "[\n  1\n]"
    for bad in ("NaN", "[Infinity]", '{"a": -Infinity}'):
        with pytest.raises(ValueError, match="not strict JSON"):
            loads_strict(bad)
    assert loads_strict('{"a": 1e308}') == {"a": 1e308}


def test_atomic_savefig_format_from_the_suffix(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(1, 1))
    tio.atomic_savefig(fig, tmp_path / "f.png", dpi=20)
    tio.atomic_savefig(fig, tmp_path / "f.svg")
    plt.close(fig)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (tmp_path / "f.svg").read_bytes()[:400]


def test_versions_name_every_dependency():
    v = tio.versions()
    for k in ("python", "platform", "machine", "processor", "cpu_count", "tdsmc", "numpy",
              "scipy", "numba", "mujoco", "matplotlib", "pydantic"):  # fmt: skip
        assert isinstance(v[k], str) and v[k], k
    assert v["python"] == sys.version.split()[0] and v["cpu_count"] == str(os.cpu_count())
    assert v["numpy"] == np.__version__


# --------------------------------------------------------------------------------- links


def test_link_problems_dangling_anywhere_and_a_link_last(tmp_path, monkeypatch):
    real = tmp_path / "real"
    real.mkdir()
    os.symlink(real, tmp_path / "to_real")
    os.symlink(tmp_path / "none" / "deep", tmp_path / "dang")
    assert link_problems(tmp_path / "to_real" / "x") == []  # followed before the last component
    assert link_problems(tmp_path / "plain" / "x") == []
    last = link_problems(tmp_path / "to_real", "--csv")
    assert len(last) == 1 and last[0].startswith(f"--csv: {str(tmp_path / 'to_real')!r} is a "
                                                  f"symbolic link (to {str(real)!r})")  # fmt: skip
    d = link_problems(tmp_path / "dang")
    assert d == [f"--out: {str(tmp_path / 'dang')!r} is a symbolic link to "
                 f"{str(tmp_path / 'none' / 'deep')!r}, which does not exist; refusing to follow it "
                 "(that would create its target); expected a path of real folders, or the "
                 "link's target made first"]  # fmt: skip
    deep = link_problems(tmp_path / "dang" / "x" / "y")
    assert deep[0].startswith(f"--out: {str(tmp_path / 'dang' / 'x' / 'y')!r}: "
                              f"{str(tmp_path / 'dang')!r} is a symbolic link")  # fmt: skip
    assert not (tmp_path / "none").exists()
    monkeypatch.chdir(tmp_path)
    assert link_problems("dang")[0].startswith("--out: 'dang' is a symbolic link")
    assert link_problems("real") == [] and link_problems("to_real/x") == []


def test_as_path_is_absolute_and_refuses_empty(tmp_path, monkeypatch):
    with pytest.raises(OutputPathError, match="^--x: got ''; expected a path$"):
        tio._as_path("", "--x")
    with pytest.raises(OutputPathError):
        tio._as_path(None, "--x")
    monkeypatch.chdir(tmp_path)
    assert tio._as_path("a/b", "--x") == tmp_path.resolve() / "a" / "b"


# --------------------------------------------------------------------------- output folders


def test_creatable_paths(tmp_path, no_write):
    assert output_dir_problems(tmp_path / "a" / "b" / "c") == []
    (tmp_path / "f").write_text("")
    msg = output_dir_problems(tmp_path / "f" / "x" / "y")
    assert msg == [f"--out: {str(tmp_path / 'f' / 'x' / 'y')!r} cannot be created: "
                   f"{str(tmp_path / 'f')!r} is a file, not a directory"]  # fmt: skip
    no_write.add(str(tmp_path))
    msg = output_dir_problems(tmp_path / "a" / "b")
    assert msg == [f"--out: {str(tmp_path / 'a' / 'b')!r} cannot be created: directory "
                   f"{str(tmp_path)!r} is not writable"]  # fmt: skip
    assert tio._nearest_existing(tmp_path / "a" / "b") == tmp_path
    assert tio._nearest_existing(tmp_path) == tmp_path


def test_output_dir_rules(tmp_path, no_write):
    assert output_dir_problems("/") == ["--out: got '/'; expected a folder below the "
                                        "filesystem root"]  # fmt: skip
    (tmp_path / "file").write_text("")
    assert output_dir_problems(tmp_path / "file") == [
        f"--out: {str(tmp_path / 'file')!r} is an existing file; expected a folder (new or "
        "holding a run)"]  # fmt: skip
    d = tmp_path / "d"
    d.mkdir()
    assert output_dir_problems(d) == []
    for i in range(5):
        (d / f"f{i}").write_text("")
    msg = output_dir_problems(d)
    assert len(msg) == 1 and "(f0, f1, f2, f3, f4)" in msg[0] and "more" not in msg[0]
    (d / "f5").write_text("")
    assert "(f0, f1, f2, f3, f4 and 1 more)" in output_dir_problems(d)[0]
    no_write.add(str(tmp_path))
    msg = output_dir_problems(d)
    assert msg[0] == (f"--out: {str(d)!r} cannot be replaced: its parent {str(tmp_path)!r} is "
                      "not writable") and len(msg) == 2  # fmt: skip
    with pytest.raises(OutputPathError, match="cannot be replaced"):
        check_output_dir(d)
    no_write.clear()
    assert check_output_dir(tmp_path / "new") == tmp_path / "new"


def test_foreign_files_of_a_run_folder(tmp_path):
    d = tmp_path / "run"
    (d / "figures").mkdir(parents=True)
    for f in ("result.npz", "metrics.json", "overview.png", "scenario.toml", "run.json",
              "report.html", "summary.json", "figures/f.png", "tables.csv"):  # fmt: skip
        (d / f).write_text("")
    assert tio._foreign_files(d) == ["tables.csv"]  # a pre-manifest run: its files only
    (d / "manifest.json").write_text(json.dumps({"format": "tdsmc-run", "files": [
        {"path": "result.npz"}, {"path": "figures/f.png"}]}))  # fmt: skip
    assert tio._foreign_files(d) == ["metrics.json", "overview.png", "report.html", "run.json",
                                     "scenario.toml", "summary.json", "tables.csv"]  # fmt: skip
    (d / "manifest.json").write_text(json.dumps({"format": "other", "files": []}))
    assert tio._foreign_files(d) == ["manifest.json", "tables.csv"]
    (d / "manifest.json").write_text("NaN")
    assert tio._foreign_files(d) == ["manifest.json", "tables.csv"]
    assert tio._run_dir_files(d)[:2] == ["figures/f.png", "manifest.json"]


def test_study_dir_rules(tmp_path, no_write):
    assert study_dir_problems(tmp_path / "new" / "st") == []
    assert study_dir_problems("/") == ["--out: got '/'; expected a folder below the filesystem "
                                       "root"]  # fmt: skip
    (tmp_path / "file").write_text("")
    assert study_dir_problems(tmp_path / "file")[0].endswith(
        "is an existing file; expected a folder (new, or holding a study to resume)")
    d = tmp_path / "st"
    d.mkdir()
    (d / "notes.txt").write_text("")  # a study folder may hold other files
    assert study_dir_problems(d) == []
    (d / "study.db").mkdir()
    assert "is not a regular file (a link, a folder)" in study_dir_problems(d)[0]
    (d / "study.db").rmdir()
    os.symlink(tmp_path / "file", d / "study.db")
    assert "is not a regular file" in study_dir_problems(d)[0]
    (d / "study.db").unlink()
    (d / "study.db").write_text("")
    assert study_dir_problems(d) == []
    no_write.add(str(d))
    assert study_dir_problems(d, "--o") == [f"--o: {str(d)!r} is not writable"]
    os.symlink(tmp_path / "gone", tmp_path / "dang")
    assert "does not exist" in study_dir_problems(tmp_path / "dang")[0]
    assert study_dir_problems("") == ["--out: got ''; expected a path"]


def test_output_file_rules(tmp_path, no_write):
    assert output_file_problems(tmp_path / "a" / "x.csv") == []
    assert output_file_problems(tmp_path, "--csv") == [f"--csv: {str(tmp_path)!r} is a folder; "
                                                        "expected a file path"]  # fmt: skip
    f = tmp_path / "x.csv"
    f.write_text("")
    assert output_file_problems(f) == []
    assert check_output_file(f) == f
    no_write.add(str(tmp_path))
    assert output_file_problems(f) == [f"--out: {str(f)!r} cannot be replaced: "
                                       f"{str(tmp_path)!r} is not writable"]  # fmt: skip
    with pytest.raises(OutputPathError, match="cannot be replaced"):
        check_output_file(f)
    assert "is not writable" in output_file_problems(tmp_path / "new.csv")[0]
    assert output_file_problems("") == ["--out: got ''; expected a path"]


# ------------------------------------------------------------------------------ run folders


def test_sha256_of_a_file_in_chunks(tmp_path):
    p = tmp_path / "big"
    data = os.urandom((1 << 20) + 17)
    p.write_bytes(data)
    assert tio._sha256(p) == hashlib.sha256(data).hexdigest()
    (tmp_path / "empty").write_bytes(b"")
    assert tio._sha256(tmp_path / "empty") == hashlib.sha256(b"").hexdigest()


def test_exchange_swaps_two_folders(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "in_a").write_text("")
    (b / "in_b").write_text("")
    if not sys.platform.startswith("linux"):  # pragma: no cover
        assert tio._exchange(a, b) is False
        return
    assert tio._exchange(a, b) is True  # renameat2(RENAME_EXCHANGE): Linux >= 3.15
    assert [p.name for p in a.iterdir()] == ["in_b"] and [p.name for p in b.iterdir()] == ["in_a"]
    with pytest.raises(OSError) as ei:
        tio._exchange(a, tmp_path / "missing")
    assert ei.value.filename == str(tmp_path / "missing")


def test_pid_alive(monkeypatch):
    assert tio._pid_alive(os.getpid())
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    assert not tio._pid_alive(p.pid)

    def denied(pid, sig):
        raise PermissionError

    monkeypatch.setattr(os, "kill", denied)
    assert tio._pid_alive(1)


def _run(dest, files, **kw):
    with RunDir(dest, command="test", **kw) as rd:
        assert rd.path == dest.parent / f".{dest.name}.partial-{os.getpid()}" and rd.path.is_dir()
        for name, text in files.items():
            (rd.path / name).parent.mkdir(parents=True, exist_ok=True)
            (rd.path / name).write_text(text)
    return rd


def test_run_dir_manifest_contents(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["tdsmc", "simulate", "--out", "a b"])
    rd = _run(tmp_path / "out", {"b.txt": "two", "a/x.txt": "one"}, seed=7, extra={"k": 1})
    m = loads_strict((tmp_path / "out" / "manifest.json").read_text())
    assert m == rd.manifest
    assert (m["format"], m["manifest_version"], m["complete"], m["command"], m["seed"], m["k"]) == (
        "tdsmc-run", 1, True, "test", 7, 1)  # fmt: skip
    assert m["command_line"] == "tdsmc simulate --out 'a b'"
    assert m["files"] == [
        {"path": "a/x.txt", "size": 3, "sha256": hashlib.sha256(b"one").hexdigest()},
        {"path": "b.txt", "size": 3, "sha256": hashlib.sha256(b"two").hexdigest()}]  # fmt: skip
    assert list(m)[-1] == "files" and m["versions"] == tio.versions()
    assert verify_run_dir(tmp_path / "out") == m


def test_run_dir_an_earlier_partial_of_our_pid_is_replaced(tmp_path):
    stale = tmp_path / f".out.partial-{os.getpid()}"
    stale.mkdir()
    (stale / "old.txt").write_text("")
    _run(tmp_path / "out", {"a.txt": "1"})
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.txt", "manifest.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_stale_siblings_only_of_dead_processes_and_of_this_folder(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    keep = [f".out.partial-{os.getpid() + 0}x", f".out.old-{os.getppid()}", ".other.partial-1",
            f".out.partial-{os.getppid()}", f".out.weird-{p.pid}", "out.partial-1"]  # fmt: skip
    for k in keep:
        (tmp_path / k).mkdir()
    for gone in (f".out.partial-{p.pid}", f".out.old-{p.pid}"):
        (tmp_path / gone).mkdir()
    _run(tmp_path / "out", {"a.txt": "1"})
    assert sorted(x.name for x in tmp_path.iterdir()) == sorted(keep + ["out"])


def test_swap_refuses_a_destination_changed_while_running(tmp_path):
    dest = tmp_path / "out"
    _run(dest, {"a.txt": "1"})
    with pytest.raises(OutputPathError) as ei, RunDir(dest, command="test") as rd:
        (rd.path / "b.txt").write_text("2")
        (dest / "mine.txt").write_text("precious")  # the user adds a file meanwhile
    assert f"the new run is complete in {str(rd.path)!r}" in str(ei.value)
    assert (dest / "mine.txt").read_text() == "precious" and (rd.path / "b.txt").exists()


def test_verify_run_dir_refusals(tmp_path):
    with pytest.raises(RunDirError, match="not a folder"):
        verify_run_dir(tmp_path / "none")
    d = tmp_path / "d"
    d.mkdir()
    (d / "manifest.json").write_text("{bad")
    with pytest.raises(RunDirError, match="unreadable"):
        verify_run_dir(d)
    (d / "manifest.json").write_text(json.dumps({"format": "x"}))
    with pytest.raises(RunDirError, match="not a tdsmc run manifest"):
        verify_run_dir(d)
    (d / "manifest.json").write_text(json.dumps([1]))
    with pytest.raises(RunDirError, match="not a tdsmc run manifest"):
        verify_run_dir(d)
    (d / "manifest.json").write_text(json.dumps({"format": "tdsmc-run", "complete": 1,
                                                 "files": []}))  # fmt: skip
    with pytest.raises(RunDirError) as ei:
        verify_run_dir(d)
    assert ei.value.problems == [f"{str(d)!r}: manifest does not mark the run complete"]
    (d / "manifest.json").write_text(json.dumps({"format": "tdsmc-run", "complete": True}))
    assert verify_run_dir(d)["complete"] is True


def test_a_previous_run_that_cannot_be_deleted_does_not_fail_the_new_one(tmp_path, monkeypatch):
    """The new run is in place once swapped; removing the previous one is best effort (an
    undeletable file in it must not turn a complete run into an error)."""
    dest = tmp_path / "out"
    _run(dest, {"a.txt": "1"})
    real = tio.shutil.rmtree

    def rmtree(path, ignore_errors=False, **kw):
        if not ignore_errors:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, ignore_errors=True, **kw)

    monkeypatch.setattr(tio.shutil, "rmtree", rmtree)
    _run(dest, {"b.txt": "2"})
    assert sorted(p.name for p in dest.iterdir()) == ["b.txt", "manifest.json"]
    verify_run_dir(dest)
