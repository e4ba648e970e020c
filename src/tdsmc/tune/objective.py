"""What a tuning optimises: the objective (:class:`Objective`, the formula in
:mod:`tdsmc.tune` and docs/tuning.md), the conditions it is evaluated on, the controller
parameters of a point of the search space (:func:`params_builder`), one evaluation
(:func:`evaluate`) and the study file's ``[tune]`` table."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers import REGISTRY, ControllerError, ControllerParams
from ..scenario import Scenario, ScenarioError
from ..scenario.errors import _did_you_mean, _show

#: weights of the effort and chattering penalties (rad per unit of torque / torque limit)
DEFAULT_EFFORT_WEIGHT_RAD = 1e-6
DEFAULT_CHATTERING_WEIGHT_RAD = 1e-5
#: random (startup) trials before TPE models the history
N_STARTUP_TRIALS = 10
STUDY_NAME = "tdsmc-tune"
DB_NAME = "optuna.db"
#: the advisory lock a running tuning holds on its folder (:class:`tdsmc.studies.store.StudyLock`;
#: a file a tuning folder may hold, never deleted by ``--restart``)
TUNE_LOCK = "tune.lock"
#: files a tuning folder may hold (and, for ``--controller all``, one such folder per controller)
TUNE_FILES = frozenset({DB_NAME, f"{DB_NAME}-journal", f"{DB_NAME}-wal", f"{DB_NAME}-shm",
                        "best.toml", "trials.csv", "tune.json", "comparison.json",
                        "comparison.csv"})  # fmt: skip
FORMULA = (
    "J = (1/C) sum_c [RMSE_c + w_u U_c + w_x X_c], RMSE_c = mean over joints of RMSE_i (rad) "
    "over the scenario's RMSE window, U_c = mean over joints of RMS(tau_applied_i) / tau_max_i "
    "over that window (control effort), X_c = mean over joints of chattering_i / tau_max_i "
    "(RMS of tau_applied_i above the chattering cutoff, over that window); a trial with any run "
    "not ok is FAILED"
)


class TuneError(ScenarioError):
    """Invalid tuning input (options, a study's ``[tune]`` table, an output folder holding
    something else); ``problems`` holds one line per problem."""


# ------------------------------------------------------------------------------------ objective


@dataclass(frozen=True)
class Objective:
    """The tuning objective (module docstring); weights in rad per unit of normalised torque."""

    effort_weight_rad: float = DEFAULT_EFFORT_WEIGHT_RAD
    chattering_weight_rad: float = DEFAULT_CHATTERING_WEIGHT_RAD

    def terms(self, res, scenario: Scenario) -> dict[str, float]:
        """``rmse_rad``, ``effort``, ``chattering`` and ``value`` of one completed run."""
        from .. import metrics

        w0, w1 = scenario.metrics.rmse_window_s
        tau_max = scenario.tau_max_array()
        rmse = float(np.mean(metrics.rmse(res.t, res.e, w0, w1)))
        effort = float(np.mean(metrics.rmse(res.t, res.tau_applied, w0, w1) / tau_max))
        cut = scenario.metrics.chattering_cutoff_hz
        chat = float(np.mean(metrics.chattering(res.t, res.tau_applied, w0, w1, cut) / tau_max))
        value = rmse + self.effort_weight_rad * effort + self.chattering_weight_rad * chat
        return {"rmse_rad": rmse, "effort": effort, "chattering": chat, "value": value}

    def describe(self) -> dict[str, Any]:
        return {"formula": FORMULA, "effort_weight_rad": self.effort_weight_rad,
                "chattering_weight_rad": self.chattering_weight_rad}  # fmt: skip


@dataclass(frozen=True)
class TuneCondition:
    """One condition of the objective: a label, the values that made it, and its scenario."""

    label: str
    values: dict[str, Any]
    scenario: Scenario

    def describe(self) -> dict[str, Any]:
        return {"label": self.label, "values": self.values, "seed": self.scenario.seed}


def default_conditions(scenario: Scenario) -> list[TuneCondition]:
    """The conditions of ``tdsmc tune --scenario S`` (docs/tuning.md): the scenario as given;
    its disturbance 1.5 times larger; the baselines' nominal model 0.85 times its scales (a
    larger model error); the initial offset reversed. Each keeps the scenario's seed."""
    out = [TuneCondition("as given", {}, scenario)]
    terms = scenario.disturbance.terms
    if terms:
        v = {f"disturbance.terms.{i}.amplitude": 1.5 * t.amplitude for i, t in enumerate(terms)}
        out.append(TuneCondition("disturbance x 1.5", v, scenario.with_overrides(v)))
    u = scenario.uncertainty
    v = {"uncertainty.inertia_scale": 0.85 * u.inertia_scale,
         "uncertainty.coriolis_scale": 0.85 * u.coriolis_scale,
         "uncertainty.gravity_scale": 0.85 * u.gravity_scale}  # fmt: skip
    out.append(TuneCondition("nominal model x 0.85", v, scenario.with_overrides(v)))
    v = {"initial.q_offset_rad": [-x for x in scenario.initial.q_offset_rad]}
    out.append(TuneCondition("initial offset reversed", v, scenario.with_overrides(v)))
    return out


