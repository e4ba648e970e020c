"""Validated description of one simulation experiment (the paper's section 4 by default).

A :class:`Scenario` is an immutable pydantic model whose defaults *are* the paper's scenario
(``Scenario() == load_scenario("paper")``): the FARA AT2 of ``shared/spec/fara_at2.md`` tracking
the Cartesian path of section 4 for 20 s at a 1 ms sampling time, with the paper's friction,
disturbance, 15 % nominal-model error for the model-based baselines and torque limits.

Scenarios are written as TOML (one table per section; see ``scenarios/paper.toml``, which spells
out every field with its source). Every field is checked when a scenario is built:

* unknown keys are rejected (the message lists the allowed ones);
* types are strict: a string or a boolean is never taken for a number, a float never for an
  integer; an integer is accepted where a float goes;
* every float must be finite (no ``nan``/``inf``) and lie in its documented range;
* cross-field rules: joint vectors have one entry per joint of the robot, the RMSE window lies
  inside the run, the sample time divides the duration, disturbance joints exist, the
  chattering cutoff is below the Nyquist frequency.

Every problem found is reported at once in a :class:`ScenarioError` (a ``ValueError``), one line
per problem, as ``<dotted.path>: got <value>; expected <what>``, prefixed by the file name when
the scenario was loaded from a file.

Conventions: SI units, angles in radians, time in seconds; joint indices are 0-based; the
torque limits are symmetric, ``tau_min = -tau_max`` (section 4: ``tau_min = [-35, -55, -30]``,
``tau_max = [35, 55, 30]`` N.m). The plant is eq. (25) with friction and disturbance,
``M qdd + C qd + G + tau_F = tau - tau_d`` (see :mod:`tdsmc.plant`).
"""

from __future__ import annotations

import functools
import inspect
import math
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

__all__ = [
    "DEFAULT_SUBSTEPS",
    "MAX_SAMPLES",
    "ROBOT_N_DOF",
    "DisturbanceSection",
    "DisturbanceTerm",
    "DivergenceSection",
    "FrictionSection",
    "InitialSection",
    "JointReferenceSection",
    "LimitsSection",
    "MetricsSection",
    "ReferenceSection",
    "RobotSection",
    "Scenario",
    "ScenarioError",
    "TimeSection",
    "UncertaintySection",
    "available_scenarios",
    "load_scenario",
    "scenario_dir",
]

#: RK4 substeps per sample of the plant integration (``[time] substeps``).
DEFAULT_SUBSTEPS = 2

#: Largest number of samples ``round(duration / sample_time) + 1`` a scenario may ask for
#: (guards against a typo such as ``sample_time_s = 1e-9`` allocating gigabytes).
MAX_SAMPLES = 100_000_000

#: Number of joints of the closed-form robot models (the others are read from their files).
ROBOT_N_DOF: dict[str, int] = {"fara_at2": 3}

_INT64_MAX = 2**63 - 1  # TOML integers are 64-bit


# ------------------------------------------------------------------------------ field helpers


