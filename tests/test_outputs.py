"""Outputs: strict JSON, one run per folder (build beside, manifest last, swap), kills at any
moment leave the old run, the new run or a visibly incomplete sibling."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tdsmc import Scenario
from tdsmc import io as tio
from tdsmc.io import RunDir, RunDirError, atomic_write_json, loads_strict, verify_run_dir

SRC = Path(__file__).resolve().parents[1] / "src"


def _strict_load(path: Path):
    return loads_strict(path.read_text(encoding="utf-8"))


def _short(tmp_path, name="short.toml", **overrides) -> Path:
    sc = Scenario().with_overrides(
        {"time.duration_s": 0.5, "metrics.rmse_window_s": [0.2, 0.5], **overrides}
    )
    p = tmp_path / name
    p.write_text(sc.to_toml())
    return p


# ------------------------------------------------------------------------------ strict JSON


@pytest.mark.parametrize(
    "bad", [math.nan, math.inf, -math.inf, np.float64("nan"), np.array([1.0, np.inf])]
)
def test_json_writer_refuses_non_finite(tmp_path, bad):
    with pytest.raises(ValueError, match=r"\$\.x\.y.*expected a finite number"):
        atomic_write_json(tmp_path / "a.json", {"x": {"y": bad}})
    assert not (tmp_path / "a.json").exists()
    assert list(tmp_path.iterdir()) == [], "no temp file left"


def test_json_writer_converts_numpy_and_loads_strictly(tmp_path):
    obj = {"a": np.arange(3), "b": np.float32(0.5), "c": np.int64(7), "d": np.bool_(True),
           "e": None, "f": (1, 2), "g": Path("x/y")}  # fmt: skip
    atomic_write_json(tmp_path / "a.json", obj)
    assert _strict_load(tmp_path / "a.json") == {
        "a": [0, 1, 2], "b": 0.5, "c": 7, "d": True, "e": None, "f": [1, 2], "g": "x/y"
    }  # fmt: skip


@pytest.mark.parametrize("text", ["NaN", "[Infinity]", '{"a": -Infinity}'])
def test_strict_loader_rejects_non_standard_constants(text):
    json.loads(text)  # Python's default parser accepts them ...
    with pytest.raises(ValueError, match="not strict JSON"):
        loads_strict(text)  # ... a strict one does not


def _cli(args, **kw):
    env = {**os.environ, "PYTHONPATH": str(SRC), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "tdsmc", *args], env=env, capture_output=True, text=True, **kw
    )


def test_every_json_of_simulate_is_strict(tmp_path):
    from typer.testing import CliRunner

    from tdsmc.cli import app

    runner = CliRunner()
    ok = _short(tmp_path)
    # a run that diverges at about 1.1 s: its metrics over [0.5, 1.5] s partly do not exist
    div = _short(tmp_path, "div.toml", **{"time.duration_s": 1.5, "metrics.rmse_window_s": [1.2, 1.5],
                                          "divergence.max_abs_q_rad": 0.2})  # fmt: skip
    for sc, code in ((ok, 0), (div, 1)):
        out = tmp_path / sc.stem
        r = runner.invoke(app, ["simulate", "-c", "ctc", "-s", str(sc), "-o", str(out)])
        assert r.exit_code == code, r.output
        files = sorted(out.rglob("*.json"))
        assert [f.name for f in files] == ["manifest.json", "metrics.json", "run.json"]
        for f in files:
            _strict_load(f)
        with np.load(out / "result.npz") as z:
            loads_strict(str(z["meta"]))
    m = _strict_load(tmp_path / "div" / "metrics.json")
    assert m["status"] == "diverged" and m["rmse"] == [None, None, None]  # window never reached


def test_every_json_of_reproduce_is_strict(tmp_path):
    from tdsmc.report import reproduce

    out = tmp_path / "rep"
    summary = reproduce(
        str(_short(tmp_path)), out, plants=("closed-form",), progress=False, workers=1
    )
    files = sorted(p.name for p in out.rglob("*.json"))
    assert files == ["manifest.json", "run.json", "summary.json"]
    for f in out.rglob("*.json"):
        _strict_load(f)
    assert json.loads(tio.dumps_strict(summary)) == _strict_load(out / "summary.json")
    manifest = verify_run_dir(out)
    names = {f["path"] for f in manifest["files"]}
    assert {"report.html", "summary.json", "run.json", "scenario.toml"} <= names
    assert any(n.startswith("figures/") for n in names) and any(
        n.startswith("tables/") for n in names
    )
    assert manifest["command"] == "reproduce" and manifest["complete"] is True
    assert manifest["seed"] == 0 and "numpy" in manifest["versions"]


# ------------------------------------------------------------------------------ run folders


def _make_run(dest, content: dict[str, str], **kw) -> dict:
    with RunDir(dest, command="test", seed=1, **kw) as rd:
        for name, text in content.items():
            p = rd.path / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
    return rd.manifest


def test_run_dir_builds_beside_and_swaps(tmp_path):
    dest = tmp_path / "out"
    m1 = _make_run(dest, {"a.txt": "one", "sub/b.txt": "two"})
    assert verify_run_dir(dest) == m1
    assert [f["path"] for f in m1["files"]] == ["a.txt", "sub/b.txt"]
    m2 = _make_run(dest, {"c.txt": "three"})
    assert verify_run_dir(dest) == m2
    assert sorted(p.name for p in dest.iterdir()) == ["c.txt", "manifest.json"], "old run gone"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"], "no sibling left"


def test_run_dir_without_atomic_exchange(tmp_path, monkeypatch):
    monkeypatch.setattr(tio, "_exchange", lambda a, b: False)
    dest = tmp_path / "out"
    _make_run(dest, {"a.txt": "one"})
    m2 = _make_run(dest, {"b.txt": "two"})
    assert verify_run_dir(dest) == m2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_run_dir_exception_leaves_old_run_untouched(tmp_path):
    dest = tmp_path / "out"
    m1 = _make_run(dest, {"a.txt": "one"})
    with pytest.raises(RuntimeError), RunDir(dest, command="test") as rd:
        (rd.path / "half.txt").write_text("x")
        raise RuntimeError("simulation failed")
    assert verify_run_dir(dest) == m1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_run_dir_refuses_foreign_files(tmp_path):
    dest = tmp_path / "mine"
    dest.mkdir()
    (dest / "thesis.tex").write_text("precious")
    with pytest.raises(tio.OutputPathError, match="thesis.tex.*refusing to delete"):
        RunDir(dest, command="test")
    # a run folder the user added a file to is not a pure run either
    run = tmp_path / "run"
    _make_run(run, {"a.txt": "one"})
    (run / "my_notes.txt").write_text("precious")
    with pytest.raises(tio.OutputPathError, match="my_notes.txt"):
        RunDir(run, command="test")
    assert (dest / "thesis.tex").read_text() == "precious"
    assert (run / "my_notes.txt").read_text() == "precious"


def test_run_dir_accepts_empty_folder_and_pre_manifest_run(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    _make_run(empty, {"a.txt": "1"})
    verify_run_dir(empty)
    legacy = tmp_path / "legacy"  # a report written before manifests existed
    (legacy / "figures").mkdir(parents=True)
    for f in ("report.html", "summary.json", "run.json", "figures/figure09_rmse.png"):
        (legacy / f).write_text("old")
    _make_run(legacy, {"report.html": "new"})
    verify_run_dir(legacy)
    assert not (legacy / "figures").exists()


def test_verify_run_dir_names_every_problem(tmp_path):
    dest = tmp_path / "out"
    _make_run(dest, {"a.txt": "one", "b.txt": "two", "c.txt": "three"})
    (dest / "a.txt").write_text("ONE")  # same size, other content
    (dest / "b.txt").unlink()
    (dest / "c.txt").write_text("3")
    (dest / "extra.png").write_text("x")
    with pytest.raises(RunDirError) as ei:
        verify_run_dir(dest)
    text = str(ei.value)
    for expected in (
        "a.txt: content differs",
        "b.txt: missing",
        "c.txt: 1 bytes",
        "extra.png: not part",
    ):
        assert expected in text
    (dest / "manifest.json").unlink()
    with pytest.raises(RunDirError, match="no manifest.json"):
        verify_run_dir(dest)


def test_stale_partial_of_a_dead_process_is_cleaned(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    stale = tmp_path / f".out.partial-{p.pid}"
    stale.mkdir()
    (stale / "half.txt").write_text("x")
    _make_run(tmp_path / "out", {"a.txt": "1"})
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out"]


# ------------------------------------------------------------------------------ kill at any moment


def _check_invariant(parent: Path, name: str, old_manifest: dict):
    """After a kill: DIR holds the old complete run or a new complete run; anything else is a
    sibling named as incomplete."""
    dest = parent / name
    assert dest.is_dir(), "the destination never disappears"
    m = verify_run_dir(dest)
    is_old = m == old_manifest
    for sib in parent.iterdir():
        if sib.name == name:
            continue
        assert sib.name.startswith(f".{name}.partial-") or sib.name.startswith(f".{name}.old-"), sib
    return "old" if is_old else "new"


def _kill_when(proc, predicate, timeout=300.0):
    """SIGKILL ``proc`` (and its process group) as soon as ``predicate()`` holds."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end and proc.poll() is None:
        if predicate():
            break
        time.sleep(0.002)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _partials(parent, name):
    return [p for p in parent.iterdir() if p.name.startswith(f".{name}.partial-")]


