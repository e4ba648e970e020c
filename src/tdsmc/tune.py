"""Tuning a controller's gains with Optuna (``tdsmc tune``) and the fair equal-budget comparison.

What is tuned: the controller's declared search space (:mod:`tdsmc.controllers.search`; every
point meets the paper's conditions). The proposed law's ``J_bar`` is not tuned: it is the one
:func:`tdsmc.sim.controller_for` gives (Table 1 on the paper's robot, :mod:`tdsmc.gains`
elsewhere). On a robot other than the paper's, torque-unit gains are the space's values scaled
per joint by :func:`tdsmc.gains.gain_scale`, as the robot's default gains are.

The objective (docs/tuning.md), over a fixed list of conditions ``c = 1..C`` (scenarios)::

    J = (1/C) sum_c [ RMSE_c + w_u U_c + w_x X_c ]
    RMSE_c = mean_i RMSE_i                         (rad; the scenario's RMSE window)
    U_c    = mean_i RMS(tau_applied_i) / tau_max_i (control effort, over the same window)
    X_c    = mean_i chattering_i / tau_max_i       (RMS of tau_applied above the cutoff, 50 Hz)

with ``w_u = 1e-6 rad`` and ``w_x = 1e-5 rad`` by default (:class:`Objective`). A trial in which
any condition's run does not complete (status other than ``ok``) is a FAILED trial, not a
large number. Each trial's conditions run together through :func:`tdsmc.simulate_many` (all
cores); trials run one after another.

Storage and resumption: ``DIR/optuna.db`` (SQLite, ``load_if_exists``). Trial ``k`` (``k`` =
0, 1, ... counts the trials of the budget) is sampled by a fresh ``TPESampler`` seeded from
``(seed, k)``, and TPE reads only the completed trials, so the k-th trial's parameters depend
only on the seed and the trials before it. A tuning killed at any moment loses at most the trial
in flight (left ``RUNNING`` in the store): the rerun marks it FAILED (``interrupted``, not part
of the budget), samples its index again, and ends with exactly ``trials`` finished trials of
the budget, the same trials and the same best as an uninterrupted run.
"""

from __future__ import annotations

import csv
import hashlib
import io as _io
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import PAPER_CONTROLLERS, REGISTRY, ControllerError, ControllerParams
from .scenario import Scenario, ScenarioError, _did_you_mean, _show

__all__ = [
    "DEFAULT_CHATTERING_WEIGHT_RAD",
    "DEFAULT_EFFORT_WEIGHT_RAD",
    "Objective",
    "TuneCondition",
    "TuneError",
    "TuneSummary",
    "default_conditions",
    "evaluate",
    "fair_comparison",
    "params_builder",
    "tunable_controllers",
    "tune",
]

#: weights of the effort and chattering penalties (rad per unit of torque / torque limit)
DEFAULT_EFFORT_WEIGHT_RAD = 1e-6
DEFAULT_CHATTERING_WEIGHT_RAD = 1e-5
#: random (startup) trials before TPE models the history
N_STARTUP_TRIALS = 10
STUDY_NAME = "tdsmc-tune"
DB_NAME = "optuna.db"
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
        from . import metrics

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
    from .studies.spec import Study

    spec = study.spec
    sec = spec.study.model_copy(update={"seed": int(seed), "samples": int(samples)})
    return Study(spec.model_copy(update={"study": sec}), study.text, study.base, study.source)


def study_conditions(study, seed: int | None = None, samples: int | None = None):
    """The conditions of a study (its factors sampled as ``tdsmc study run`` does, each
    pre-flighted), optionally with another seed and number of samples."""
    from .studies.plan import make_plan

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
    from . import gains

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
    from .controllers import controller_class
    from .gains import TORQUE_GAINS
    from .sim import controller_for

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
    from .sim import simulate_many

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


# ------------------------------------------------------------------------------ output folders


def _foreign(d: Path, depth: int = 1) -> list[str]:
    out = []
    for p in sorted(d.iterdir()):
        if p.is_dir() and depth > 0 and p.name in REGISTRY:
            out += [f"{p.name}/{f}" for f in _foreign(p, depth - 1)]
        elif p.is_file() and (p.name in TUNE_FILES or (p.name.startswith(".")
                                                       and p.name.endswith(".tmp"))):  # fmt: skip
            continue
        else:
            out.append(p.name + ("/" if p.is_dir() else ""))
    return out