class _Expect:
    """Annotation metadata: what a field expects, in words, for error messages."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return f"_Expect({self.text!r})"


def _fmt_num(x: float) -> str:
    return repr(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(x)


def _bounds_text(gt=None, ge=None, lt=None, le=None) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {_fmt_num(gt)}")
    if ge is not None:
        parts.append(f">= {_fmt_num(ge)}")
    if lt is not None:
        parts.append(f"< {_fmt_num(lt)}")
    if le is not None:
        parts.append(f"<= {_fmt_num(le)}")
    return " and ".join(parts)


def _num(*, gt=None, ge=None, lt=None, le=None):
    """A finite float with the given bounds (ints accepted), described for error messages."""
    b = _bounds_text(gt, ge, lt, le)
    text = f"a number {b}" if b else "a finite number"
    return Annotated[float, Field(gt=gt, ge=ge, lt=lt, le=le, allow_inf_nan=False), _Expect(text)]


def _int(*, ge=None, le=None, text: str | None = None):
    """A strict integer (no bools, no floats) with the given bounds."""
    if text is None and ge is not None and le is not None:
        text = f"an integer in {ge}..{le}"
    elif text is None:
        b = _bounds_text(ge=ge, le=le)
        text = f"an integer {b}" if b else "an integer"
    return Annotated[int, Field(ge=ge, le=le), _Expect(text)]


def _as_tuple(v: Any) -> Any:
    # TOML and JSON give lists; the frozen models store tuples. Anything else is left for the
    # strict tuple validator to reject.
    return tuple(v) if isinstance(v, list) else v


def _vec(item: Any, *, length: int | None = None, min_length: int = 1, what: str = ""):
    """A list (stored as a tuple) of ``item``; ``length`` fixes its size at the field level."""
    item_text = _expect_of(item) or "values"
    noun = item_text.replace("a number", "numbers").replace("an integer", "integers")
    noun = noun.replace("a finite number", "finite numbers")
    text = f"a list of {length} {noun}" if length is not None else f"a list of {noun}"
    if what:
        text += f" ({what})"
    lo = length if length is not None else min_length
    return Annotated[
        tuple[item, ...],
        BeforeValidator(_as_tuple),
        Field(min_length=lo, max_length=length),
        _Expect(text),
    ]


def _expect_of(annotation: Any) -> str | None:
    for m in getattr(annotation, "__metadata__", ()):
        if isinstance(m, _Expect):
            return m.text
    return None


Finite = _num()
NonNeg = _num(ge=0)
Pos = _num(gt=0)

_CONFIG = ConfigDict(
    extra="forbid",
    frozen=True,
    strict=True,
    allow_inf_nan=False,
    validate_default=False,
    revalidate_instances="never",
)


class _Problems(ValueError):
    """Cross-field problems found by a model validator: ``(relative_loc, value, expected)``."""

    def __init__(self, problems: list[tuple[tuple[str | int, ...], Any, str]]) -> None:
        super().__init__("; ".join(f"{'.'.join(map(str, p[0]))}: {p[2]}" for p in problems))
        self.problems = problems


class _ModelMeta(type(BaseModel)):
    """Turns the ValidationError of a direct constructor call into a :class:`ScenarioError`.

    (Overriding ``__init__`` instead would make pydantic route nested validation through it.)
    """

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        try:
            return super().__call__(*args, **kwargs)
        except ValidationError as exc:
            raise ScenarioError.from_validation_error(exc, cls) from None


class _Model(BaseModel, metaclass=_ModelMeta):
    """Common base: strict, frozen, no unknown keys; constructor errors become ScenarioError."""

    model_config = _CONFIG


# ------------------------------------------------------------------------------------ sections


class TimeSection(_Model):
    """``[time]``: run length, sampling time (section 4: 1 ms) and plant RK4 substeps."""

    duration_s: Pos = 20.0
    sample_time_s: Pos = 0.001
    substeps: _int(ge=1, le=1000) = DEFAULT_SUBSTEPS

    @model_validator(mode="after")
    def _check(self) -> TimeSection:
        if self.sample_time_s > self.duration_s:
            raise _Problems(
                [
                    (
                        ("sample_time_s",),
                        self.sample_time_s,
                        f"a number <= time.duration_s ({self.duration_s!r})",
                    )
                ]
            )
        return self


def _bundled_names() -> tuple[str, ...]:
    from .robots.loader import BUNDLED

    return tuple(BUNDLED)


class RobotSection(_Model):
    """``[robot]``: which manipulator (one of ``model``, ``urdf``, ``mjcf``), joints to lock and
    the FARA AT2's inverse-kinematics branch.

    ``model`` names a bundled robot (``fara_at2``, ``panda``, ``ur5``); ``urdf`` / ``mjcf`` is a
    path to a file (relative paths in a scenario file are relative to that file).
    ``locked_joints`` removes joints from the model, each locked at 0 (clipped into its limits).
    """

    model: Annotated[str | None, _Expect("a bundled robot name")] = "fara_at2"
    urdf: Annotated[str | None, Field(min_length=1), _Expect("a path to a .urdf file")] = None
    mjcf: Annotated[str | None, Field(min_length=1), _Expect("a path to an MJCF .xml file")] = None
    locked_joints: Annotated[
        tuple[Annotated[str, Field(min_length=1)], ...],
        BeforeValidator(_as_tuple),
        _Expect("a list of joint names"),
    ] = ()
    elbow: Annotated[Literal[-1, 1], _Expect("-1 or 1")] = -1

    @model_validator(mode="before")
    @classmethod
    def _file_replaces_model(cls, data: Any) -> Any:
        # a file given without a model: the model's default ("fara_at2") does not apply
        if isinstance(data, Mapping) and "model" not in data and (
            data.get("urdf") is not None or data.get("mjcf") is not None
        ):
            data = {**data, "model": None}
        return data

    @model_validator(mode="after")
    def _check(self) -> RobotSection:
        given = [k for k in ("model", "urdf", "mjcf") if getattr(self, k) is not None]
        if len(given) != 1:
            raise _Problems(
                [((), {k: getattr(self, k) for k in given},
                  "exactly one of robot.model, robot.urdf, robot.mjcf")]  # fmt: skip
            )
        names = _bundled_names()
        if self.model is not None and self.model not in names:
            import difflib

            close = difflib.get_close_matches(self.model, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise _Problems(
                [(("model",), self.model, f"one of {', '.join(map(repr, names))}{hint}")]
            )
        return self

    @property
    def source(self) -> str:
        """The bundled name or the file path."""
        return self.model or self.urdf or self.mjcf or ""

    @property
    def display_name(self) -> str:
        """``model``, or the file's stem."""
        return self.model or Path(self.urdf or self.mjcf or "robot").stem


