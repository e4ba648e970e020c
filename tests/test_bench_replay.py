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


def test_issue_day_takes_the_best_of_each_trees_processes(monkeypatch, tmp_path):
    """bench_controller_cost.py --baseline-tree: per robot and law the fastest of the worker
    processes, each law's ratio to the baseline tree's proposed step, equality kept only when
    every process's replay was equal; a tree that is not the issue's day is named."""
    import bench_controller_cost as B

    calls = []

    def fake(src, laws, rounds):
        calls.append((Path(src), list(laws)))
        k = len(calls)
        base = Path(src) == tmp_path / "src"
        row = {law: {"best_s": (2.0 if base else 1.0) + 0.1 * (k % 3), "equal": k != 4,
                     "rmse_worst": 3e-4} for law in laws}  # fmt: skip
        return {"tdsmc": str(src), "panda": row}

    monkeypatch.setattr(B, "_worker", fake)
    out = B.issue_day(tmp_path, rounds=2, processes=3)
    assert [c[0] for c in calls] == [tmp_path / "src", B.HERE.parent / "src"] * 3
    assert calls[0][1] == ["proposed"] and calls[1][1] == ["proposed", *B.ADAPTIVE]
    p = out["panda"]
    assert p["baseline_proposed"]["best_s"] == 2.0  # processes 1, 3, 5: 2.1, 2.0, 2.2
    assert p["scheduled_tde"]["best_s"] == 1.0  # processes 2, 4, 6: 1.2, 1.1, 1.0
    assert p["scheduled_tde"]["ratio_to_issue_day"] == 0.5
    assert p["proposed"]["equal"] is False  # process 4 differed
    assert out["baseline_commit"] != B.ISSUE_DAY_COMMIT and out["processes"] == 3