def tune_dir_problems(path, option: str = "--out") -> list[str]:
    """Why ``path`` cannot hold a tuning: it may not exist (created), be empty, or hold a
    tuning (``optuna.db``, ``best.toml``, ``trials.csv``, ``tune.json``, per-controller
    folders of those); anything else is refused, never deleted."""
    from .io import link_problems, output_dir_problems

    if path not in (None, "") and link_problems(path, option):
        return link_problems(path, option)
    p = Path(os.path.realpath(os.fspath(path))) if path not in (None, "") else None
    if p is None or not p.exists() or not p.is_dir():
        return output_dir_problems(path, option)
    if not os.access(p, os.W_OK | os.X_OK):
        return [f"{option}: {str(p)!r} is not writable"]
    foreign = _foreign(p)
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5
                                          else "")  # fmt: skip
        return [f"{option}: {str(p)!r} holds files that are not part of a tdsmc tuning "
                f"({shown}); expected a new or empty folder, or one holding a tuning to resume "
                "(refusing to delete them)"]  # fmt: skip
    return []


def _remove_tuning(d: Path) -> None:
    """``--restart``: delete what a tuning wrote in ``d`` (only the tuning's own files)."""
    if not d.is_dir():
        return
    for p in d.iterdir():
        if p.is_file() and (p.name in TUNE_FILES or p.name.endswith(".tmp")):
            p.unlink()
        elif p.is_dir() and p.name in REGISTRY:
            _remove_tuning(p)
            if not any(p.iterdir()):
                p.rmdir()


# ------------------------------------------------------------------------------------ tuning


@dataclass
class TuneJob:
    """One controller's tuning, fully checked: what :func:`run_job` needs."""

    controller: str
    out: Path
    conditions: list[TuneCondition]
    trials: int
    seed: int
    workers: int | None
    objective: Objective
    start: ControllerParams
    scale: np.ndarray | None
    build: Any
    source: dict[str, Any]
    config: dict[str, Any] = field(default_factory=dict)
    config_hash: str = ""


@dataclass
class TuneSummary:
    controller: str
    out: Path
    n_trials: int  # the budget
    n_run: int  # trials evaluated by this call
    n_complete: int
    n_diverged: int
    n_interrupted: int
    best_value: float | None
    best_index: int | None
    best_params: ControllerParams | None
    wall_time_s: float


def _optuna():
    try:
        import optuna
    except ImportError:  # pragma: no cover - optuna is a dependency of the tune extra
        raise TuneError(["tdsmc tune needs optuna: pip install 'tdsmc[tune]'"]) from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def _distributions(space):
    optuna = _optuna()
    from .controllers.search import Float

    dist = optuna.distributions
    out = {}
    for d in space.dims:
        if isinstance(d, Float):
            out[d.name] = dist.FloatDistribution(d.low, d.high, log=d.log)
        else:
            out[d.name] = dist.CategoricalDistribution(list(d.choices))
    return out