def _with_seed(study, seed: int, samples: int):
    """The study with another ``[study] seed`` and ``samples`` (held-out conditions)."""
    from ..studies.spec import Study

    spec = study.spec
    sec = spec.study.model_copy(update={"seed": int(seed), "samples": int(samples)})
    return Study(spec.model_copy(update={"study": sec}), study.text, study.base, study.source)


def study_conditions(study, seed: int | None = None, samples: int | None = None):
    """The conditions of a study (its factors sampled as ``tdsmc study run`` does, each
    pre-flighted), optionally with another seed and number of samples."""
    from ..studies.plan import make_plan

    if seed is not None or samples is not None:
        study = _with_seed(study, study.seed if seed is None else seed,
                           study.samples if samples is None else samples)  # fmt: skip
    plan = make_plan(study)
    out = []
    for cond, sc in zip(plan.conditions, plan.scenarios, strict=True):
        label = f"condition {cond.index}"
        out.append(TuneCondition(label, dict(cond.values), sc))
    return out


# ------------------------------------------------------------------------ parameters of a point


def tunable_controllers() -> list[str]:
    """Registered controllers that declare a search space."""
    return [n for n, c in REGISTRY.items() if c.search_space is not None]


def _is_paper_robot(scenario: Scenario) -> bool:
    return scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints


def torque_scale(name: str, scenario: Scenario) -> np.ndarray | None:
    """Per-joint factor of ``name``'s torque-unit gains on the scenario's robot (None on the
    paper's robot, whose ranges the spaces are written for): :func:`tdsmc.gains.gain_scale`
    of the J_bar :func:`tdsmc.gains.choose_j_bar` gives, as for the default gains."""
    from .. import gains

    if _is_paper_robot(scenario) or name not in gains.TORQUE_GAINS:
        return None
    _, Ms = gains.mass_along_reference(scenario, true_plant=False)
    J, worst = gains.choose_j_bar(Ms)
    if not worst < 1.0:
        raise ControllerError(
            f"no J_bar meets the TDE condition on {scenario.name!r} (best {worst:.4g}); "
            "the torque gains cannot be scaled"
        )
    return gains.gain_scale(J, scenario.tau_max_array())


def params_builder(name: str, scenario: Scenario):
    """``(start, scale, build)``: the controller tuning starts from (the scenario's default
    gains, :func:`tdsmc.sim.controller_for`), the torque scale (:func:`torque_scale`) and
    ``build(values) -> ControllerParams`` for a point of the space (the space's fields over
    ``start``'s; torque-unit gains scaled)."""
    from ..controllers import controller_class
    from ..gains import TORQUE_GAINS
    from ..sim import controller_for

    cls = controller_class(name)
    space = cls.search_space
    if space is None:
        raise ControllerError(
            f"controller: {name!r} declares no search space; expected one of "
            f"{', '.join(tunable_controllers())}"
        )
    start = controller_for(scenario, name)
    scale = torque_scale(name, scenario)
    base = start.model_dump()

    def build(values) -> ControllerParams:
        fields_ = space.fields(values)
        if scale is not None:
            for f in TORQUE_GAINS.get(name, ()):
                if f in fields_:
                    fields_[f] = tuple(float(fields_[f] * s) for s in scale)
        return cls(**{**base, **fields_})

    return start, scale, build