def _staged(parent, name, rel):
    return lambda: any((p / rel).exists() for p in _partials(parent, name))


def _spawn(args):
    env = {**os.environ, "PYTHONPATH": str(SRC), "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "tdsmc", *args], env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


@pytest.mark.slow
def test_killed_reproduce_leaves_one_run_or_a_partial(tmp_path):
    sc = str(_short(tmp_path))
    args = ["reproduce", "-s", sc, "--plant", "closed-form", "--workers", "1", "-q", "-o"]
    parent = tmp_path / "runs"
    parent.mkdir()
    dest = parent / "rep"
    r = _cli([*args, str(dest)], timeout=600)
    assert r.returncode == 0, r.stderr
    old = verify_run_dir(dest)
    moments = {
        "staging created": lambda: bool(_partials(parent, "rep")),
        "first figure written": _staged(parent, "rep", "figures/figure01_remark1.png"),
        "tables written": _staged(parent, "rep", "scenario.toml"),
        "report written": _staged(parent, "rep", "report.html"),
    }
    seen = []
    for label, when in moments.items():
        _kill_when(_spawn([*args, str(dest)]), when)
        seen.append((label, _check_invariant(parent, "rep", old)))
    # the kills hit before the swap: the old report is intact, beside visibly incomplete runs
    assert all(state == "old" for _, state in seen[:2]), seen
    # a complete run afterwards replaces it and removes the dead runs' partial folders
    r = _cli([*args, str(dest)], timeout=600)
    assert r.returncode == 0, r.stderr
    assert verify_run_dir(dest) != old
    assert sorted(p.name for p in parent.iterdir()) == ["rep"]


@pytest.mark.slow
def test_killed_simulate_leaves_one_run_or_a_partial(tmp_path):
    sc = str(_short(tmp_path))
    args = ["simulate", "-c", "ctc", "-s", sc, "-q", "-o"]
    parent = tmp_path / "runs"
    parent.mkdir()
    dest = parent / "sim"
    r = _cli([*args, str(dest)], timeout=600)
    assert r.returncode == 0, r.stderr
    old = verify_run_dir(dest)
    for when in (
        lambda: bool(_partials(parent, "sim")),
        _staged(parent, "sim", "result.npz"),
        _staged(parent, "sim", "run.json"),
        _staged(parent, "sim", "manifest.json"),
    ):
        _kill_when(_spawn([*args, str(dest)]), when)
        _check_invariant(parent, "sim", old)
