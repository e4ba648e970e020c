"""The pre-flight: every check a run needs, before any work, with every problem at once.

:func:`preflight` is what ``tdsmc check``, :func:`tdsmc.simulate`, :func:`tdsmc.simulate_many`,
the studies, the tuner and ``tdsmc reproduce`` call (through :func:`tdsmc.resolve.resolve`), so
``check`` rejects exactly what a run would. The scenario itself was validated when it was built
(:mod:`tdsmc.scenario`: fields, cross-field rules, the robot's per-joint fields); here come the
controller, the plant, the substeps, the memory of a run, the reference path and the initial
state.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import REGISTRY, ControllerError, ControllerParams
from ..reference import ReferencePathError, make_reference
from ..scenario import MAX_RUN_BYTES, SUBSTEPS_RANGE, Scenario, ScenarioError, load_scenario
from ..scenario.errors import _did_you_mean, _show
from ..scenario.files import _is_path
from ..scenario.sections import _any_on
from .feasibility import feasibility_problems, mujoco_plant_problems
from .tables import change_step

__all__ = ["PLANTS", "Problem", "check_substeps", "plant_change_problems", "preflight",
           "run_memory"]

#: The plants a run can integrate on: the compiled closed form (the FARA AT2's equations, or
#: any arm's compiled rigid-body tree) and MuJoCo.
PLANTS = ("closed-form", "mujoco")


def check_substeps(substeps: Any, name: str = "substeps") -> list[str]:
    """Problems with a ``substeps`` override (``None`` means the scenario's): it is checked
    exactly like ``[time] substeps``, an integer in :data:`SUBSTEPS_RANGE` (not a bool, not a
    float, not a string). Returns one message per problem (empty when valid)."""
    lo, hi = SUBSTEPS_RANGE
    if substeps is None:
        return []
    ok_type = isinstance(substeps, (int, np.integer)) and not isinstance(substeps, (bool, np.bool_))
    if ok_type and lo <= substeps <= hi:
        return []
    return [
        f"{name}: got {_show(substeps)}; expected an integer in {lo}..{hi} (like time.substeps) "
        "or None for the scenario's"
    ]


@dataclass(frozen=True)
class Problem:
    """A scenario resolved for running: what :func:`preflight` checked and built. The loaded
    scenario, the controller (``None`` when none was given; :func:`tdsmc.resolve.resolve` gives
    the one the run uses, with the robot's default gains), the plants, the RK4 substeps every run
    will use, the reference trajectory (already computed, cached) and the estimated memory of one
    run (bytes). The compiled loop's other inputs (initial state, friction, disturbance, sensing
    and plant tables) are built from it by :func:`tdsmc.resolve.tables.loop_tables`."""

    scenario: Scenario
    controller: Any
    plants: tuple[str, ...]
    substeps: int
    reference: Any
    run_bytes: int

    def summary(self) -> str:
        """One line: name, samples, substeps, memory per run."""
        return (
            f"{self.scenario.name}, {self.scenario.n_steps} samples, {self.substeps} substeps, "
            f"about {_fmt_bytes(self.run_bytes)} per run"
        )


@functools.cache
def _max_internals() -> int:
    """The most internal signals any shipped controller records (for the memory estimate)."""
    return max(len(c().internals) for c in REGISTRY.values())


@functools.cache
def _controller_scenario_error() -> type[ScenarioError]:
    class ControllerScenarioError(ScenarioError, ControllerError):
        """The problems of a pre-flight that include an unknown controller."""

    ControllerScenarioError.__module__ = "tdsmc.scenario"
    return ControllerScenarioError


def _fmt_bytes(n: float) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def run_memory(scenario: Scenario, plant: str = "closed-form", substeps: int | None = None,
               n_internals: int | None = None) -> dict[str, int]:  # fmt: skip
    """Estimated bytes one run allocates, by part: ``outputs`` (q, qd, tau_cmd, tau_applied and
    the controller internals, ``(n_steps, n_dof)`` float64 each; with sensor or actuator models
    on also the readings, the joint torque and the noise samples), ``reference`` (t, the tool
    point's x, xd, xdd, ``(n_steps, 3)`` each for a Cartesian path and empty for a joint task,
    and q, qd, qdd, ``(n_steps, n_dof)`` each) and ``disturbance_table`` (closed-form plant only:
    ``3 n_dof`` float64 per RK4 substep, :func:`tdsmc.plant.disturbance_table`; with the random
    disturbance on, on either plant, also its own table and the work arrays of its inverse FFT,
    20 float64 per substep and joint). ``n_internals`` defaults to the most any shipped
    controller records, so that the estimate does not depend on the controller."""

    n, n_steps = scenario.n_dof, scenario.n_steps
    x_width = 3 if scenario.reference is not None else 0  # a Cartesian path's tool point
    sub = scenario.time.substeps if substeps is None else int(substeps)
    if n_internals is None:
        n_internals = _max_internals()
    parts = {
        "outputs": 8 * n_steps * n * (4 + max(n_internals, 1)),
        "reference": 8 * n_steps * (1 + 3 * x_width + 3 * n),
        "disturbance_table": (8 * 3 * n * max(n_steps - 1, 0) * sub
                              if plant == "closed-form" else 0),  # fmt: skip
    }
    sen = scenario.sensors
    if sen.active or scenario.actuator.active:  # readings, joint torque, the noise samples
        noises = _any_on(sen.position_noise_std_rad) + _any_on(sen.velocity_noise_std_rad_s)
        parts["outputs"] += 8 * n_steps * n * (3 + noises)
    if _any_on(scenario.disturbance.random_std_nm):  # its table, the inverse FFT's work arrays
        parts["disturbance_table"] += 8 * 20 * max(n_steps - 1, 0) * sub * n
    return parts


def preflight(scenario: Any = "paper", controller: Any = None, plant: Any = "closed-form",
              substeps: Any = None, *, max_bytes: int | None = None) -> Problem:  # fmt: skip
    """Check, before any work, everything a run needs; raise one :class:`ScenarioError` with
    every problem found, else return what was checked (:class:`Problem`).

    :func:`tdsmc.simulate`, :func:`tdsmc.simulate_many`, :func:`tdsmc.report.reproduce` and
    ``tdsmc check`` all call it, so ``check`` rejects exactly what a run would. Checked:

    * the scenario loads and validates (a name, a path or a :class:`Scenario`);
    * ``controller`` (a name, with "did you mean", or a parameter object), ``plant`` (a name or
      a sequence of names) and ``substeps`` (:func:`check_substeps`);
    * the run fits in memory: :func:`run_memory` at most ``max_bytes`` (default
      :data:`MAX_RUN_BYTES`);
    * the reference path is inside the workspace, away from singularities and continuous at
      the sampling time (:func:`tdsmc.reference.make_reference`, then cached);
    * the initial state ``q(0) = q_d(0) + initial.q_offset_rad``, ``qd(0) = initial.qd_rad_s``
      lies inside the divergence bounds (else the run would stop at its first sample);
    * the reference is within the torque limits on the true plant (its inverse dynamics with
      friction and disturbance, :mod:`tdsmc.resolve.feasibility`);
    * for ``plant="mujoco"``: MuJoCo reads the robot's file and its forward dynamics equal the
      compiled plant's on random states (:func:`~tdsmc.resolve.feasibility.mujoco_plant_problems`).
    """
    problems: list[str] = []
    sc: Scenario | None = None
    source: str | None = None
    if isinstance(scenario, Scenario):
        sc = scenario
    else:
        try:
            sc = load_scenario(scenario)
        except ScenarioError as exc:
            problems.extend(exc.problems)
            source = exc.source
        if isinstance(scenario, (str, Path)) and _is_path(scenario):
            source = str(scenario)  # later problems are prefixed by the file, like load's
    ctrl = None
    ctrl_bad = False
    if controller is not None:
        if isinstance(controller, ControllerParams):
            ctrl = controller
        elif isinstance(controller, str) and controller in REGISTRY:
            try:
                ctrl = REGISTRY[controller]()
            except ControllerError as exc:  # pragma: no cover - the defaults are valid
                problems.append(str(exc))
        else:
            ctrl_bad = True
            problems.append(
                f"controller: got {_show(controller)}; expected one of {', '.join(REGISTRY)} "
                f"or a controller parameter object{_did_you_mean(controller, list(REGISTRY))}"
            )
    plants = (plant,) if isinstance(plant, str) or not isinstance(plant, (list, tuple)) else plant
    plants = tuple(plants)
    if not plants:
        problems.append(f"plant: expected at least one of {', '.join(PLANTS)}")
    for p in plants:
        if not (isinstance(p, str) and p in PLANTS):
            problems.append(
                f"plant: got {_show(p)}; expected one of {', '.join(PLANTS)}"
                f"{_did_you_mean(p, PLANTS)}"
            )
    sub_problems = check_substeps(substeps)
    problems.extend(sub_problems)
    # an unknown controller is also a ControllerError, as tdsmc.controllers.resolve raises
    error = _controller_scenario_error() if ctrl_bad else ScenarioError
    if sc is None or sub_problems:
        raise error(problems, source=source)
    sub = sc.time.substeps if substeps is None else int(substeps)
    ref = None
    cap = MAX_RUN_BYTES if max_bytes is None else max_bytes
    n_int = _max_internals()
    if ctrl is not None:
        n_int = max(n_int, len(ctrl.internals))
    valid_plants = [p for p in plants if isinstance(p, str) and p in PLANTS] or ["closed-form"]
    parts = max(
        (run_memory(sc, p, sub, n_int) for p in valid_plants), key=lambda d: sum(d.values())
    )
    run_bytes = sum(parts.values())
    if run_bytes > cap:
        problems.append(_memory_problem(sc, parts, run_bytes, cap, substeps))
    else:
        ref = _reference_problems(sc, problems)
        if ref is not None:
            problems.extend(_initial_problems(sc, ref))
            problems.extend(feasibility_problems(sc, ref))
    change = plant_change_problems(sc, plants)
    problems.extend(change)
    if "mujoco" in plants and not change:
        problems.extend(mujoco_plant_problems(sc))
    if problems:
        raise error(problems, source=source)
    return Problem(sc, ctrl, plants, sub, ref, run_bytes)


def plant_change_problems(sc: Scenario, plants=("closed-form",)) -> list[str]:
    """The problems of a payload added mid-run (``uncertainty.payload_added_at_s > 0``): its
    time must fall inside the run (a sample ``k < n_steps - 1``, so that some interval is
    stepped with it), and it is simulated on the compiled plants only (the MuJoCo plant's
    model is built once, with the payload or without)."""
    unc = sc.uncertainty
    if not unc.payload_changes:
        return []
    out = []
    t = float(unc.payload_added_at_s)
    K = float(sc.time.sample_time_s)
    if not change_step(t, K) < sc.n_steps - 1:
        last = (sc.n_steps - 2) * K  # the last sample whose interval is stepped (T - K)
        out.append(f"uncertainty.payload_added_at_s: got {_show(t)}; expected a time inside the "
                   f"run, 0 < t <= time.duration_s - time.sample_time_s = {last:.6g} s")  # fmt: skip
    if "mujoco" in plants:
        out.append(f"uncertainty.payload_added_at_s: got {_show(t)}; expected 0 with the MuJoCo "
                   "plant (a payload added mid-run is simulated on the compiled plant only: "
                   "use plant='closed-form', or a payload on from the start)")  # fmt: skip
    return out


def _memory_problem(sc: Scenario, parts: dict[str, int], total: int, cap: int,
                    substeps: Any) -> str:  # fmt: skip
    T, K = sc.time.duration_s, sc.time.sample_time_s
    detail = ", ".join(f"{k.replace('_', ' ')} {_fmt_bytes(v)}" for k, v in parts.items() if v)
    if parts["disturbance_table"] > parts["outputs"] + parts["reference"]:
        field = "substeps" if substeps is not None else "time.substeps"
        value = substeps if substeps is not None else sc.time.substeps
        fix = f"lower {field}, shorten time.duration_s, or lengthen time.sample_time_s"
    else:
        field, value = "time.duration_s", T
        fix = "shorten time.duration_s or lengthen time.sample_time_s"
    return (
        f"{field}: got {_show(value)}; the run would need about {_fmt_bytes(total)} "
        f"({sc.n_steps} samples at {K!r} s: {detail}), above the limit of {_fmt_bytes(cap)} "
        f"per run (tdsmc.scenario.MAX_RUN_BYTES); {fix}"
    )


def _reference_problems(sc: Scenario, problems: list[str]):
    try:
        return make_reference(sc)
    except ReferencePathError as exc:
        problems.extend(exc.problems)
        return None


def _initial_problems(sc: Scenario, ref) -> list[str]:
    out: list[str] = []
    max_q, max_qd = sc.divergence.max_abs_q_rad, sc.divergence.max_abs_qd_rad_s
    offset = np.asarray(sc.initial.q_offset_rad, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        q0 = ref.q[0] + offset
    qd0 = np.asarray(sc.initial.qd_rad_s, dtype=np.float64)
    fmt = lambda a: "[" + ", ".join(f"{x:.6g}" for x in a) + "]"  # noqa: E731
    bad_q = [i for i in range(len(q0)) if not abs(q0[i]) <= max_q]
    if bad_q:
        i = bad_q[0]
        ref_itself = bool((np.abs(ref.q[0]) > max_q).any())  # the bound excludes q_d(0) itself
        field = "divergence.max_abs_q_rad" if ref_itself else "initial.q_offset_rad"
        value = max_q if ref_itself else list(sc.initial.q_offset_rad)
        out.append(
            f"{field}: got {_show(value)}; the initial state q(0) = q_d(0) + "
            f"initial.q_offset_rad = {fmt(q0)} rad is outside the divergence bound "
            f"|q| <= divergence.max_abs_q_rad = {max_q!r} rad (joint {i}): the run would stop "
            "at t = 0; expected |q(0)| within the bound"
        )
    bad_qd = [i for i in range(len(qd0)) if not abs(qd0[i]) <= max_qd]
    if bad_qd:
        out.append(
            f"initial.qd_rad_s: got {_show(list(sc.initial.qd_rad_s))}; outside the divergence "
            f"bound |qd| <= divergence.max_abs_qd_rad_s = {max_qd!r} rad/s (joint {bad_qd[0]}): "
            "the run would stop at t = 0"
        )
    return out