def _trial_seed(seed: int, index: int) -> int:
    """The seed of the sampler that draws trial ``index`` (a 32-bit integer)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def make_job(controller: str, conditions: list[TuneCondition], *, trials: int, out, seed: int,
             workers: int | None, objective: Objective, source: dict) -> TuneJob:  # fmt: skip
    """Build and check one controller's tuning (raises ControllerError for a controller
    without a space or gains that cannot be scaled)."""
    cls = REGISTRY[controller]
    base = conditions[0].scenario
    start, scale, build = params_builder(controller, base)
    build(cls.search_space.centre())  # a space that does not fit this robot fails here
    job = TuneJob(controller, Path(out), conditions, int(trials), int(seed), workers, objective,
                  start, scale, build, source)  # fmt: skip
    job.config = {
        "controller": controller,
        "source": source,
        "conditions": [c.describe() for c in conditions],
        "seed": int(seed),
        "sampler": {"name": "TPESampler", "n_startup_trials": N_STARTUP_TRIALS,
                    "seed_of_trial_k": "SeedSequence([seed, k]).generate_state(1)[0]"},  # fmt: skip
        "objective": objective.describe(),
        "search_space": cls.search_space.describe(),
        "not_tuned": cls.search_space.not_tuned,
        "start_params": start.table(),
        "torque_scale": None if scale is None else [float(x) for x in scale],
    }
    # what makes the trials: not how the source was named (a path may be written two ways)
    h = hashlib.sha256(json.dumps({k: v for k, v in job.config.items() if k != "source"},
                                  sort_keys=True).encode())  # fmt: skip
    for c in conditions:
        h.update(c.scenario.to_toml().encode())
    job.config_hash = h.hexdigest()
    return job


def _open_study(job: TuneJob, restart: bool):
    optuna = _optuna()
    job.out.mkdir(parents=True, exist_ok=True)
    db = job.out / DB_NAME
    if restart:
        _remove_tuning(job.out)
    storage = f"sqlite:///{db}"
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, load_if_exists=True,
                                direction="minimize")  # fmt: skip
    stored = study.user_attrs.get("config_hash")
    if stored is None and not study.trials:
        study.set_user_attr("config_hash", job.config_hash)
        study.set_user_attr("config", json.dumps(job.config))
    elif stored != job.config_hash:
        raise TuneError([
            f"--out: {str(db)!r} holds a different tuning (another controller, conditions, "
            "objective, seed or search space); expected the same command to resume, another "
            "--out, or --restart to discard it and start over"
        ])  # fmt: skip
    return study


def _outcome(t) -> str:
    """ok | diverged | interrupted | error | running, of a stored trial."""
    from optuna.trial import TrialState

    if t.state == TrialState.COMPLETE:
        return "ok"
    if t.state == TrialState.RUNNING:
        return "running"
    out = t.user_attrs.get("outcome")
    if t.state == TrialState.FAIL and out == "diverged":
        return "diverged"
    return "error" if out == "error" else "interrupted"


def _budget(study) -> list:
    """The finished trials of the budget (complete or diverged), by index."""
    ts = [t for t in study.get_trials(deepcopy=False) if _outcome(t) in ("ok", "diverged")]
    return sorted(ts, key=lambda t: t.user_attrs.get("index", t.number))


def _command_line() -> str:
    """The command as typed (``python -m tdsmc`` shown as ``tdsmc``)."""
    import shlex

    argv = list(sys.argv)
    if argv and Path(argv[0]).name == "__main__.py" and Path(argv[0]).parent.name == "tdsmc":
        argv[0] = "tdsmc"
    return shlex.join(argv)


def _progress(enabled: bool, text: str) -> None:
    if enabled:
        print(text, file=sys.stderr, flush=True)


def run_job(job: TuneJob, *, restart: bool = False, progress: bool = True) -> TuneSummary:
    """Run (or resume) one controller's tuning into ``job.out`` and write its files."""
    optuna = _optuna()
    from optuna.trial import TrialState

    t0 = time.perf_counter()
    study = _open_study(job, restart)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(t.number, state=TrialState.FAIL)  # killed mid-trial: interrupted
    space = REGISTRY[job.controller].search_space
    dists = _distributions(space)
    _write_json(job, study, "running", time.perf_counter() - t0)
    done = len(_budget(study))
    n_run = 0
    last = 0.0
    for k in range(done, job.trials):
        study.sampler = optuna.samplers.TPESampler(seed=_trial_seed(job.seed, k),
                                                   n_startup_trials=N_STARTUP_TRIALS)  # fmt: skip
        trial = study.ask(fixed_distributions=dists)
        trial.set_user_attr("index", k)
        ts = time.perf_counter()
        try:
            ctrl = job.build(trial.params)
            ev = evaluate(ctrl, job.conditions, job.objective, job.workers)
        except BaseException as exc:
            trial.set_user_attr("outcome", "error")
            trial.set_user_attr("message", f"{type(exc).__name__}: {exc}"[:2000])
            study.tell(trial, state=TrialState.FAIL)
            raise
        trial.set_user_attr("duration_s", time.perf_counter() - ts)
        if ev["ok"]:
            for key in ("rmse_rad", "effort", "chattering"):
                trial.set_user_attr(key, ev[key])
            trial.set_user_attr("per_condition", [p["value"] for p in ev["per_condition"]])
            study.tell(trial, ev["value"])
        else:
            f = ev["failure"]
            trial.set_user_attr("outcome", "diverged")
            trial.set_user_attr("failed_condition", f["condition"])
            trial.set_user_attr("message", f"{f['status']}: {f['message']}")
            study.tell(trial, state=TrialState.FAIL)
        n_run += 1
        now = time.monotonic()
        if progress and (now - last >= 1.0 or k + 1 == job.trials):
            last = now
            best = _best(study)
            b = "none yet" if best is None else f"{best.value:.4g}"
            v = f"{ev['value']:.4g}" if ev["ok"] else "failed (diverged)"
            _progress(True, f"tune {job.controller}: trial {k + 1}/{job.trials}: {v}; best {b}")
    return _finish(job, study, n_run, time.perf_counter() - t0)


