"""The plan of a study: its conditions (sampled factor values and a seed each) and its runs.

Paired design: every controller meets exactly the same conditions; a run is
``(condition index, controller)`` with the id ``c{condition:05d}-{controller}``. A controller
factor (``controllers.<name>.<field>``) is part of the condition too, but applies to that
controller's runs only: the other controllers of the condition run with their own parameters,
on the same scenario and seed.

Randomness (``numpy.random.SeedSequence``): condition ``i`` of a study with seed ``s`` has the
seed sequence ``SeedSequence([s, i])``. Its first 63 bits are the condition's ``seed`` (set as
the scenario's ``seed`` field, so that every noise stream of the run derives from it), and its
first spawned child seeds the generator the factor values are drawn from, factor by factor in
file order. The plan therefore depends only on the study file: not on the machine, the number
of workers or the order the runs execute in.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..resolve import preflight
from ..scenario import Scenario, ScenarioError
from ..scenario.errors import _show
from .spec import Study, StudyError, apply_controller_fields, split_values

__all__ = ["Condition", "Plan", "PlannedRun", "controller_params", "make_plan", "run_id"]


def run_id(condition: int, controller: str) -> str:
    """The id of a run: ``c00017-proposed``."""
    return f"c{condition:05d}-{controller}"


@dataclass(frozen=True)
class Condition:
    index: int
    seed: int
    values: dict[str, Any]


@dataclass(frozen=True)
class PlannedRun:
    run_id: str
    condition: int
    controller: str
    seed: int
    #: the factor values that apply to this run: every scenario factor and this controller's
    values: dict[str, Any]


@dataclass(frozen=True)
class Plan:
    conditions: list[Condition]
    runs: list[PlannedRun]
    scenarios: list[Scenario]  # one per condition
    #: run id -> its controller's parameters, for runs whose controller fields the study sets
    #: (the others run with the controller's name: its default gains for the robot)
    controller_params: dict[str, Any] = field(default_factory=dict)

    def scenario_of(self, run: PlannedRun) -> Scenario:
        return self.scenarios[run.condition]

    def controller_of(self, run: PlannedRun):
        """The controller of ``run``: a parameter object, or its name (default gains)."""
        return self.controller_params.get(run.run_id, run.controller)


def _seed_sequence(study_seed: int, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(study_seed), int(index)])


def condition_seed(study_seed: int, index: int) -> int:
    """The seed of condition ``index`` (an integer in 0 .. 2**63 - 1)."""
    state = _seed_sequence(study_seed, index).generate_state(1, dtype=np.uint64)  # [0]: any n  # pragma: no mutate
    return int(state[0] >> np.uint64(1))


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


def _draw(f, rng: np.random.Generator) -> Any:
    if f.distribution == "uniform":
        return float(rng.uniform(f.low, f.high))
    if f.distribution == "normal":
        return float(rng.normal(f.mean, f.std))
    if f.distribution == "loguniform":
        return float(math.exp(rng.uniform(math.log(f.low), math.log(f.high))))
    return _plain(f.values[int(rng.integers(len(f.values)))])


def conditions(study: Study) -> list[Condition]:
    """Every condition of ``study``, in index order (no scenario built, nothing checked)."""
    out: list[Condition] = []
    if study.mode == "grid":
        points = list(itertools.product(*(f.values for f in study.factors)))
        for p, point in enumerate(points):
            for rep in range(study.samples):
                i = p * study.samples + rep
                values = {f.path: _plain(v) for f, v in zip(study.factors, point, strict=True)}  # same length  # pragma: no mutate
                out.append(Condition(i, condition_seed(study.seed, i), values))
        return out
    for i in range(study.samples):
        rng = np.random.default_rng(_seed_sequence(study.seed, i).spawn(1)[0])  # [0]: any n  # pragma: no mutate
        values = {f.path: _draw(f, rng) for f in study.factors}
        out.append(Condition(i, condition_seed(study.seed, i), values))
    return out


def condition_scenario(base: Scenario, cond: Condition) -> Scenario:
    """The scenario of one condition: the base with the scenario factors' values and the seed
    set (controller factors do not change the scenario)."""
    return base.with_overrides({**split_values(cond.values)[0], "seed": cond.seed})


def run_values(values: dict[str, Any], controller: str) -> dict[str, Any]:
    """The factor values of a condition that apply to ``controller``'s run: the scenario
    factors and that controller's own fields."""
    prefix = f"controllers.{controller}."
    return {k: v for k, v in values.items()
            if not k.startswith("controllers.") or k.startswith(prefix)}  # fmt: skip


def controller_params(study: Study, scenario: Scenario, controller: str, fields: dict[str, Any]):
    """The parameters of ``controller`` in a run of ``scenario``: its default gains for the
    scenario's robot (:func:`tdsmc.sim.controller_for`) with the study's fixed controller
    overrides and the run's controller factor values (``fields``) set, checked (a proposed
    controller's J_bar against the TDE condition). None when the study sets none of its fields
    (the run uses the name). Raises ControllerError / ScenarioError."""
    from ..sim import controller_for

    merged = {**study.controller_overrides.get(controller, {}), **fields}
    if not merged:
        return None
    params = apply_controller_fields(controller_for(scenario, controller), merged, scenario.n_dof)
    return controller_for(scenario, params)


def make_plan(study: Study, *, max_reported: int = 20) -> Plan:
    """Build every condition's scenario and pre-flight it (:func:`tdsmc.preflight`).

    A condition that does not pass refuses the whole study before any run starts: the
    :class:`StudyError` names each such condition (index, factor values) and the pre-flight
    message (the first ``max_reported`` conditions, then a count).
    """
    from ..controllers import ControllerError

    conds = conditions(study)
    ctrl_params: dict[str, Any] = {}
    scenarios: list[Scenario] = []
    problems: list[str] = []
    n_bad = 0
    for c in conds:
        what = ", ".join(f"{k} = {_show(v)}" for k, v in c.values.items()) or "no factors"
        try:
            sc = condition_scenario(study.base, c)
            if sc.n_dof != study.base.n_dof:  # defensive: the schema refuses it first  # pragma: no mutate
                raise ScenarioError([f"the robot has {sc.n_dof} joints; expected "
                                     f"{study.base.n_dof}, as the base scenario"])  # fmt: skip
            preflight(sc)
            ctrl_fields = split_values(c.values)[1]
            for ctrl in study.controllers:
                params = controller_params(study, sc, ctrl, ctrl_fields.get(ctrl, {}))
                if params is not None:
                    ctrl_params[run_id(c.index, ctrl)] = params
        except (ScenarioError, ControllerError) as exc:
            exc_problems = (exc.problems if isinstance(exc, ScenarioError)
                            else str(exc).splitlines())  # fmt: skip
            n_bad += 1
            if n_bad <= max_reported:
                problems.extend(f"condition {c.index} ({what}): {p}" for p in exc_problems)
            scenarios.append(None)  # type: ignore[arg-type]
            continue
        scenarios.append(sc)
    if n_bad:
        if n_bad > max_reported:
            problems.append(f"... and {n_bad - max_reported} more conditions that fail")
        problems.append(f"{n_bad} of {len(conds)} sampled conditions fail the pre-flight check; "
                        "the study was not started (change the factor ranges or the base "
                        "scenario)")  # fmt: skip
        raise StudyError(problems, source=study.source)
    runs = [
        PlannedRun(run_id(c.index, ctrl), c.index, ctrl, c.seed, run_values(c.values, ctrl))
        for c in conds
        for ctrl in study.controllers
    ]
    return Plan(conds, runs, scenarios, ctrl_params)