class JointReferenceSection(_Model):
    """``[joint_reference]``: a joint-space task, ``q_i(t) = center_i + amplitude_i sin(omega_i t
    + phase_i)`` (rad), one entry per joint. The default task of every robot but the FARA AT2
    (see :func:`tdsmc.reference.default_joint_task`)."""

    center_rad: _vec(Finite, what="one per joint")
    amplitude_rad: _vec(NonNeg, what="one per joint")
    omega_rad_s: _vec(NonNeg, what="one per joint")
    phase_rad: _vec(Finite, what="one per joint")


class ReferenceSection(_Model):
    """``[reference]``: ``x_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i)``, i = X, Y, Z.

    Section 4: ``X_d = 0.43 + 0.02 sin t``, ``Y_d = 0.1 sin t``, ``Z_d = 0.26 + 0.1 cos 0.5t``
    (the cosine is written as a sine with phase pi/2).
    """

    offset_m: _vec(Finite, length=3, what="X, Y, Z") = (0.43, 0.0, 0.26)
    amplitude_m: _vec(Finite, length=3, what="X, Y, Z") = (0.02, 0.1, 0.1)
    omega_rad_s: _vec(NonNeg, length=3, what="X, Y, Z") = (1.0, 1.0, 0.5)
    phase_rad: _vec(Finite, length=3, what="X, Y, Z") = (0.0, 0.0, math.pi / 2)


class FrictionSection(_Model):
    """``[friction]``: ``tau_F = viscous * qd + coulomb * sign(qd)`` per joint (section 4)."""

    viscous: _vec(NonNeg, what="one per joint") = (2.0, 2.0, 2.0)
    coulomb: _vec(NonNeg, what="one per joint") = (0.01, 0.01, 0.01)


class DisturbanceTerm(_Model):
    """One sinusoid ``amplitude * sin(omega_rad_s * t + phase_rad)`` of tau_d on ``joint``."""

    joint: _int(ge=0)
    amplitude: Finite
    omega_rad_s: NonNeg
    phase_rad: Finite = 0.0


def _paper_disturbance() -> tuple[DisturbanceTerm, ...]:
    # Section 4: tau_d = [-2 sin 0.5t - 2 sin t, 2 sin 0.5t + 1.5 sin 0.75t,
    #                     -1.5 sin 0.5t - 0.8 sin 0.25t]
    terms = [
        (0, -2.0, 0.5),
        (0, -2.0, 1.0),
        (1, 2.0, 0.5),
        (1, 1.5, 0.75),
        (2, -1.5, 0.5),
        (2, -0.8, 0.25),
    ]
    return tuple(DisturbanceTerm(joint=j, amplitude=a, omega_rad_s=w) for j, a, w in terms)


_TERM_KEYS = ", ".join(DisturbanceTerm.model_fields)


class DisturbanceSection(_Model):
    """``[disturbance]``: tau_d(t) as a sum of sinusoids; enters eq. (25) as ``tau - tau_d``."""

    terms: Annotated[
        tuple[Annotated[DisturbanceTerm, _Expect(f"a table with keys {_TERM_KEYS}")], ...],
        BeforeValidator(_as_tuple),
        _Expect(f"a list of tables with keys {_TERM_KEYS}"),
    ] = Field(default_factory=_paper_disturbance)