def _best(study):
    from optuna.trial import TrialState

    done = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    if not done:
        return None
    return min(done, key=lambda t: (t.value, t.user_attrs.get("index", t.number)))


def _finish(job: TuneJob, study, n_run: int, wall: float) -> TuneSummary:
    from .io import atomic_write_text
    from .params import save_params

    budget = _budget(study)
    allt = study.get_trials(deepcopy=False)
    outcomes = [_outcome(t) for t in allt]
    best = _best(study)
    best_params = None
    if best is not None:
        best_params = job.build(best.params)
        header = (
            f"tdsmc tune: the best of {len(budget)} trials of {job.controller!r} "
            f"(trial {best.user_attrs.get('index')}, objective J = {best.value:.6g}; "
            "docs/tuning.md).\nConditions: " + _source_text(job.source) + ".\n"
            "Use: tdsmc simulate --params best.toml --out DIR (or tdsmc.load_params)."
        )
        save_params(best_params, job.out / "best.toml", header)
    atomic_write_text(job.out / "trials.csv", _trials_csv(allt, REGISTRY[job.controller]))
    _write_json(job, study, "complete", wall, best=best, best_params=best_params)
    return TuneSummary(job.controller, job.out, job.trials, n_run, outcomes.count("ok"),
                       outcomes.count("diverged"), outcomes.count("interrupted"),
                       None if best is None else float(best.value),
                       None if best is None else best.user_attrs.get("index"),
                       best_params, wall)  # fmt: skip


def _source_text(source: dict) -> str:
    if source.get("study"):
        return f"the {source['n_conditions']} sampled conditions of {source['study']}"
    return f"the {source['n_conditions']} default conditions of scenario {source['scenario']!r}"


def _trials_csv(trials, cls) -> str:
    names = list(cls.search_space.names)
    cols = ["index", "number", "outcome", "value", "rmse_rad", "effort", "chattering", *names,
            "failed_condition", "message", "duration_s"]  # fmt: skip
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for t in sorted(trials, key=lambda t: t.number):
        ua = t.user_attrs
        row = [ua.get("index"), t.number, _outcome(t), t.value if t.values else None,
               ua.get("rmse_rad"), ua.get("effort"), ua.get("chattering"),
               *[t.params.get(n) for n in names], ua.get("failed_condition"), ua.get("message"),
               ua.get("duration_s")]  # fmt: skip
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
    return buf.getvalue()


def _write_json(job: TuneJob, study, status: str, wall: float, best=None, best_params=None):
    from .io import atomic_write_json, versions

    allt = study.get_trials(deepcopy=False)
    outcomes = [_outcome(t) for t in allt]
    doc = {
        "format": "tdsmc-tune",
        "status": status,
        "status_note": "complete: every trial of the budget finished and best.toml, trials.csv "
        "are written; running: a tuning is under way or was killed (rerun the same command to "
        "resume)",
        "controller": job.controller,
        "command_line": _command_line(),
        "trials": job.trials,
        "n_finished_in_budget": len(_budget(study)),
        "n_complete": outcomes.count("ok"),
        "n_diverged": outcomes.count("diverged"),
        "n_interrupted": outcomes.count("interrupted"),
        "workers": job.workers,
        "storage": f"sqlite:///{DB_NAME} (Optuna study {STUDY_NAME!r})",
        "config_hash": job.config_hash,
        **job.config,
        "best": None,
        "versions": {**versions(), "optuna": _optuna().__version__},
        "wall_time_s": wall,
    }
    if best is not None:
        doc["best"] = {
            "index": best.user_attrs.get("index"),
            "value": float(best.value),
            "rmse_rad": best.user_attrs.get("rmse_rad"),
            "effort": best.user_attrs.get("effort"),
            "chattering": best.user_attrs.get("chattering"),
            "point": dict(best.params),
            "params": best_params.table(),
        }
    atomic_write_json(job.out / "tune.json", doc)


