"""The robot corpus (tests/_corpus.py): every serial arm of example-robot-data, the arms of its
larger robots and the MJCF arms of tests/data/mjcf, as a user takes them
(``Scenario.for_robot(file)`` and nothing else). No arm gives a traceback; every arm that loads
has its compiled dynamics equal Pinocchio's and MuJoCo's; every arm that runs runs ``ctc`` and
``proposed`` on both plants, the plants agreeing; every refusal is one of ours, for the reason
recorded; and docs/robots.md's table is what this measures (scripts/robots_corpus.py)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

import _corpus
from tdsmc.robots.loader import example_robot_data_urdfs

DOC = Path(__file__).resolve().parent.parent / "docs" / "robots.md"
HAVE_ERD = bool(example_robot_data_urdfs())

#: what each arm gives, as measured (the reason of a refusal: a piece of its message)
EXPECTED = {
    "talos_left_arm": ("refused: pre-flight", "x its limit"),
    "pr2_right_arm": ("refused: pre-flight", "x its limit"),
    "finger_edu": ("runs; MuJoCo plant refused", "inertia must have positive eigenvalues"),
    "double_pendulum": ("refused: load", "empty position range"),
    "double_pendulum_simple": ("refused: load", "empty position range"),
    "double_pendulum_continuous": ("refused: scenario", "tau_max = [T_joint1, T_joint2]"),
    "kinova": ("runs; proposed diverged", ""),
}


@pytest.fixture(scope="module")
def outcomes():
    arms = [a for a in _corpus.ARMS if HAVE_ERD or a in _corpus.MJCF]
    return {a.name: _corpus.measure(a) for a in arms}


def test_mjcf_corpus_files_are_what_the_script_writes():
    import subprocess
    import sys

    script = Path(__file__).resolve().parent.parent / "scripts" / "make_mjcf_arms.py"
    out = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert len(_corpus.MJCF) >= 6


def test_every_arm_gives_a_result_or_one_of_our_errors(outcomes):
    for name, o in outcomes.items():
        status, reason = EXPECTED.get(name, ("runs", ""))
        assert o.status == status, (name, o.status, o.error, o.mujoco_error)
        assert reason in o.error + o.mujoco_error, (name, o.error, o.mujoco_error)


def test_dynamics_agree_with_pinocchio_and_mujoco(outcomes):
    for name, o in outcomes.items():
        if o.n_dof:
            assert o.rbd_vs_pin < 1e-10, name
            assert math.isnan(o.mujoco_vs_rbd) == bool(o.mujoco_error and "importer" in o.mujoco_error), name
            if not math.isnan(o.mujoco_vs_rbd):
                assert o.mujoco_vs_rbd < 1e-8, name


def test_the_two_plants_agree(outcomes):
    for name, o in outcomes.items():
        assert o.plants_agree, (name, o.runs)
        if o.status.startswith("runs") and not o.mujoco_error:
            assert {p for _, p in o.runs} == set(_corpus.PLANTS), name


@pytest.mark.skipif(not HAVE_ERD, reason="the table covers example-robot-data's arms")
def test_docs_table_is_the_measured_one(outcomes):
    text = DOC.read_text(encoding="utf-8")
    m = re.search(r"<!-- corpus:begin -->\n(.*?)<!-- corpus:end -->", text, re.S)
    assert m, "docs/robots.md has no corpus table"
    want = _corpus.table_lines([outcomes[a.name] for a in _corpus.ARMS])
    have = m.group(1).rstrip("\n").split("\n")
    stale = "docs/robots.md's corpus table is stale: python scripts/robots_corpus.py"
    assert len(have) == len(want), stale
    for h, w in zip(have, want, strict=True):
        assert _same_row(h, w), f"{stale}\n  doc:      {h}\n  measured: {w}"


def _same_row(doc: str, measured: str) -> bool:
    """Equal rows, but for the last digits a machine changes: the dynamics differences
    (rounding error, columns 3 and 4) need only both be below 1e-10, the other numbers agree
    to 2 % (3 significant digits as written)."""
    if doc == measured:
        return True
    a, b = doc.split(" | "), measured.split(" | ")
    if len(a) != len(b):
        return False
    for col, (x, y) in enumerate(zip(a, b, strict=True)):
        if x == y:
            continue
        xs, ys = x.split(" / "), y.split(" / ")
        if len(xs) != len(ys):
            return False
        for u, v in zip(xs, ys, strict=True):
            try:
                fu, fv = float(u), float(v)
            except ValueError:
                return False
            if col in (3, 4):
                if not (fu < 1e-10 and fv < 1e-10):
                    return False
            elif not abs(fu - fv) <= 0.02 * max(abs(fu), abs(fv)):
                return False
    return True
