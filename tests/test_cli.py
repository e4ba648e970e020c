"""The `tdsmc` command line, as a user runs it."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc import Scenario
from tdsmc.cli import app
from tdsmc.io import loads_strict, verify_run_dir

runner = CliRunner()
COMMANDS = ("simulate", "animate", "reproduce", "bounds", "export", "check")


def _short(tmp_path, name="short.toml", **overrides):
    sc = Scenario().with_overrides(
        {"time.duration_s": 0.5, "metrics.rmse_window_s": [0.2, 0.5], **overrides}
    )
    path = tmp_path / name
    path.write_text(sc.to_toml())
    return path


def test_help_explains_itself():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    for cmd in COMMANDS:
        assert cmd in r.output
    r = runner.invoke(app, ["simulate", "--help"])
    assert r.exit_code == 0 and "--controller" in r.output and "--plant" in r.output


def test_version():
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0
    assert r.output.strip() == f"tdsmc {tdsmc.__version__}"


@pytest.mark.parametrize("cmd", [(), *((c,) for c in COMMANDS)])
def test_help_reads_well_at_80_columns(cmd):
    r = runner.invoke(app, [*cmd, "--help"], env={"COLUMNS": "80"}, terminal_width=80)
    assert r.exit_code == 0, r.output
    text = r.output
    assert "<bool>" not in text
    for line in text.splitlines():
        assert len(line) <= 80, line
        if not line.startswith("Usage:"):
            assert not line.rstrip().endswith("..."), f"truncated: {line!r}"
    # no sentence broken by a hard line break from a docstring: each paragraph is rewrapped,
    # so a line never ends short of the width with the next line continuing the sentence
    # in the commands list (the regression: rich kept the docstrings' own line breaks there)
    if not cmd:
        listed = re.findall(r"^  (\w+) {2,}(.+)$", text.split("Commands:")[1], flags=re.M)
        assert {c for c, _ in listed} >= set(COMMANDS)
        assert all(h.endswith(".") for _, h in listed if _ in COMMANDS), listed
        assert "Exit codes" in text and re.search(r"\b2 +bad input", text)
        assert re.search(r"\b130 +interrupted \(Ctrl-C\)", text)  # issue 19


def test_simulate_writes_the_files_it_names(tmp_path):
    sc = _short(tmp_path)
    out = tmp_path / "run"
    r = runner.invoke(
        app, ["simulate", "--controller", "ctc", "--scenario", str(sc), "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    written = sorted(p.name for p in out.iterdir())
    from tdsmc.report.animation import ffmpeg_path

    assert written == sorted(
        ["result.npz", "metrics.json", "overview.png", "scenario.toml", "run.json", "manifest.json",
         "arm.gif", "report.html"] + (["arm.mp4"] if ffmpeg_path() else [])
    )  # fmt: skip
    line = next(ln for ln in r.output.splitlines() if ln.startswith("wrote"))
    assert sorted(re.split(r",\s*", line.split(": ", 1)[1])) == written
    for f in written:
        assert (out / f).stat().st_size > 0, f
    verify_run_dir(out)
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok"
    assert len(m["rmse"]) == 3 and all(np.isfinite(m["rmse"]))
    assert {"max_abs_error", "wall_time_s"} <= set(m)
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 0 and "numba" in run["versions"]
    with np.load(out / "result.npz") as z:
        for k in ("t", "q", "qd", "q_ref", "qd_ref", "tau_cmd", "tau_applied"):
            assert k in z.files


def test_simulate_seed_and_duration_overrides(tmp_path):
    sc = _short(tmp_path)
    out = tmp_path / "run"
    args = [
        "simulate",
        "-c",
        "ctc",
        "-s",
        str(sc),
        "--seed",
        "7",
        "--duration",
        "0.6",
        "-o",
        str(out),
    ]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    written = Scenario.from_toml((out / "scenario.toml").read_text())
    assert written.seed == 7 and written.time.duration_s == 0.6
    assert written.metrics.rmse_window_s == (0.2, 0.6)  # the window ran to the end: it follows
    run = loads_strict((out / "run.json").read_text())
    assert run["seed"] == 7 and run["duration_s"] == 0.6
    assert run["overrides"] == {"substeps": None, "seed": 7, "duration_s": 0.6}
    with np.load(out / "result.npz") as z:
        assert z["t"][-1] == pytest.approx(0.6)
    assert verify_run_dir(out)["seed"] == 7


@pytest.mark.parametrize(
    "opt, value, expected",
    [
        ("--seed", "-1", "seed: got -1; expected an integer >= 0"),
        ("--duration", "-1", "time.duration_s: got -1"),
        ("--duration", "nan", "time.duration_s: got nan"),
        ("--duration", "0.1", "--duration: got 0.1; expected more than 0.2 s"),
        ("--substeps", "0", "time.substeps: got 0"),
        ("--substeps", "100000", "time.substeps: got 100000"),
    ],
)
def test_simulate_overrides_are_validated(tmp_path, monkeypatch, opt, value, expected):
    _no_simulation(monkeypatch)
    sc = _short(tmp_path)
    r = runner.invoke(app, ["simulate", "-s", str(sc), opt, value, "-o", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert expected in r.output
    assert "Traceback" not in r.output and not (tmp_path / "o").exists()


def _no_simulation(monkeypatch):
    """Make any simulation fail loudly: input checks must come first."""
    import tdsmc.sim

    def boom(*a, **k):
        raise AssertionError("simulated before the inputs were checked")

    monkeypatch.setattr(tdsmc.sim, "simulate", boom)
    monkeypatch.setattr(tdsmc.sim, "simulate_many", boom)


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


# ------------------------------------------------------------------------------ exit codes


def test_exit_0_on_success(tmp_path):
    r = runner.invoke(
        app, ["simulate", "-c", "ctc", "-s", str(_short(tmp_path)), "-o", str(tmp_path / "o")]
    )
    assert r.exit_code == 0, r.output


def test_exit_1_diverged_run_still_writes_its_outputs(tmp_path):
    # |q_1| passes 0.2 rad at about t = 1.1 s on the paper's path
    sc = _short(
        tmp_path,
        **{
            "time.duration_s": 1.5,
            "metrics.rmse_window_s": [0.5, 1.5],
            "divergence.max_abs_q_rad": 0.2,
        },
    )
    out = tmp_path / "o"
    r = runner.invoke(app, ["simulate", "-c", "ctc", "-s", str(sc), "-o", str(out)])
    assert r.exit_code == 1, r.output
    assert "diverged" in r.output and "did not complete" in r.output
    assert "Traceback" not in r.output
    verify_run_dir(out)
    m = loads_strict((out / "metrics.json").read_text())
    assert m["status"] == "diverged"
    assert loads_strict((out / "run.json").read_text())["status"] == "diverged"


def test_exit_1_reproduce_with_failed_runs(tmp_path):
    sc = _short(
        tmp_path,
        **{
            "time.duration_s": 1.5,
            "metrics.rmse_window_s": [0.5, 1.5],
            "divergence.max_abs_q_rad": 0.2,
        },
    )
    out = tmp_path / "rep"
    r = runner.invoke(
        app,
        ["reproduce", "-s", str(sc), "--plant", "closed-form", "--workers", "1", "-o", str(out)],
    )
    assert r.exit_code == 1, r.output
    assert "runs that did not complete" in r.output
    verify_run_dir(out)
    assert (out / "report.html").stat().st_size > 0


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--plant", "moon", "-o", "x"],
        ["simulate"],  # --out is required
        ["simulate", "--substeps", "two", "-o", "x"],
        ["reproduce", "--frobnicate"],
        ["export"],
        ["nosuchcommand"],
    ],
)
def test_exit_2_usage_errors(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output


def test_all_problems_at_once_no_traceback(tmp_path, monkeypatch):
    _no_simulation(monkeypatch)
    bad = tmp_path / "bad.toml"
    bad.write_text("[time]\nduration_s = -1\n")
    afile = tmp_path / "afile"
    afile.write_text("x")
    r = runner.invoke(
        app, ["simulate", "-c", "pid", "-s", str(bad), "--seed", "3", "-o", str(afile)]
    )
    assert r.exit_code == 2
    assert r.output.startswith("error: ")
    assert "time.duration_s: got -1" in r.output  # the scenario
    assert "expected one of" in r.output  # the controller
    assert "is an existing file" in r.output  # the output path
    assert "Traceback" not in r.output
    assert afile.read_text() == "x"


# ------------------------------------------------------------------------------ --out, before any work


def _out_cases(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    return {
        "existing file": (str(afile), "is an existing file"),
        "parent is a file": (str(afile / "sub" / "run"), "is a file, not a directory"),
        "empty": ("", "--out: got ''"),
        "foreign files": (str(foreign), "not part of a tdsmc run"),
    }


@pytest.mark.parametrize("case", ["existing file", "parent is a file", "empty", "foreign files"])
@pytest.mark.parametrize("command", ["simulate", "reproduce"])
def test_out_checked_before_any_work(tmp_path, monkeypatch, case, command):
    _no_simulation(monkeypatch)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    out, expected = _out_cases(tmp_path)[case]
    snapshot = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    r = runner.invoke(app, [command, "-s", str(_short(tmp_path)), "-o", out])
    assert r.exit_code == 2, r.output
    assert expected in r.output and "Traceback" not in r.output
    for p, data in snapshot.items():
        assert p.read_bytes() == data, f"{p} changed"
    after = sorted(p.name for p in tmp_path.iterdir())
    assert after == sorted({*before, "afile", "mine", "short.toml"}), "nothing else written"


@pytest.mark.parametrize("command", ["simulate", "reproduce", "export"])
def test_out_in_read_only_folder(tmp_path, monkeypatch, command):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders (the 'parent is a file' case covers it)")
    _no_simulation(monkeypatch)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        args = ["export", "urdf"] if command == "export" else [command, "-s", str(_short(tmp_path))]
        r = runner.invoke(app, [*args, "-o", str(ro / "new" / "run")])
        assert r.exit_code == 2, r.output
        assert "is not writable" in r.output and "Traceback" not in r.output
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_out_parents_created(tmp_path):
    out = tmp_path / "a" / "b" / "run"
    r = runner.invoke(app, ["simulate", "-c", "ctc", "-s", str(_short(tmp_path)), "-o", str(out)])
    assert r.exit_code == 0, r.output
    verify_run_dir(out)
    assert sorted(p.name for p in out.parent.iterdir()) == ["run"], "no staging folder left"


def test_out_holding_an_earlier_run_is_replaced(tmp_path):
    out = tmp_path / "run"
    sc = str(_short(tmp_path))
    assert (
        runner.invoke(
            app, ["simulate", "-c", "ctc", "-s", sc, "--seed", "1", "-o", str(out)]
        ).exit_code
        == 0
    )
    assert (
        runner.invoke(
            app, ["simulate", "-c", "ctc", "-s", sc, "--seed", "2", "-o", str(out)]
        ).exit_code
        == 0
    )
    assert verify_run_dir(out)["seed"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "short.toml"]


@pytest.mark.parametrize(
    "out, expected", [("", "--out: got ''"), ("DIR", "is a folder"), ("FILE/x.urdf", "is a file")]
)
def test_export_out_checked(tmp_path, out, expected):
    (tmp_path / "DIR").mkdir()
    (tmp_path / "FILE").write_text("x")
    target = str(tmp_path / out) if out else ""
    r = runner.invoke(app, ["export", "urdf", "-o", target])
    assert r.exit_code == 2, r.output
    assert expected in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["export", "xml", "-o", target])
    assert r.exit_code == 2 and "FORMAT: got 'xml'" in r.output and expected in r.output


# ------------------------------------------------------------------------------ progress


def test_progress_when_piped_says_what_is_happening(tmp_path, monkeypatch):
    import tdsmc.report.progress

    sc = str(_short(tmp_path))
    monkeypatch.setattr(tdsmc.report.progress, "kernels_cached", lambda *a: False)  # a cold start
    r = runner.invoke(app, ["simulate", "-c", "ctc", "-s", sc, "-o", str(tmp_path / "a")])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("tdsmc: ")]
    assert "compiling kernels" in lines[0] and "simulating ctc" in lines[0]
    assert any("writing" in ln for ln in lines) and any("written" in ln for ln in lines)
    r = runner.invoke(
        app,
        [
            "reproduce",
            "-s",
            sc,
            "--plant",
            "closed-form",
            "--workers",
            "1",
            "-o",
            str(tmp_path / "b"),
        ],
    )
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("tdsmc: ")]
    assert "compiling kernels" in lines[0] and "0/4" in lines[0]
    assert any("4/4" in ln for ln in lines)  # simulating k/n
    assert any(ln.startswith("tdsmc: figures") and "7/7" in ln for ln in lines)  # figures k/n
    assert any("writing the report" in ln for ln in lines)
    assert len(lines) == len(set(lines)), "each stage line once"


def test_quiet_means_no_progress(tmp_path):
    sc = str(_short(tmp_path))
    r = runner.invoke(app, ["simulate", "-q", "-c", "ctc", "-s", sc, "-o", str(tmp_path / "a")])
    assert r.exit_code == 0, r.output
    assert "tdsmc: " not in r.stderr
    assert "wrote" in r.stdout


def test_reproduce_refuses_another_robot_before_any_work(tmp_path):
    """'reproduce' is the paper's experiment on the FARA AT2: another arm's scenario is bad
    input (exit 2, one message naming the robot, nothing written), not a traceback."""
    out = tmp_path / "r"
    r = CliRunner().invoke(app, ["reproduce", "--scenario", "panda_cartesian", "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "robot: got 'panda'" in r.output and "tdsmc simulate --robot" in r.output
    assert "Traceback" not in r.output and not out.exists()


def test_a_failing_figure_is_exit_1_with_one_message_and_the_old_run_kept(tmp_path, monkeypatch):
    """A figure that cannot be drawn is a failed run (exit 1, one message naming the figure),
    not a traceback, and the folder keeps what it held (here: nothing is created)."""
    import tdsmc.report.reproduction as rep
    from tdsmc.report.engine import FigureSpec

    def broken(ctx):
        raise KeyError("missing key")

    monkeypatch.setattr(rep, "figure_specs", lambda ctx: [FigureSpec("figure_x", broken)])
    out = tmp_path / "r"
    r = CliRunner().invoke(app, ["reproduce", "--plant", "closed-form", "--out", str(out),
                                 "--quiet", "--workers", "1"])  # fmt: skip
    assert r.exit_code == 1, r.output
    assert "figure 'figure_x' failed: KeyError" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_simulate_says_whether_the_error_left_the_funnel(tmp_path):
    """ppc: the console says so (and where), exit 0 (the run itself is right); inside, it says
    that too; metrics.json holds the same times."""
    sc = _short(tmp_path)
    tight = tmp_path / "tight.toml"
    tight.write_text('controller = "ppc"\n[params]\nrho_inf = 1e-9\nl = 50.0\n')
    r = runner.invoke(app, ["simulate", "-c", "ppc", "-s", str(sc), "--params", str(tight),
                            "-o", str(tmp_path / "t"), "--no-animation"])  # fmt: skip
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "t" / "metrics.json").read_text())
    assert m["funnel_left"] is True
    line = next(ln for ln in r.output.splitlines() if ln.startswith("the error left the funnel"))
    for i, v in enumerate(m["funnel_exit_time_s"]):
        if v is not None:
            assert f"joint {i + 1} at {v:.4g} s" in line
    r = runner.invoke(app, ["simulate", "-c", "ppc", "-s", str(sc), "-o", str(tmp_path / "w"),
                            "--no-animation"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "the error stayed inside the funnel on every joint" in r.output