# --------------------------------------------------------------------------- the whole command


def _resolve_source(scenario, study_path, problems: list[str]):
    """``(conditions, source, study, tune_section)`` or Nones with problems appended."""
    from .scenario import load_scenario
    from .studies.spec import StudyError, load_study

    if scenario is not None and study_path is not None:
        problems.append("--scenario, --study: give one of them, not both")
        return None, None, None, None
    if study_path is not None:
        try:
            study = load_study(study_path)
        except StudyError as exc:
            problems.extend(str(exc).splitlines())
            return None, None, None, None
        sec, sp = tune_section(study)
        problems.extend(f"{study_path}: {p}" for p in sp)
        try:
            conds = study_conditions(study)
        except StudyError as exc:
            problems.extend(str(exc).splitlines())
            return None, None, study, sec
        source = {"study": str(study_path), "study_hash": study.hash, "scenario": None,
                  "n_conditions": len(conds)}  # fmt: skip
        return conds, source, study, sec
    if isinstance(scenario, Scenario):
        sc, name = scenario, scenario.name
    else:
        name = "paper" if scenario is None else str(scenario)
        try:
            sc = load_scenario(name)
        except ScenarioError as exc:
            problems.extend(str(exc).splitlines())
            return None, None, None, None
    conds = default_conditions(sc)
    source = {"study": None, "study_hash": None, "scenario": name, "n_conditions": len(conds)}
    return conds, source, None, None


def plan(controller: str, *, scenario=None, study=None, trials: int | None = None, out,
         seed: int | None = None, workers: int | None = None, objective: Objective | None = None,
         restart: bool = False) -> tuple[list[TuneJob], Any, TuneSection | None]:  # fmt: skip
    """Check everything ``tdsmc tune`` is given, before any work: ``(jobs, study, [tune])``.
    ``controller`` is a name or ``"all"`` (the study's controllers, else the paper's four);
    raises one :class:`TuneError` with every problem. A folder holding another tuning is
    refused unless ``restart`` (which :func:`run_job` then discards)."""
    problems: list[str] = []
    _optuna()
    conds, source, st, sec = _resolve_source(scenario, study, problems)
    if controller == "all":
        names = list(st.controllers) if st is not None else list(PAPER_CONTROLLERS)
    else:
        names = [controller]
    for n in names:
        if n not in REGISTRY:
            problems.append(f"--controller: got {_show(n)}; expected 'all' or one of "
                            f"{', '.join(tunable_controllers())}"
                            f"{_did_you_mean(n, [*REGISTRY, 'all'])}")  # fmt: skip
        elif REGISTRY[n].search_space is None:
            problems.append(f"--controller: {n!r} declares no search space; expected one of "
                            f"{', '.join(tunable_controllers())}")  # fmt: skip
    if trials is None and sec is not None:
        trials = sec.trials
    tune_bad = st is not None and getattr(st.spec, "tune", None) is not None and sec is None
    if trials is None:
        if not tune_bad:  # (a bad [tune] table is reported already)
            problems.append("--trials: missing; expected an integer >= 1 (or trials in the "
                            "study file's [tune] table)")  # fmt: skip
    elif isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        problems.append(f"--trials: got {_show(trials)}; expected an integer >= 1")
    if seed is None:
        seed = sec.seed if sec is not None and sec.seed is not None else 0
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        problems.append(f"--seed: got {_show(seed)}; expected an integer >= 0 and < 2**63")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        problems.append(f"--workers: got {_show(workers)}; expected an integer >= 1")
    problems += tune_dir_problems(out, "--out")
    if objective is None:
        objective = Objective() if sec is None else Objective(sec.effort_weight_rad,
                                                              sec.chattering_weight_rad)  # fmt: skip
    if problems:
        raise TuneError(problems)
    jobs = []
    for n in names:
        d = Path(out) if len(names) == 1 and controller != "all" else Path(out) / n
        try:
            jobs.append(make_job(n, conds, trials=trials, out=d, seed=seed, workers=workers,
                                 objective=objective, source=source))  # fmt: skip
        except (ControllerError, ScenarioError) as exc:
            problems.extend(f"--controller {n}: {ln}" for ln in str(exc).splitlines())
    if problems:
        raise TuneError(problems)
    for j in jobs:  # a folder holding another tuning is refused before any trial runs
        db = j.out / DB_NAME
        if db.exists() and not restart:
            s = _optuna().load_study(study_name=STUDY_NAME, storage=f"sqlite:///{db}")
            stored = s.user_attrs.get("config_hash")
            if stored is not None and stored != j.config_hash:
                problems.append(
                    f"--out: {str(db)!r} holds a different tuning (another controller, "
                    "conditions, objective, seed or search space); expected the same command "
                    "to resume, another --out, or --restart to discard it and start over"
                )
    if problems:
        raise TuneError(problems)
    return jobs, st, sec