# ----------------------------------------------------------------------------------- evaluation


def evaluate(ctrl: ControllerParams, conditions: Sequence[TuneCondition],
             objective: Objective | None = None, workers: int | None = None) -> dict:
    """Run ``ctrl`` on every condition (one :func:`tdsmc.simulate_many` call) and return
    ``{"ok", "value", "rmse_rad", "effort", "chattering", "per_condition", "failure"}``:
    ``ok`` False (and ``value`` None) when a run did not complete; ``failure`` then names it."""
    from ..sim import simulate_many

    objective = objective or Objective()
    results = simulate_many([(c.scenario, ctrl) for c in conditions], n_workers=workers)
    per = []
    failure = None
    for c, res in zip(conditions, results, strict=True):
        if res.status != "ok":
            per.append({"label": c.label, "status": res.status})
            if failure is None:
                failure = {"condition": c.label, "status": res.status, "message": res.message}
            continue
        t = objective.terms(res, c.scenario)
        if not all(math.isfinite(x) for x in t.values()):
            per.append({"label": c.label, "status": "no value"})
            if failure is None:
                failure = {"condition": c.label, "status": "no value",
                           "message": "a metric of the run is not finite"}  # fmt: skip
            continue
        per.append({"label": c.label, "status": "ok", **t})
    out = {"ok": failure is None, "per_condition": per, "failure": failure}
    for k in ("value", "rmse_rad", "effort", "chattering"):
        out[k] = float(np.mean([p[k] for p in per])) if failure is None else None
    return out


# ------------------------------------------------------------------------------- the [tune] table


@dataclass(frozen=True)
class TuneSection:
    """``[tune]`` of a study file: the tuning budget and the held-out evaluation.

    ``trials`` (per controller), ``seed`` (the sampler's), ``holdout_seed`` and
    ``holdout_samples`` (the held-out conditions: the study's factors with another seed),
    ``effort_weight_rad`` and ``chattering_weight_rad`` (:class:`Objective`)."""

    trials: int | None = None
    seed: int | None = None
    holdout_seed: int | None = None
    holdout_samples: int | None = None
    effort_weight_rad: float = DEFAULT_EFFORT_WEIGHT_RAD
    chattering_weight_rad: float = DEFAULT_CHATTERING_WEIGHT_RAD


_TUNE_INTS = {"trials": (1, "an integer >= 1"), "holdout_samples": (1, "an integer >= 1"),
              "seed": (0, "an integer >= 0 and < 2**63"),
              "holdout_seed": (0, "an integer >= 0 and < 2**63")}  # fmt: skip
_TUNE_FLOATS = ("effort_weight_rad", "chattering_weight_rad")


def tune_section(study) -> tuple[TuneSection | None, list[str]]:
    """The study's ``[tune]`` table, validated: ``(section or None, problems)``, every problem
    at once."""
    raw = getattr(study.spec, "tune", None)
    if raw is None:
        return None, []
    problems: list[str] = []
    known = [*_TUNE_INTS, *_TUNE_FLOATS]
    values: dict[str, Any] = {}
    for k, v in raw.items():
        if k in _TUNE_INTS:
            lo, what = _TUNE_INTS[k]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v < 2**63:
                problems.append(f"tune.{k}: got {_show(v)}; expected {what}")
                continue
        elif k in _TUNE_FLOATS:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                math.isfinite(v) and v >= 0
            ):
                problems.append(f"tune.{k}: got {_show(v)}; expected a finite number >= 0 (rad)")
                continue
            v = float(v)
        else:
            problems.append(f"tune.{k}: unknown key; expected one of {', '.join(known)}"
                            f"{_did_you_mean(k, known)}")  # fmt: skip
            continue
        values[k] = v
    hs = values.get("holdout_seed")
    if hs is not None and hs == study.seed:
        problems.append(f"tune.holdout_seed: got {hs}; expected a seed other than the study's "
                        f"({study.seed}), so that the held-out conditions differ from the tuning "
                        "conditions")  # fmt: skip
    if ("holdout_seed" in raw) != ("holdout_samples" in raw):
        problems.append("tune.holdout_seed, tune.holdout_samples: expected both (a held-out "
                        "evaluation) or neither")  # fmt: skip
    if problems:
        return None, problems
    return TuneSection(**values), []


