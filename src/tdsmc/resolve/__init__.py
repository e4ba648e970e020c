"""The resolve stage: ``Scenario -> Problem``, every check before any work.

A :class:`~tdsmc.scenario.Scenario` is a description (validated fields, the robot's defaults
filled in). :func:`resolve` compiles it for running, as MuJoCo's compiler turns a model
description into an ``mjModel``: it loads the robot (once, cached), builds the reference (and
its IK), checks the controller, the plant, the substeps, the memory of a run and the initial
state (:func:`preflight`: every problem at once, one :class:`~tdsmc.scenario.ScenarioError`),
and gives the controller the run uses (:func:`controller_for`: the robot's default gains, the
J_bar check). :mod:`tdsmc.sim` runs what it returns and checks nothing more.

Every entry point goes through here: ``tdsmc check`` and :func:`tdsmc.preflight` (the problems
list), :func:`tdsmc.simulate`, :func:`tdsmc.simulate_many`, the studies, the tuner and
``tdsmc reproduce``. docs/architecture.md draws the path.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from .controller import controller_for
from .preflight import PLANTS, Problem, check_substeps, preflight, run_memory
from .tables import LoopTables, loop_tables

__all__ = [
    "PLANTS",
    "LoopTables",
    "Preflight",
    "Problem",
    "check_substeps",
    "controller_for",
    "loop_tables",
    "preflight",
    "resolve",
    "run_memory",
]

#: The name :func:`preflight`'s result had before the resolve stage (the same class).
Preflight = Problem


def resolve(scenario: Any = "paper", controller: Any = None, plant: Any = "closed-form",
            substeps: Any = None, *, max_bytes: int | None = None) -> Problem:  # fmt: skip
    """:func:`preflight` (raising every problem at once), then the controller the run uses
    (:func:`controller_for`; a proposed controller's ``J_bar`` that fails the TDE condition
    raises :class:`~tdsmc.controllers.ControllerError`). Returns the :class:`Problem` that
    :func:`tdsmc.sim.run` runs."""
    problem = preflight(scenario, controller, plant, substeps, max_bytes=max_bytes)
    if controller is None:
        return problem
    ctrl = controller_for(problem.scenario,
                          controller if isinstance(controller, str) else problem.controller)  # fmt: skip
    return dataclasses.replace(problem, controller=ctrl)