def tune(controller: str, *, scenario=None, study=None, trials: int | None = None, out,
         seed: int | None = None, workers: int | None = None, restart: bool = False,
         progress: bool = True, objective: Objective | None = None) -> list[TuneSummary]:  # fmt: skip
    """Tune ``controller`` (a name or ``"all"``) on ``scenario`` (its default conditions) or
    ``study`` (a study file: its sampled conditions and its ``[tune]`` table) with ``trials``
    Optuna trials into folder ``out`` (one sub-folder per controller for ``"all"``); resumable.
    Writes ``best.toml``, ``trials.csv``, ``tune.json`` and ``optuna.db``. With ``"all"`` and a
    study whose ``[tune]`` table names held-out conditions, also runs :func:`compare` and
    writes ``comparison.json`` and ``comparison.csv``."""
    jobs, st, sec = plan(controller, scenario=scenario, study=study, trials=trials, out=out,
                         seed=seed, workers=workers, objective=objective,
                         restart=restart)  # fmt: skip
    summaries = [run_job(j, restart=restart, progress=progress) for j in jobs]
    if controller == "all" and st is not None and sec is not None and sec.holdout_seed is not None:
        compare(st, sec, jobs, summaries, out, workers=workers, progress=progress)
    return summaries


# ------------------------------------------------------------------------- the fair comparison


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