class UncertaintySection(_Model):
    """``[uncertainty]``: how the model-based laws' nominal model and the true plant differ from
    the robot as described.

    * Nominal model of the model-based baselines: ``J0 = s_M M``, ``V0 = s_C C``, ``G0 = s_G G``
      (``inertia_scale``, ``coriolis_scale``, ``gravity_scale``; section 4: 0.85).
    * True plant (what is simulated; no controller knows it, the proposed law uses only its
      constant J_bar): a payload at the end-effector frame (``payload_kg`` at ``payload_com_m``
      in that frame, with the principal rotational inertia ``payload_inertia_kgm2`` about its
      centre of mass, axes of that frame), every link's mass (centres of mass kept) and
      rotational inertia about its centre of mass scaled by ``link_mass_scale`` and
      ``link_inertia_scale``, and per-joint viscous ``damping`` (N·m·s/rad, added to the
      friction) and rotor ``armature`` (kg·m^2, added to M's diagonal).

    With the defaults the plant is the robot as described (the paper's case).
    """

    inertia_scale: _num(gt=0, le=10) = 0.85
    coriolis_scale: _num(gt=0, le=10) = 0.85
    gravity_scale: _num(gt=0, le=10) = 0.85
    payload_kg: _num(ge=0, le=1e4) = 0.0
    payload_com_m: _vec(Finite, length=3, what="x, y, z in the end-effector frame") = (0.0, 0.0, 0.0)
    payload_inertia_kgm2: _vec(NonNeg, length=3, what="Ixx, Iyy, Izz about the payload's centre") = (
        0.0, 0.0, 0.0)  # fmt: skip
    link_mass_scale: _num(gt=0, le=10) = 1.0
    link_inertia_scale: _num(gt=0, le=10) = 1.0
    damping: _vec(NonNeg, what="one per joint") = (0.0, 0.0, 0.0)
    armature: _vec(NonNeg, what="one per joint") = (0.0, 0.0, 0.0)

    @property
    def plant_is_nominal(self) -> bool:
        """True when the true plant is the robot as described (no payload, scales 1, no damping
        or armature)."""
        return (self.payload_kg == 0.0 and self.link_mass_scale == 1.0
                and self.link_inertia_scale == 1.0 and not any(self.damping)
                and not any(self.armature))  # fmt: skip


class LimitsSection(_Model):
    """``[limits]``: symmetric actuator saturation, ``-tau_max <= tau <= tau_max`` (N.m)."""

    tau_max: _vec(Pos, what="one per joint") = (35.0, 55.0, 30.0)


class InitialSection(_Model):
    """``[initial]``: ``q(0) = q_d(0) + q_offset_rad``; ``qd(0) = qd_rad_s`` (absolute)."""

    q_offset_rad: _vec(Finite, what="one per joint") = (0.15, -0.08, 0.10)
    qd_rad_s: _vec(Finite, what="one per joint") = (0.0, 0.0, 0.0)


class MetricsSection(_Model):
    """``[metrics]``: RMSE window (section 4: 2 to 20 s), convergence tolerance, chattering."""

    rmse_window_s: _vec(NonNeg, length=2, what="start, end") = (2.0, 20.0)
    convergence_tol_rad: Pos = 1e-3
    chattering_cutoff_hz: Pos = 50.0

    @model_validator(mode="after")
    def _check(self) -> MetricsSection:
        start, end = self.rmse_window_s
        if not start < end:
            raise _Problems(
                [(("rmse_window_s",), self.rmse_window_s, "[start, end] with 0 <= start < end")]
            )
        return self


class DivergenceSection(_Model):
    """``[divergence]``: a run stops with status "diverged" once |q| or |qd| exceeds these."""

    max_abs_q_rad: Pos = 100.0
    max_abs_qd_rad_s: Pos = 1e4


_PAPER_DESCRIPTION = (
    "Section 4 of the paper: 3-DOF SAMSUNG FARA AT2 (fara_at2.md) tracking "
    "X = 0.43 + 0.02 sin t, Y = 0.1 sin t, Z = 0.26 + 0.1 cos 0.5t for 20 s at 1 ms, "
    "with viscous + Coulomb friction, sinusoidal disturbance, 0.85-scaled nominal model "
    "for the baselines and torque limits +-[35, 55, 30] N.m."
)


# ------------------------------------------------------------------------------------ scenario


