"""The scenario's cross-field rules: the rules that relate fields to each other, applied to a
valid scenario by its validator and to the raw data of an invalid one, so that one error lists
every problem (:class:`tdsmc.scenario.Scenario`, :meth:`ScenarioError.from_validation_error`).

``get(path, whole=True)`` gives a field's value, or :data:`_BAD` where the field did not
validate (:func:`tdsmc.scenario.schema._raw_getter` on raw data).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from .fields import MAX_SAMPLES, PER_JOINT_FIELDS, ROBOT_N_DOF
from .sections import (
    RobotSection,
    payload_time_problem,
    rmse_window_problem,
    robot_source_problems,
    sample_time_problem,
)


class _Bad:
    """Marker: the field at this path did not validate (its cross-field checks are skipped)."""


_BAD = _Bad()


def _get_path(node: Any, path: tuple[str | int, ...]) -> Any:
    for part in path:
        node = node[part] if isinstance(part, int) else getattr(node, part)
    return node


def _cross_problems(get) -> list[tuple[tuple[str | int, ...], Any, str]]:
    """The rules that relate fields to each other; ``get(path)`` gives a field's value or _BAD.

    Run by the model validator on a valid scenario, and on the raw data of an invalid one (with
    the fields that failed marked _BAD), so that every problem is reported in one pass.
    """
    problems: list[tuple[tuple[str | int, ...], Any, str]] = []
    problems.extend(_robot_source_problems(get))
    model = get(("robot", "model"))
    n = ROBOT_N_DOF.get(model) if isinstance(model, str) else None
    if get(("robot", "locked_joints")):  # any other robot: Scenario._robot_problems
        n = None
    if any(f is not None for f in (get(("robot", "urdf")), get(("robot", "mjcf")))):
        n = None  # a robot file, even one that failed (the absent model is not the paper's)
    if n is not None:
        problems.extend(_joint_count_problems(get, n, model))
    T, K = get(("time", "duration_s")), get(("time", "sample_time_s"))
    if not isinstance(T, _Bad) and not isinstance(K, _Bad):
        steps = T / K
        too_long = sample_time_problem(T, K)  # TimeSection's rule, when it did not run
        if too_long:
            problems.append((("time", "sample_time_s"), K, too_long))
            K = _BAD  # as when the section's rule fails: the rules built on K are skipped
        elif not math.isfinite(steps):
            problems.append(
                (
                    ("time", "sample_time_s"),
                    K,
                    f"a sample time giving a finite number of steps over time.duration_s ({T!r})",
                )
            )
        elif abs(steps - round(steps)) > 1e-9 * steps:  # equivalent (>=): a step count off by exactly 1e-9 steps is not reachable  # pragma: no mutate
            problems.append(
                (
                    ("time", "sample_time_s"),
                    K,
                    f"a sample time dividing time.duration_s ({T!r}) into a whole number of "
                    f"steps (it gives {steps:.6g})",
                )
            )
        elif round(steps) + 1 > MAX_SAMPLES:
            problems.append(
                (
                    ("time", "sample_time_s"),
                    K,
                    f"at most {MAX_SAMPLES} samples over time.duration_s ({T!r}); "
                    f"it gives {round(steps) + 1}",
                )
            )
    problems.extend(_sensing_problems(get, T, K))
    window = get(("metrics", "rmse_window_s"))
    # MetricsSection's and UncertaintySection's own rules, for when another field of the
    # section failed (pydantic then skips the section's validator; a failed rule marks its
    # field _BAD, so nothing is reported twice)
    inverted = None if isinstance(window, _Bad) else rmse_window_problem(window)
    if inverted:
        problems.append((("metrics", "rmse_window_s"), window, inverted))
        window = _BAD  # as when the section's rule fails: its end is not checked further
    payload, added_at = get(("uncertainty", "payload_kg")), get(("uncertainty", "payload_added_at_s"))
    if not isinstance(payload, _Bad) and not isinstance(added_at, _Bad):
        nothing = payload_time_problem(payload, added_at)
        if nothing:
            problems.append((("uncertainty", "payload_added_at_s"), added_at, nothing))
    if not isinstance(T, _Bad) and not isinstance(window, _Bad) and window[1] > T:
        problems.append(
            (("metrics", "rmse_window_s", 1), window[1], f"a number <= time.duration_s ({T!r})")
        )
    cutoff = get(("metrics", "chattering_cutoff_hz"))
    if not isinstance(K, _Bad) and not isinstance(cutoff, _Bad):
        nyquist = 0.5 / K
        if cutoff >= nyquist:
            problems.append(
                (
                    ("metrics", "chattering_cutoff_hz"),
                    cutoff,
                    f"a number < the Nyquist frequency 0.5 / time.sample_time_s = {nyquist:g} Hz",
                )
            )
    return problems


def _joint_count_problems(get, n: int, model: str, judged=None) -> list:
    """The per-joint fields with other than ``n`` entries and the disturbance terms on a joint
    ``>= n`` (``model`` names the robot in the message); ``judged(sec, key)`` says which
    per-joint fields to judge (default all). One rule for the closed form's raw or valid data
    (:func:`_cross_problems`) and any robot's (``Scenario._robot_problems`` and its raw twin)."""
    problems: list[tuple[tuple[str | int, ...], Any, str]] = []
    for sec, key in PER_JOINT_FIELDS:
        if judged is not None and not judged(sec, key):
            continue
        v = get((sec, key))
        if isinstance(v, (list, tuple)) and len(v) != n:
            problems.append(((sec, key), v, f"a list of {n} numbers (one per joint of {model})"))
    terms = get(("disturbance", "terms"), False)
    n_terms = len(terms) if isinstance(terms, (list, tuple)) else 0  # equivalent (1): terms that are not a list did not validate, so term 0's joint is _BAD  # pragma: no mutate
    for i in range(n_terms):
        joint = get(("disturbance", "terms", i, "joint"))
        if isinstance(joint, int) and not isinstance(joint, bool) and joint >= n:
            problems.append((("disturbance", "terms", i, "joint"), joint,
                             f"a joint index in 0..{n - 1} ({model} has {n} joints)"))  # fmt: skip
    return problems


