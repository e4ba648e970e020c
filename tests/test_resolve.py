"""The resolve stage: ``Scenario -> Problem`` (every check before any work), and ``sim.run`` of
the problem giving what ``simulate`` gives."""

from __future__ import annotations

import numpy as np
import pytest

import tdsmc
from tdsmc import sim
from tdsmc.controllers import ControllerError, ProposedParams
from tdsmc.resolve import Problem, preflight, resolve
from tdsmc.scenario import Scenario, ScenarioError


def short(sc, T=0.5):
    return sc.with_overrides({"time.duration_s": T, "metrics.rmse_window_s": [0.0, T]})


def test_preflight_is_resolve_without_the_controllers_gains():
    sc = short(Scenario.for_robot("ur5"))
    pf = preflight(sc, "proposed")
    pb = resolve(sc, "proposed")
    assert isinstance(pb, Problem) and pb.scenario == pf.scenario == sc
    assert pf.controller == ProposedParams()  # the name, resolved to its registered defaults
    assert pb.controller.J_bar != ProposedParams().J_bar  # the UR5's own J_bar (tdsmc.gains)
    assert pb.reference is pf.reference  # built once, cached
    assert resolve(sc).controller is None


@pytest.mark.parametrize(("robot", "controller", "plant"), [
    ("fara_at2", "proposed", "closed-form"),
    ("fara_at2", "ntsmc", "mujoco"),
    ("panda", "gntsmc", "closed-form"),
])  # fmt: skip
def test_run_of_a_resolved_problem_is_simulate(robot, controller, plant):
    sc = short(Scenario.for_robot(robot))
    a = sim.run(resolve(sc, controller, plant))
    b = tdsmc.simulate(sc, controller, plant)
    assert a.status == b.status == "ok" and a.plant == plant
    for k in ("q", "qd", "tau_cmd", "tau_applied"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_run_needs_a_controller():
    with pytest.raises(ValueError, match="no controller"):
        sim.run(resolve(short(Scenario())))


def test_every_problem_at_once_before_any_work():
    sc = short(Scenario())
    with pytest.raises(ScenarioError) as e:
        resolve(sc, "propsed", "mujocco", substeps=0)
    text = str(e.value)
    assert "did you mean 'proposed'" in text and "did you mean 'mujoco'" in text
    assert "substeps: got 0" in text


def test_a_j_bar_that_breaks_the_tde_condition_is_refused_by_resolve():
    with pytest.raises(ControllerError, match="TDE condition"):
        resolve(short(Scenario()), ProposedParams(J_bar=(4.0, 4.0, 2.0)))