class Scenario(_Model):
    """One experiment. ``Scenario()`` is the paper's section-4 scenario."""

    name: Annotated[str, Field(min_length=1), _Expect("a non-empty string")] = "paper"
    description: Annotated[str, _Expect("a string")] = _PAPER_DESCRIPTION
    seed: _int(ge=0, le=_INT64_MAX, text="an integer >= 0 and < 2**63") = 0
    time: TimeSection = Field(default_factory=TimeSection)
    robot: RobotSection = Field(default_factory=RobotSection)
    reference: ReferenceSection | None = Field(default_factory=ReferenceSection)
    joint_reference: JointReferenceSection | None = None
    friction: FrictionSection = Field(default_factory=FrictionSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    uncertainty: UncertaintySection = Field(default_factory=UncertaintySection)
    limits: LimitsSection = Field(default_factory=LimitsSection)
    initial: InitialSection = Field(default_factory=InitialSection)
    metrics: MetricsSection = Field(default_factory=MetricsSection)
    divergence: DivergenceSection = Field(default_factory=DivergenceSection)

    @model_validator(mode="before")
    @classmethod
    def _robot_defaults(cls, data: Any) -> Any:
        # The per-joint defaults of the fields below are the FARA AT2's (the paper's). For any
        # other robot, a field left out gets that robot's default (tdsmc.reference.robot_defaults):
        # its effort limits, a joint-space task inside its limits, friction and disturbance
        # scaled to its torque limits.
        if not isinstance(data, Mapping):
            return data
        robot = data.get("robot", {})
        if isinstance(robot, BaseModel):
            robot = robot.model_dump(mode="python")
        if not isinstance(robot, Mapping):
            return data
        model = robot.get("model", None if ("urdf" in robot or "mjcf" in robot) else "fara_at2")
        if model == "fara_at2":
            if "joint_reference" in data and "reference" not in data:
                data = {**data, "reference": None}
            return data
        try:
            from .reference import robot_defaults

            defaults = robot_defaults(RobotSection.model_validate(robot))
        except Exception:  # noqa: BLE001 - reported by the field validators / _check below
            return data
        out = dict(data)
        for sec, fields in defaults.items():
            if sec in ("name", "description"):
                out.setdefault(sec, fields)
                continue
            if sec == "joint_reference":
                if "reference" not in out and "joint_reference" not in out:
                    out["joint_reference"] = fields
                    out["reference"] = None
                elif "joint_reference" in out and "reference" not in out:
                    out["reference"] = None
                continue
            given = out.get(sec, {})
            if isinstance(given, BaseModel):
                given = given.model_dump(mode="python")
            if not isinstance(given, Mapping):
                continue
            out[sec] = {**fields, **given}
        return out

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        problems: list[tuple[tuple[str | int, ...], Any, str]] = []
        model = self.robot.display_name
        robot = None  # the paper's robot is not loaded to validate its scenario
        if not (self.robot.model in ROBOT_N_DOF and not self.robot.locked_joints
                and self.joint_reference is None):  # fmt: skip
            try:
                robot = self.robot_info()
            except ValueError as exc:
                key = next(k for k in ("model", "urdf", "mjcf") if getattr(self.robot, k))
                raise _Problems(
                    [(("robot", key), self.robot.source, f"a loadable robot: {exc}")]
                ) from None
        n = ROBOT_N_DOF[self.robot.model] if robot is None else robot.n_dof
        for sec, key in (
            ("friction", "viscous"),
            ("friction", "coulomb"),
            ("limits", "tau_max"),
            ("initial", "q_offset_rad"),
            ("initial", "qd_rad_s"),
            ("uncertainty", "damping"),
            ("uncertainty", "armature"),
        ):
            v = getattr(getattr(self, sec), key)
            if len(v) != n:
                problems.append(
                    ((sec, key), v, f"a list of {n} numbers (one per joint of {model})")
                )
        for i, term in enumerate(self.disturbance.terms):
            if term.joint >= n:
                problems.append(
                    (
                        ("disturbance", "terms", i, "joint"),
                        term.joint,
                        f"a joint index in 0..{n - 1} ({model} has {n} joints)",
                    )
                )
        if (self.reference is None) == (self.joint_reference is None):
            problems.append(
                (
                    ("reference",),
                    None if self.reference is None else self.reference,
                    "exactly one of [reference] (a Cartesian path) and [joint_reference]",
                )
            )
        elif self.reference is not None and self.robot.model != "fara_at2":
            problems.append(
                (
                    ("reference",),
                    self.reference,
                    f"[joint_reference] for {model} (a Cartesian [reference] path needs the "
                    "FARA AT2's inverse kinematics; numerical IK for other robots is not "
                    "implemented yet)",
                )
            )
        if self.joint_reference is not None:
            from .reference import check_joint_task

            problems.extend(check_joint_task(self.joint_reference, robot))
        T, K = self.time.duration_s, self.time.sample_time_s
        steps = T / K
        if abs(steps - round(steps)) > 1e-9 * steps:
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
        end = self.metrics.rmse_window_s[1]
        if end > T:
            problems.append(
                (
                    ("metrics", "rmse_window_s", 1),
                    end,
                    f"a number <= time.duration_s ({T!r})",
                )
            )
        nyquist = 0.5 / K
        if self.metrics.chattering_cutoff_hz >= nyquist:
            problems.append(
                (
                    ("metrics", "chattering_cutoff_hz"),
                    self.metrics.chattering_cutoff_hz,
                    f"a number < the Nyquist frequency 0.5 / time.sample_time_s = {nyquist:g} Hz",
                )
            )
        if problems:
            raise _Problems(problems)
        return self

    # ------------------------------------------------------------------ construction helpers

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None) -> Scenario:
        """Validate a (TOML-shaped) mapping; raise :class:`ScenarioError` listing all problems."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError.from_validation_error(exc, cls, source=source) from None

    @classmethod
    def from_toml(
        cls, text: str, *, source: str | None = None, base_dir: str | Path | None = None
    ) -> Scenario:
        """Parse and validate TOML text; a relative ``robot.urdf`` / ``robot.mjcf`` path is
        taken relative to ``base_dir`` (the scenario file's folder) when it is given."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError([f"invalid TOML: {exc}"], source=source) from None
        robot = data.get("robot")
        if base_dir is not None and isinstance(robot, dict):
            for key in ("urdf", "mjcf"):
                if isinstance(robot.get(key), str) and not Path(robot[key]).expanduser().is_absolute():
                    robot[key] = str(Path(base_dir) / robot[key])
        return cls.from_dict(data, source=source)

    @classmethod
    def for_robot(cls, robot: str | Path, locked_joints=(), **overrides: Any) -> Scenario:
        """The default scenario of a robot: a bundled name (``"panda"``, ``"ur5"``; ``"fara_at2"``
        gives the paper's scenario) or a ``.urdf`` / ``.xml`` (MJCF) path, with every
        robot-dependent field from :func:`tdsmc.reference.robot_defaults`; ``overrides`` as
        for :meth:`with_overrides` (dotted paths with ``__``)."""
        robot = str(robot)
        suffix = Path(robot).suffix.lower()
        if suffix == ".urdf":
            sec: dict[str, Any] = {"urdf": str(Path(robot).expanduser().resolve())}
        elif suffix in (".xml", ".mjcf"):
            sec = {"mjcf": str(Path(robot).expanduser().resolve())}
        elif suffix or "/" in robot:  # another file: the loader names what it expects
            sec = {"urdf": robot}
        else:
            sec = {"model": robot}
        if locked_joints:
            sec["locked_joints"] = list(locked_joints)
        sc = cls.from_dict({"robot": sec})
        return sc.with_overrides(**overrides) if overrides else sc

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (lists, not tuples), TOML/JSON-shaped; ``from_dict`` inverts it.
        Optional sections and fields that are not set (``None``) are left out, as in TOML."""
        return self.model_dump(mode="json", exclude_none=True)

    def to_toml(self) -> str:
        """TOML text of every field; ``Scenario.from_toml(s.to_toml()) == s``."""
        return _to_toml(self)

    def replace(self, path: str, value: Any) -> Scenario:
        """Validated copy with the field at dotted ``path`` set, e.g. ``("time.substeps", 4)``.

        Vector components and disturbance terms are addressed by 0-based index:
        ``"limits.tau_max.1"``, ``"disturbance.terms.0.amplitude"``.
        """
        return self.with_overrides({path: value})

    def with_overrides(
        self, overrides: Mapping[str, Any] | None = None, /, **kwargs: Any
    ) -> Scenario:
        """Validated copy with several fields set.

        ``overrides`` maps dotted paths to values; keyword arguments use ``__`` for the dots
        (``with_overrides(time__substeps=4, seed=3)``).
        """
        items = dict(overrides or {})
        items.update({k.replace("__", "."): v for k, v in kwargs.items()})
        data: Any = self.model_dump(mode="python")
        for path, value in items.items():
            data = _set_path(data, path.split("."), value, path)
        return type(self).from_dict(data)

    # ---------------------------------------------------------------- accessors for the sim

    @property
    def n_dof(self) -> int:
        """Number of joints of the scenario's robot (locked joints removed)."""
        if self.robot.model in ROBOT_N_DOF and not self.robot.locked_joints:
            return ROBOT_N_DOF[self.robot.model]
        return self.robot_info().n_dof

    def robot_info(self):
        """The scenario's robot as :func:`tdsmc.load_robot` returns it (limits, dynamics,
        the compiled model); loaded once per (robot section, file modification time)."""
        return _load_robot_cached(self.robot, _file_stamp(self.robot.urdf or self.robot.mjcf))

    @property
    def n_steps(self) -> int:
        """Number of samples ``round(duration / sample_time) + 1`` (t_k = k K, k = 0..n-1)."""
        return round(self.time.duration_s / self.time.sample_time_s) + 1

    def time_grid(self) -> np.ndarray:
        """Sample times ``t_k = k * sample_time_s``, shape (n_steps,), float64."""
        return np.arange(self.n_steps, dtype=np.float64) * self.time.sample_time_s

    def friction_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(viscous, coulomb)`` as float64 arrays of shape (n_dof,) for :mod:`tdsmc.plant`."""
        return (
            np.array(self.friction.viscous, dtype=np.float64),
            np.array(self.friction.coulomb, dtype=np.float64),
        )

    def disturbance_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(joint int64, amplitude, omega, phase float64)``, one entry per term, for the plant."""
        terms = self.disturbance.terms
        return (
            np.array([t.joint for t in terms], dtype=np.int64),
            np.array([t.amplitude for t in terms], dtype=np.float64),
            np.array([t.omega_rad_s for t in terms], dtype=np.float64),
            np.array([t.phase_rad for t in terms], dtype=np.float64),
        )

    def disturbance_at(self, t: float) -> np.ndarray:
        """tau_d(t), shape (n_dof,) (pure Python; the plant uses the compiled version)."""
        out = np.zeros(self.n_dof)
        for term in self.disturbance.terms:
            out[term.joint] += term.amplitude * math.sin(term.omega_rad_s * t + term.phase_rad)
        return out

    def tau_max_array(self) -> np.ndarray:
        """Upper torque limits, float64 (n_dof,); the lower limits are ``-tau_max``."""
        return np.array(self.limits.tau_max, dtype=np.float64)

    def tau_min_array(self) -> np.ndarray:
        """Lower torque limits ``-tau_max``, float64 (n_dof,)."""
        return -self.tau_max_array()

    def robot_model(self):
        """The closed-form FARA AT2 (:class:`~tdsmc.robots.fara_at2.FaraAT2`) of the paper's
        scenario; for any other robot see :meth:`robot_info`."""
        from .robots.fara_at2 import FaraAT2

        if self.robot.model != "fara_at2":
            raise ValueError(
                f"robot_model(): the closed-form model exists for fara_at2 only, not for "
                f"{self.robot.display_name!r}; use robot_info()"
            )
        return FaraAT2(elbow=self.robot.elbow)


def _file_stamp(path: str | None) -> int:
    if path is None:
        return 0
    try:
        return Path(path).expanduser().stat().st_mtime_ns
    except OSError:
        return -1


@functools.lru_cache(maxsize=16)
def _load_robot_cached(section: RobotSection, stamp: int):
    from .robots.loader import RobotError, load_robot

    try:
        return load_robot(section.source, locked_joints=section.locked_joints)
    except RobotError as exc:
        raise ValueError(str(exc)) from None


# ------------------------------------------------------------------------------------- errors


class ScenarioError(ValueError):
    """An invalid scenario. ``problems`` holds one line per problem (without the source)."""

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        self.problems = list(problems)
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))

    @classmethod
    def from_validation_error(
        cls, exc: ValidationError, root: type[BaseModel] = Scenario, source: str | None = None
    ) -> ScenarioError:
        lines: list[str] = []
        for err in exc.errors(include_url=False):
            lines.extend(_describe_error(err, root))
        return cls(lines, source=source)


