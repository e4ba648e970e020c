"""Validated description of one simulation experiment (the paper's section 4 by default).

A :class:`Scenario` is an immutable pydantic model whose defaults *are* the paper's scenario
(``Scenario() == load_scenario("paper")``): the FARA AT2 of ``docs/model.md`` tracking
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

#: Number of joints of each robot model a scenario may name.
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


class RobotSection(_Model):
    """``[robot]``: which manipulator and which inverse-kinematics branch."""

    model: Annotated[Literal["fara_at2"], _Expect("'fara_at2'")] = "fara_at2"
    elbow: Annotated[Literal[-1, 1], _Expect("-1 or 1")] = -1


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
    """``[uncertainty]``: the baselines' nominal model J0 = s M, V0 = s C, G0 = s G (0.85)."""

    inertia_scale: _num(gt=0, le=10) = 0.85
    coriolis_scale: _num(gt=0, le=10) = 0.85
    gravity_scale: _num(gt=0, le=10) = 0.85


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
    "Section 4 of the paper: 3-DOF SAMSUNG FARA AT2 (docs/model.md) tracking "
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
    reference: ReferenceSection = Field(default_factory=ReferenceSection)
    friction: FrictionSection = Field(default_factory=FrictionSection)
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    uncertainty: UncertaintySection = Field(default_factory=UncertaintySection)
    limits: LimitsSection = Field(default_factory=LimitsSection)
    initial: InitialSection = Field(default_factory=InitialSection)
    metrics: MetricsSection = Field(default_factory=MetricsSection)
    divergence: DivergenceSection = Field(default_factory=DivergenceSection)

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        problems: list[tuple[tuple[str | int, ...], Any, str]] = []
        n = ROBOT_N_DOF[self.robot.model]
        model = self.robot.model
        for sec, key in (
            ("friction", "viscous"),
            ("friction", "coulomb"),
            ("limits", "tau_max"),
            ("initial", "q_offset_rad"),
            ("initial", "qd_rad_s"),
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
    def from_toml(cls, text: str, *, source: str | None = None) -> Scenario:
        """Parse and validate TOML text."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError([f"invalid TOML: {exc}"], source=source) from None
        return cls.from_dict(data, source=source)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (lists, not tuples), TOML/JSON-shaped; ``from_dict`` inverts it."""
        return self.model_dump(mode="json")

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
        """Number of joints of the scenario's robot."""
        return ROBOT_N_DOF[self.robot.model]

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
        """The robot model named by ``[robot]`` (a :class:`~tdsmc.robots.fara_at2.FaraAT2`)."""
        from .robots.fara_at2 import FaraAT2

        return FaraAT2(elbow=self.robot.elbow)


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
    while typing.get_origin(annotation) is Annotated:
        meta = list(annotation.__metadata__) + meta
        annotation = typing.get_args(annotation)[0]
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
        if isinstance(v, BaseModel):
            sections.append((key, v))
        else:
            lines.append(f"{key} = {_toml_value(v)}")
    for key, sec in sections:
        lines.append("")
        lines.append(f"[{key}]")
        for k in type(sec).model_fields:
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
    return Scenario.from_toml(text, source=source)
