"""The reports as a reader sees them: report.html opened in a real headless browser.

Debian's chromium (installed by .ci/run where absent; elsewhere the tests skip, saying so, unless
TDSMC_REQUIRE_BROWSER=1, as in CI, makes a missing browser a failure). Each page must render
(a screenshot that is not blank, kept under build/artifacts/browser/), its arm animation must
play (the player's frame and image change after a virtual-time budget) and the browser's
console must stay silent (no error, no message at all: the pages log nothing).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc.cli import app

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = Path(os.environ.get("TDSMC_ARTIFACTS", ROOT / "build" / "artifacts")) / "browser"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run", "--hide-scrollbars", "--mute-audio"]  # fmt: skip
runner = CliRunner()


def _browser() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    msg = ("no chromium on the PATH: .ci/run installs Debian's chromium "
           "(apt-get install chromium); without it the browser tests do not run")  # fmt: skip
    if os.environ.get("TDSMC_REQUIRE_BROWSER") == "1":
        pytest.fail(msg)
    pytest.skip(msg)


def _run(browser, tmp_path, url, *args, budget=3000):
    """Run the browser on ``url``; return (stdout, the console lines of its log)."""
    profile = tmp_path / f"profile-{len(list(tmp_path.glob('profile-*')))}"
    cmd = [browser, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
           f"--virtual-time-budget={budget}", *args, url]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    console = [ln for ln in p.stderr.splitlines() if ":CONSOLE" in ln]
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout, console


def _check_page(browser, tmp_path, page: Path, name: str, budget=3000):
    url = page.resolve().as_uri()
    dom, console = _run(browser, tmp_path, url, "--dump-dom", budget=budget)
    assert console == [], f"{name}: the console is not silent:\n" + "\n".join(console)
    player = re.search(r"<div class=\"tdsmc-player\"[^>]*>", dom)
    assert player, f"{name}: no player in the rendered page"
    attrs = dict(re.findall(r'data-([a-z]+)="([^"]*)"', player.group(0)))
    assert attrs.get("ready") == "1", f"{name}: the player's script did not run: {attrs}"
    assert attrs.get("playing") == "1", f"{name}: the animation is not playing: {attrs}"
    assert int(attrs.get("ticks", 0)) > 1, f"{name}: the animation did not advance: {attrs}"
    # the <img> shows the frame the player says, one of the embedded frames; the readout follows
    import json

    frames = json.loads(re.search(r'<script type="application/json" class="frames">(.*?)</script>',
                                  dom, flags=re.S).group(1))  # fmt: skip
    shown = re.search(r'<div class="tdsmc-player".*?<img src="([^"]*)"', dom, flags=re.S)
    k = int(attrs["frame"])
    assert shown and shown.group(1) == frames["src"][k]
    assert len(set(frames["src"])) > 1  # the frames differ: the arm moves
    out = re.search(r"<output>([^<]*)</output>", dom)
    assert out and out.group(1) == f"t = {frames['t'][k]:.2f} s", out
    # a screenshot of the page, kept as an artifact: not blank
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / f"{name}.png"
    shot.unlink(missing_ok=True)
    _, console = _run(browser, tmp_path, url, f"--screenshot={shot}", "--window-size=1200,1500",
                      budget=budget)  # fmt: skip
    assert console == [], "\n".join(console)
    from PIL import Image

    with Image.open(shot) as im:
        px = np.asarray(im.convert("RGB"), dtype=float)
    assert px.std() > 20, f"{name}: the screenshot {shot} looks blank"
    return shot


def test_simulate_report_renders_and_the_arm_plays(tmp_path):
    browser = _browser()
    sc = tdsmc.Scenario().with_overrides({"time.duration_s": 2.0, "metrics.rmse_window_s": [0.2, 2.0]})
    path = tmp_path / "short.toml"
    path.write_text(sc.to_toml())
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "-q", "-c", "proposed", "-s", str(path), "-o", str(out)])
    assert r.exit_code == 0, r.output
    _check_page(browser, tmp_path, out / "report.html", "simulate-report")


def test_reproduce_report_renders_and_the_arm_plays(tmp_path):
    browser = _browser()
    sc = tdsmc.Scenario().with_overrides({"time.duration_s": 1.0, "metrics.rmse_window_s": [0.2, 1.0]})
    out = tmp_path / "repro"
    from tdsmc.report import reproduce

    reproduce(sc, out, plants=("closed-form",), progress=False, workers=1)
    html = (out / "report.html").read_text()
    assert "id='arm'" in html and "figures/arm.gif" in html
    _check_page(browser, tmp_path, out / "report.html", "reproduce-report")


def test_study_report_renders_and_the_arms_play(tmp_path):
    browser = _browser()
    from tdsmc.report.study import write_study_report
    from tdsmc.studies import run_study

    p = tmp_path / "s.toml"
    p.write_text('[study]\ncontrollers = ["proposed", "ntsmc"]\nsamples = 2\nseed = 1\n\n'
                 '[overrides]\n"time.duration_s" = 1.0\n"metrics.rmse_window_s" = [0.2, 1.0]\n\n'
                 '[[factor]]\npath = "disturbance.terms.0.amplitude"\ndistribution = "uniform"\n'
                 'low = -3.0\nhigh = -1.0\n')  # fmt: skip
    run_study(p, tmp_path / "o", workers=1, progress=False)
    out = write_study_report(tmp_path / "o", tmp_path / "rep", workers=1)
    html = (out / "report.html").read_text()
    assert html.count("class='tdsmc-player'") == 2  # one per controller
    _check_page(browser, tmp_path, out / "report.html", "study-report")


def test_a_console_error_is_caught(tmp_path):
    """The check itself can fail: a page that throws is reported."""
    browser = _browser()
    page = tmp_path / "bad.html"
    page.write_text("<html><body><p>x</p><script>undefinedFunction();</script></body></html>")
    _, console = _run(browser, tmp_path, page.as_uri(), "--dump-dom", budget=500)
    assert any("undefinedFunction" in ln for ln in console), console