def _show(v: Any) -> str:
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, BaseModel):
        v = v.model_dump(mode="json")
    return repr(v)


def _dotted(loc: tuple[str | int, ...]) -> str:
    return ".".join(str(p) for p in loc) if loc else "<scenario>"


def _unwrap(annotation: Any) -> tuple[Any, list[Any]]:
    meta: list[Any] = []
    while True:
        if typing.get_origin(annotation) is Annotated:
            meta = list(annotation.__metadata__) + meta
            annotation = typing.get_args(annotation)[0]
            continue
        args = typing.get_args(annotation)
        if type(None) in args and len(args) == 2:  # Optional[X] (an optional section / field)
            annotation = next(a for a in args if a is not type(None))
            continue
        return annotation, meta


def _is_model(t: Any) -> bool:
    return inspect.isclass(t) and issubclass(t, BaseModel)


def _resolve(root: type[BaseModel], loc: tuple[str | int, ...]) -> tuple[Any, str | None]:
    """Follow ``loc`` through the schema: (model class at the end or None, expectation text)."""
    ann: Any = root
    meta: list[Any] = []
    for part in loc:
        if isinstance(part, str):
            if not _is_model(ann) or part not in ann.model_fields:
                return None, None
            f = ann.model_fields[part]
            ann, meta = _unwrap(f.annotation)
            meta = list(f.metadata) + meta
        else:
            args = typing.get_args(ann)
            if typing.get_origin(ann) not in (tuple, list) or not args:
                return None, None
            ann, meta = _unwrap(args[0])
    text = next((m.text for m in meta if isinstance(m, _Expect)), None)
    if text is None and _is_model(ann):
        text = f"a table with keys {', '.join(ann.model_fields)}"
    return (ann if _is_model(ann) else None), text