def compare(study, sec: TuneSection, jobs: list[TuneJob], summaries: list[TuneSummary], out, *,
            workers: int | None = None, progress: bool = True) -> dict:  # fmt: skip
    """Evaluate every tuned controller (its ``best.toml``, loaded back) beside its paper gains
    (the controller tuning started from) on the held-out conditions (the study's factors with
    ``holdout_seed`` and ``holdout_samples``): paired, the same conditions for all. Writes
    ``comparison.json`` and ``comparison.csv`` into ``out`` and returns the JSON document."""
    from .io import atomic_write_json, atomic_write_text, versions
    from .params import load_params
    from .sim import simulate_many

    t0 = time.perf_counter()
    held = study_conditions(study, sec.holdout_seed, sec.holdout_samples)
    objective = jobs[0].objective
    gainsets = []
    for j, s in zip(jobs, summaries, strict=True):
        tuned = load_params(j.out / "best.toml") if s.best_params is not None else None
        gainsets.append((j.controller, "paper", j.start))
        if tuned is not None:
            gainsets.append((j.controller, "tuned", tuned))
    _progress(progress, f"tune: evaluating {len(gainsets)} gain sets on {len(held)} held-out "
                        "conditions")  # fmt: skip
    jobs_ = [(c.scenario, g) for c in held for (_, _, g) in gainsets]
    results = simulate_many(jobs_, n_workers=workers)
    rows = []
    it = iter(results)
    for c in held:
        for name, which, _ in gainsets:
            res = next(it)
            row = {"condition": c.label, "seed": c.scenario.seed, "controller": name,
                   "gains": which, "status": res.status}  # fmt: skip
            if res.status == "ok":
                row.update(objective.terms(res, c.scenario))
            rows.append(row)
    summary: dict[str, dict] = {}
    for name, which, _ in gainsets:
        mine = [r for r in rows if r["controller"] == name and r["gains"] == which]
        ok = [r for r in mine if r["status"] == "ok"]
        entry = {"n": len(mine), "n_ok": len(ok)}
        for k in ("rmse_rad", "effort", "chattering", "value"):
            vals = [r[k] for r in ok]
            entry[k] = float(np.mean(vals)) if vals else None
            entry[f"{k}_median"] = float(np.median(vals)) if vals else None
            entry[f"{k}_max"] = float(np.max(vals)) if vals else None
        summary.setdefault(name, {})[which] = entry
    for name, d in summary.items():
        if "tuned" in d:
            pairs = [(p, t) for p, t in zip(
                [r for r in rows if r["controller"] == name and r["gains"] == "paper"],
                [r for r in rows if r["controller"] == name and r["gains"] == "tuned"],
                strict=True) if p["status"] == t["status"] == "ok"]  # fmt: skip
            d["tuned_better_value"] = sum(t["value"] < p["value"] for p, t in pairs)
            d["tuned_better_rmse"] = sum(t["rmse_rad"] < p["rmse_rad"] for p, t in pairs)
            d["n_pairs"] = len(pairs)
    eval_wall = time.perf_counter() - t0
    try:
        load = [float(x) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        load = None
    doc = {
        "format": "tdsmc-fair-comparison",
        "command_line": _command_line(),
        "study": study.source,
        "study_hash": study.hash,
        "controllers": [j.controller for j in jobs],
        "trials_per_controller": jobs[0].trials,
        "seed": jobs[0].seed,
        "n_tuning_conditions": len(jobs[0].conditions),
        "tuning_conditions": [c.describe() for c in jobs[0].conditions],
        "study_seed": study.seed,
        "holdout_seed": sec.holdout_seed,
        "n_holdout_conditions": len(held),
        "holdout_conditions": [c.describe() for c in held],
        "objective": objective.describe(),
        "tuning": {s.controller: {"best_value": s.best_value, "best_index": s.best_index,
                                  "n_complete": s.n_complete, "n_diverged": s.n_diverged,
                                  "wall_time_s": s.wall_time_s, "n_run": s.n_run}
                   for s in summaries},  # fmt: skip
        "tuned_params": {s.controller: None if s.best_params is None else s.best_params.table()
                         for s in summaries},  # fmt: skip
        "summary": summary,
        "evaluation_wall_time_s": eval_wall,
        "machine": {"cpu": _cpu_model(), "logical_cpus": os.cpu_count(),
                    "load_1_5_15_min_at_end": load},  # fmt: skip
        "versions": {**versions(), "optuna": _optuna().__version__},
    }
    out = Path(out)
    atomic_write_json(out / "comparison.json", doc)
    buf = _io.StringIO()
    cols = ["condition", "seed", "controller", "gains", "status", "rmse_rad", "effort",
            "chattering", "value"]  # fmt: skip
    w = csv.DictWriter(buf, cols, lineterminator="\n", restval="")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(out / "comparison.csv", buf.getvalue())
    return doc


def fair_comparison(study_path, out, *, trials=None, seed=None, workers=None, restart=False,
                    progress=True) -> dict:  # fmt: skip
    """``tdsmc tune --study STUDY --controller all --out OUT``: tune every controller of the
    study with the same budget and objective, then :func:`compare` on held-out conditions.
    Returns the ``comparison.json`` document."""
    tune("all", study=study_path, trials=trials, out=out, seed=seed, workers=workers,
         restart=restart, progress=progress)  # fmt: skip
    from .io import loads_strict

    p = Path(out) / "comparison.json"
    if not p.exists():
        raise TuneError([f"{study_path}: no held-out evaluation; expected holdout_seed and "
                         "holdout_samples in its [tune] table"])  # fmt: skip
    return loads_strict(p.read_text(encoding="utf-8"))
