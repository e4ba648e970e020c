"""The step-cost benchmark's replay (benchmarks/_replay.py) redoes the run's controller work:
replayed from the recorded states, the loop's compiled controller sample gives the recorded
commanded torques bit for bit, for a model-free law, an adaptive one and a law with the
inertia matrix on a tree arm; a record that was not this controller's run is told apart; a
sensed or failed run is refused. docs/adaptive.md's table is the benchmark's JSON."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdsmc
from tdsmc.resolve import controller_for
from tdsmc.scenario import Scenario

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from _replay import replay  # noqa: E402

SHORT = {"time.duration_s": 0.3, "metrics.rmse_window_s": [0.1, 0.3]}


@pytest.mark.parametrize(("robot", "name"), [("fara_at2", "proposed"), ("fara_at2", "ppc"),
                                             ("ur5", "scheduled_tde")])  # fmt: skip
def test_the_replay_is_the_run_bit_for_bit(robot, name):
    sc = Scenario.for_robot(robot).with_overrides(SHORT)
    c = controller_for(sc, name)
    r = tdsmc.simulate(sc, c)
    assert r.ok
    m = replay(sc, c, r, repeats=1)
    assert m["equal"] and m["max_abs_diff"] == 0.0
    assert m["samples"] == len(r.t) and 0.0 < m["best_s"] <= m["median_s"]


def test_another_controllers_record_is_told_apart():
    sc = Scenario().with_overrides(SHORT)
    r = tdsmc.simulate(sc, "proposed")
    base = controller_for(sc, "proposed")
    other = base.model_copy(update={"J_bar": [0.9 * j for j in base.J_bar]})
    m = replay(sc, other, r, repeats=1)
    assert not m["equal"] and m["max_abs_diff"] > 0.0
    tampered = dataclasses.replace(r, tau_cmd=r.tau_cmd.copy())
    tampered.tau_cmd[-1, 2] = np.nextafter(tampered.tau_cmd[-1, 2], np.inf)
    assert not replay(sc, controller_for(sc, "proposed"), tampered, repeats=1)["equal"]


def test_a_sensed_or_failed_run_is_refused():
    sc = Scenario().with_overrides({**SHORT, "sensors.encoder_counts_per_rev": 2**20})
    c = controller_for(sc, "proposed")
    with pytest.raises(ValueError, match="ideal sensing"):
        replay(sc, c, tdsmc.simulate(sc, c), repeats=1)
    sc = Scenario().with_overrides(SHORT)
    r = tdsmc.simulate(sc, c)
    bad = dataclasses.replace(r, status="diverged")
    with pytest.raises(ValueError, match="diverged"):
        replay(sc, c, bad, repeats=1)


def test_the_documented_measurements_of_section_5_are_the_benchmarks():
    """docs/adaptive.md section 5's tables (accuracy, step cost, corpus, the targets at a
    glance) are written from the benchmarks' JSON files by scripts/adaptive_doc.py."""
    rc = subprocess.run([sys.executable, str(ROOT / "scripts" / "adaptive_doc.py"),
                         "--check"], check=False).returncode  # fmt: skip
    assert rc == 0, "run python scripts/adaptive_doc.py"