def _describe_error(err: Mapping[str, Any], root: type[BaseModel]) -> list[str]:
    loc = tuple(err["loc"])
    kind = err["type"]
    path = _dotted(loc)
    value = err.get("input")
    if kind == "value_error" and isinstance(err.get("ctx", {}).get("error"), _Problems):
        return [
            f"{_dotted(loc + rel)}: got {_show(v)}; expected {what}"
            for rel, v, what in err["ctx"]["error"].problems
        ]
    if kind == "extra_forbidden":
        parent, _ = _resolve(root, loc[:-1])
        allowed = ", ".join(parent.model_fields) if parent is not None else "?"
        return [f"{path}: unknown key {str(loc[-1])!r} (allowed: {allowed})"]
    _, expect = _resolve(root, loc)
    if kind == "finite_number":
        expect = "a finite number"
    if expect is None:
        msg = str(err.get("msg", kind))
        expect = msg.removeprefix("Input should be ").removeprefix("Value error, ")
    if kind == "missing":
        return [f"{path}: missing required key; expected {expect}"]
    return [f"{path}: got {_show(value)}; expected {expect}"]


def _set_path(data: Any, parts: list[str], value: Any, full: str) -> Any:
    """Copy of nested ``data`` with ``value`` at ``parts`` (dict keys / sequence indices)."""
    if not parts:
        return value
    head, rest = parts[0], parts[1:]
    if isinstance(data, (list, tuple)):
        try:
            i = int(head)
        except ValueError:
            raise ScenarioError([f"{full}: {head!r} is not an index into a list"]) from None
        if not -len(data) <= i < len(data):
            raise ScenarioError([f"{full}: index {i} out of range (length {len(data)})"])
        out = list(data)
        out[i] = _set_path(out[i], rest, value, full)
        return out
    if isinstance(data, Mapping):
        out_d = dict(data)
        # an unknown key is kept so that validation reports it with the allowed keys
        out_d[head] = _set_path(out_d.get(head, {} if rest else None), rest, value, full)
        return out_d
    raise ScenarioError([f"{full}: cannot set a field inside {_show(data)}"])