def _given(table: Any, key: str) -> bool:
    """``key`` set in a section given as a table (raw data) or as a section object."""
    if isinstance(table, BaseModel):
        return key in table.model_fields_set
    return isinstance(table, Mapping) and key in table


def _load_problem(section: RobotSection, exc: ValueError) -> tuple[tuple[str, ...], Any, str]:
    """The problem of a ``[robot]`` whose robot does not load (its end effector, or its file)."""
    model = section.display_name
    if section.end_effector is not None and str(exc).startswith("ee_frame"):
        return (("robot", "end_effector"), section.end_effector,
                f"a frame of {model}: {str(exc).partition('; expected ')[2]}")  # fmt: skip
    key = next(k for k in ("model", "urdf", "mjcf") if getattr(section, k))
    return (("robot", key), section.source, f"a loadable robot: {exc}")


def _robot_source_problems(get) -> list[tuple[tuple[str | int, ...], Any, str]]:
    """RobotSection's own rules (:func:`robot_source_problems`) for when another field of
    ``[robot]`` failed and pydantic skipped the section's validator; nothing when the section
    validated (its validator applied them) or when one of the three fields is itself invalid."""
    robot = get(("robot",), False)
    if not isinstance(robot, Mapping) or isinstance(get(("robot",)), Mapping):
        return []  # not a table, or every field of it valid: the section's validator ran
    keys = ("model", "urdf", "mjcf")
    values = {k: get(("robot", k)) for k in keys}
    if any(isinstance(v, _Bad) for v in values.values()):
        return []
    if "model" not in robot and (robot.get("urdf") is not None or robot.get("mjcf") is not None):
        values["model"] = None  # RobotSection._file_replaces_model
    return [(("robot", *loc), value, expected) for loc, value, expected
            in robot_source_problems(values["model"], values["urdf"], values["mjcf"])]  # fmt: skip


def _sensing_problems(get, T: Any, K: Any) -> list[tuple[tuple[str | int, ...], Any, str]]:
    """[sensors], [actuator] and the random disturbance against the time grid: a delay shorter
    than the run, a random disturbance's bandwidth that its realisation can resolve (at least
    one frequency 1 / (2 duration) and below the sampling Nyquist frequency)."""
    problems: list[tuple[tuple[str | int, ...], Any, str]] = []
    if isinstance(T, _Bad) or isinstance(K, _Bad) or not (T > 0 and K > 0):
        return problems
    steps = T / K
    if not math.isfinite(steps):
        return problems
    n_steps = round(steps) + 1
    for sec in ("sensors", "actuator"):
        d = get((sec, "delay_samples"))
        if isinstance(d, int) and not isinstance(d, bool) and d >= n_steps:
            problems.append(
                ((sec, "delay_samples"), d, f"fewer than the run's {n_steps} samples "
                 "(time.duration_s / time.sample_time_s + 1)")  # fmt: skip
            )
    std = get(("disturbance", "random_std_nm"))
    bw = get(("disturbance", "random_bandwidth_hz"))
    on = isinstance(std, (int, float, list, tuple)) and not isinstance(std, bool) and (
        any(std) if isinstance(std, (list, tuple)) else bool(std)
    )
    if on and isinstance(bw, (int, float)) and not isinstance(bw, bool):
        lo, hi = 1.0 / (2.0 * T), 0.5 / K
        if not lo <= bw < hi:
            problems.append(
                (("disturbance", "random_bandwidth_hz"), bw,
                 f"a number >= 1 / (2 time.duration_s) = {lo:g} Hz and < the Nyquist frequency "
                 f"0.5 / time.sample_time_s = {hi:g} Hz (disturbance.random_std_nm is on)")
            )  # fmt: skip
    return problems
