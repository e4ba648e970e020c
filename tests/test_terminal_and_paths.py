"""Output paths and the terminal (issue 19): `--out` never follows a dangling link (nor writes
through a link named as the output itself) on every command; a read-only folder is "not
writable" everywhere; a closed pipe ends a command quietly; Ctrl-C exits 130 with one message;
figure workers die with their parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import tdsmc
from _helpers import tmpfs
from tdsmc.cli import app

runner = CliRunner()
SRC = str(Path(tdsmc.__file__).resolve().parents[1])
SHORT = "[time]\nduration_s = 0.2\n[metrics]\nrmse_window_s = [0.0, 0.2]\n"
STUDY = """\
[study]
controllers = ["pdg"]
samples = 1
[overrides]
"time.duration_s" = 0.2
"metrics.rmse_window_s" = [0.0, 0.2]
"""


def _env() -> dict:
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": SRC,
            "MPLBACKEND": "Agg"}  # fmt: skip


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    from tdsmc.studies import run_study

    d = tmp_path_factory.mktemp("study")
    (d / "s.toml").write_text(STUDY)
    run_study(d / "s.toml", d / "st", workers=1, progress=False)
    return d / "st"


def _args(command: str, tmp_path: Path, out: str, study_dir: Path) -> list[str]:
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT)
    st = tmp_path / "s.toml"
    st.write_text(STUDY)
    return {
        "simulate": ["simulate", "-s", str(sc), "-q", "--out", out],
        "reproduce": ["reproduce", "-s", str(sc), "-q", "--out", out],
        "tune": ["tune", "-c", "pdg", "-n", "1", "-s", str(sc), "-q", "--out", out],
        "study run": ["study", "run", str(st), "-q", "--out", out],
        "study report": ["study", "report", str(study_dir), "-q", "--out", out],
        "study rerun": ["study", "rerun", str(study_dir), "c00000-pdg", "-q", "--out", out],
        "study export": ["study", "export", str(study_dir), "--csv", out],
        "export": ["export", "urdf", "--out", out],
    }[command]


COMMANDS = ["simulate", "reproduce", "tune", "study run", "study report", "study rerun",
            "study export", "export"]  # fmt: skip


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("shape", ["dangling", "dangling-parent", "link-to-folder"])
def test_out_through_a_link_is_refused_and_nothing_created(tmp_path, study_dir, command, shape):
    target = tmp_path / "elsewhere" / "deep" / "x"
    link = tmp_path / "link"
    if shape == "link-to-folder":
        target.mkdir(parents=True)
    link.symlink_to(target)
    out = str(link / "sub") if shape == "dangling-parent" else str(link)
    if shape == "link-to-folder" and command in ("study export", "export"):
        pytest.skip("a file option: a link to a folder is refused as a folder")
    r = runner.invoke(app, _args(command, tmp_path, out, study_dir))
    assert r.exit_code == 2, r.output
    assert "symbolic link" in r.output and "Traceback" not in r.output, r.output
    if shape == "link-to-folder":
        assert list(target.iterdir()) == []  # nothing written through the link
    else:
        assert not (tmp_path / "elsewhere").exists(), "the link's target was created"


def test_a_link_earlier_in_the_path_is_followed(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "via").symlink_to(real)
    r = runner.invoke(app, _args("simulate", tmp_path, str(tmp_path / "via" / "run"), tmp_path))
    assert r.exit_code == 0, r.output
    assert (real / "run" / "manifest.json").is_file()


@pytest.mark.parametrize("command", ["simulate", "study run", "tune", "study report"])
def test_read_only_out_is_not_writable_everywhere(tmp_path, study_dir, command):
    with tmpfs(tmp_path / "ro", "64k", read_only=True) as ro:
        # a folder to create in it; and for the commands that write into --out itself (a run
        # folder is replaced whole, by a rename in its parent), the folder itself
        outs = [ro / "new"] + ([ro] if command in ("study run", "tune") else [])
        for out in outs:
            r = runner.invoke(app, _args(command, tmp_path, str(out), study_dir))
            assert r.exit_code == 2, r.output
            assert "is not writable" in r.output and "Errno" not in r.output, r.output
            assert "Traceback" not in r.output


# ------------------------------------------------------------------------------ the terminal


def test_closed_pipe_ends_quietly(tmp_path):
    # as `tdsmc check paper | head -1` once head has gone: every write meets a closed pipe.
    # The reading end is closed before the command writes anything, so that the test does not
    # depend on how much of the output fits in the pipe before the reader closes it.
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "tdsmc", "check", "paper"], env=_env(),
                                stdout=w, stderr=subprocess.PIPE)  # fmt: skip
    finally:
        os.close(w)
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert err == "", err
    assert proc.returncode == 141, (proc.returncode, err)


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.parametrize("command", ["simulate", "reproduce", "tune", "study run"])
def test_ctrl_c_exits_130_with_one_message(tmp_path, command):
    sc = tmp_path / "long.toml"
    sc.write_text("[time]\nduration_s = 60.0\nsubsteps = 40\n")
    st = tmp_path / "s.toml"
    st.write_text(STUDY.replace("0.2", "60.0").replace("samples = 1", "samples = 4")
                  + '"time.substeps" = 40\n')  # each run some seconds: SIGINT lands mid-study
    out = tmp_path / "out"
    args = {"simulate": ["simulate", "-s", str(sc), "--out", str(out)],
            "reproduce": ["reproduce", "-s", str(sc), "--out", str(out), "--plant", "closed-form"],
            "tune": ["tune", "-c", "pdg", "-n", "50", "-s", str(sc), "--out", str(out)],
            "study run": ["study", "run", str(st), "--out", str(out), "--workers", "1"]
            }[command]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "tdsmc", *args], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    first = proc.stderr.readline()  # the first progress line: the command is at work
    assert first and proc.poll() is None, (first, proc.communicate())
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    so, se = proc.communicate(timeout=300)
    assert proc.returncode == 130, (so, first + se)
    progress = ("tdsmc:", "study:", "tune:", "[")
    lines = [ln for ln in se.splitlines() if ln.strip() and not ln.startswith(progress)]
    lines += [ln for ln in se.splitlines() if "interrupted" in ln and ln not in lines]
    assert len(lines) == 1 and "interrupted" in lines[0], se
    assert "Traceback" not in se and "KeyboardInterrupt" not in se, se
    if command in ("simulate", "reproduce"):  # outputs appear only when complete
        assert not out.exists()


def test_figure_workers_die_with_their_parent(tmp_path):
    sc = tmp_path / "short.toml"
    sc.write_text("[time]\nduration_s = 2.5\n[metrics]\nrmse_window_s = [2.0, 2.5]\n")
    log = open(tmp_path / "stderr.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "tdsmc", "reproduce", "-s", str(sc),
                             "--out", str(tmp_path / "rep"), "--plant", "closed-form",
                             "--workers", "2"], env=_env(), stdout=subprocess.DEVNULL,
                            stderr=log, start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 600
        kids: list[int] = []
        while len(kids) < 2:
            assert proc.poll() is None, "reproduce ended before its figure workers started"
            assert time.monotonic() < deadline
            time.sleep(0.05)
            kids = _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while any(_alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(k) for k in kids), "orphaned figure workers"
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    time.sleep(0.5)
    text = (tmp_path / "stderr.log").read_text()
    assert "Traceback" not in text and "BrokenPipeError" not in text, text