# --------------------------------------------------------------------------------- TOML writer


def _toml_str(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write non-finite float {v!r} to TOML")
        return repr(v)  # shortest round-trip repr; always TOML-valid for finite floats
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, BaseModel):
        inner = ", ".join(f"{k} = {_toml_value(getattr(v, k))}" for k in type(v).model_fields)
        return "{ " + inner + " }"
    if isinstance(v, (tuple, list)):
        if v and isinstance(v[0], BaseModel):
            return "[\n" + "".join(f"    {_toml_value(x)},\n" for x in v) + "]"
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _to_toml(s: Scenario) -> str:
    lines = ["# tdsmc scenario (written by Scenario.to_toml)"]
    sections = []
    for key in type(s).model_fields:
        v = getattr(s, key)
        if v is None:  # an optional section or field left out (TOML has no null)
            continue
        if isinstance(v, BaseModel):
            sections.append((key, v))
        else:
            lines.append(f"{key} = {_toml_value(v)}")
    for key, sec in sections:
        lines.append("")
        lines.append(f"[{key}]")
        for k in type(sec).model_fields:
            if getattr(sec, k) is not None:
                lines.append(f"{k} = {_toml_value(getattr(sec, k))}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------- loading


def scenario_dir() -> Path:
    """Directory of the scenarios shipped with tdsmc (``tdsmc/scenarios/*.toml``)."""
    return Path(__file__).resolve().parent / "scenarios"


def available_scenarios() -> list[str]:
    """Names accepted by :func:`load_scenario` besides paths (file stems in scenario_dir)."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``"paper"``) or a TOML file by path.

    A string without a path separator and without a ``.toml`` suffix is a shipped name;
    anything else is a path. Problems raise :class:`ScenarioError` prefixed by the file.
    """
    if isinstance(name_or_path, str) and not (
        "/" in name_or_path or "\\" in name_or_path or name_or_path.endswith(".toml")
    ):
        path = scenario_dir() / f"{name_or_path}.toml"
        if not path.is_file():
            names = ", ".join(available_scenarios()) or "none"
            raise ScenarioError(
                [
                    f"unknown scenario {name_or_path!r} (shipped: {names}); "
                    "pass a path to a .toml file for your own"
                ]
            )
    else:
        path = Path(name_or_path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(["no such file"], source=source) from None
    except OSError as exc:
        raise ScenarioError([f"cannot read file: {exc.strerror or exc}"], source=source) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            [f"invalid TOML: not UTF-8 (byte offset {exc.start})"], source=source
        ) from None
    return Scenario.from_toml(text, source=source, base_dir=path.parent)
