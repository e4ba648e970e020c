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
``tau_max = [35, 55, 30]`` N·m). The plant is eq. (25) with friction and disturbance,
``M qdd + C qd + G + tau_F = tau - tau_d`` (see :mod:`tdsmc.plant`).
"""

from __future__ import annotations

import difflib
import functools
import inspect
import math
import stat
import tomllib
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainValidator,
    ValidationError,
    model_validator,
)

__all__ = [
    "DEFAULT_SUBSTEPS",
    "MAX_FILE_BYTES",
    "MAX_RUN_BYTES",
    "MAX_SAMPLES",
    "SUBSTEPS_RANGE",
    "ROBOT_N_DOF",
    "DisturbanceSection",
    "DisturbanceTerm",
    "ActuatorSection",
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
    "SensorsSection",
    "Preflight",
    "TimeSection",
    "UncertaintySection",
    "available_scenarios",
    "check_substeps",
    "describe_changes",
    "load_scenario",
    "preflight",
    "run_memory",
    "scenario_dir",
]

#: RK4 substeps per sample of the plant integration (``[time] substeps``).
DEFAULT_SUBSTEPS = 2

#: Allowed RK4 substeps per sample, for ``[time] substeps`` and every ``substeps`` override.
SUBSTEPS_RANGE = (1, 1000)

#: Largest memory (bytes) one run may need for its outputs, its reference trajectory and its
#: disturbance table, as estimated by :func:`preflight` before any work (1 GiB). A scenario
#: above it is refused with a message naming the fields to change.
MAX_RUN_BYTES = 1 << 30

#: Largest scenario file :func:`load_scenario` reads (1 MiB; the paper's is about 4 KiB).
MAX_FILE_BYTES = 1 << 20

#: Deepest nesting of lists and tables accepted in scenario data (the paper's deepest value,
#: ``disturbance.terms[i].joint``, sits 4 levels down); deeper data is reported, not recursed.
MAX_NESTING = 32

#: Largest number of samples ``round(duration / sample_time) + 1`` a scenario may ask for
#: (guards against a typo such as ``sample_time_s = 1e-9`` allocating gigabytes).
MAX_SAMPLES = 100_000_000

#: Number of joints of the closed-form robot models (the others are read from their files).
ROBOT_N_DOF: dict[str, int] = {"fara_at2": 3}

_INT64_MAX = 2**63 - 1  # TOML integers are 64-bit


# ------------------------------------------------------------------------------ field helpers


#: the (section, field) pairs that hold one value per joint: their length must be the robot's n_dof
PER_JOINT_FIELDS = (
    ("friction", "viscous"),
    ("friction", "coulomb"),
    ("limits", "tau_max"),
    ("initial", "q_offset_rad"),
    ("initial", "qd_rad_s"),
    ("uncertainty", "damping"),
    ("uncertainty", "armature"),
    ("sensors", "encoder_counts_per_rev"),
    ("sensors", "position_noise_std_rad"),
    ("sensors", "velocity_noise_std_rad_s"),
    ("disturbance", "random_std_nm"),
)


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


def _one_or_per_joint(*, integer: bool = False, text: str, le: float | None = None):
    """One value for every joint or a list of one per joint (a list's length is checked against
    the robot's joints with the other :data:`PER_JOINT_FIELDS`). Each value: a finite number
    >= 0 (an integer accepted), or with ``integer`` an integer that is 0 or >= 2 and < 2**53
    (no bools, no floats); ``text`` says so in error messages."""

    def ok(x: Any) -> bool:
        if isinstance(x, bool):
            return False
        if integer:
            return isinstance(x, int) and (x == 0 or 2 <= x < 2**53)
        return isinstance(x, (int, float)) and math.isfinite(x) and 0 <= x <= (le or math.inf)

    def check(v: Any) -> Any:
        conv = int if integer else float
        if isinstance(v, (list, tuple)):
            if not v or not all(ok(x) for x in v):
                raise ValueError(text)
            return tuple(conv(x) for x in v)
        if not ok(v):
            raise ValueError(text)
        return conv(v)

    # typed Any for pydantic (the validator above is the whole check; a union type would make
    # pydantic's serializer warn about the tuple it returns)
    return Annotated[Any, PlainValidator(check), _Expect(text)]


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
            raise ScenarioError.from_validation_error(exc, cls, data=kwargs) from None


class _Model(BaseModel, metaclass=_ModelMeta):
    """Common base: strict, frozen, no unknown keys; constructor errors become ScenarioError."""

    model_config = _CONFIG


# ------------------------------------------------------------------------------------ sections


class TimeSection(_Model):
    """``[time]``: run length, sampling time (section 4: 1 ms) and plant RK4 substeps."""

    duration_s: Pos = 20.0
    sample_time_s: Pos = 0.001
    substeps: _int(ge=SUBSTEPS_RANGE[0], le=SUBSTEPS_RANGE[1]) = DEFAULT_SUBSTEPS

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
    ``locked_joints`` removes joints from the model, each locked at 0 (clipped into its limits),
    in addition to a bundled robot's own locks (the Panda's fingers).
    ``end_effector`` names the frame whose origin follows a Cartesian ``[reference]`` (and
    carries the ``[uncertainty]`` payload): default the bundled robot's tool frame
    (``panda_hand_tcp``, ``tool0``, the FARA AT2's ``tool``), else the file's last frame.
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
    end_effector: Annotated[str | None, Field(min_length=1), _Expect("a frame name")] = None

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
    """``[disturbance]``: tau_d(t) as a sum of sinusoids (``terms``) plus, when
    ``random_std_nm`` is not 0, a seeded random band-limited torque of that standard deviation
    per joint whose spectrum is flat up to ``random_bandwidth_hz`` (:mod:`tdsmc.sensors`,
    docs/sensors.md); enters eq. (25) as ``tau - tau_d``."""

    terms: Annotated[
        tuple[Annotated[DisturbanceTerm, _Expect(f"a table with keys {_TERM_KEYS}")], ...],
        BeforeValidator(_as_tuple),
        _Expect(f"a list of tables with keys {_TERM_KEYS}"),
    ] = Field(default_factory=_paper_disturbance)
    random_std_nm: _one_or_per_joint(
        text="a number in 0..1e9 (N·m) or a list of one per joint", le=1e9) = 0.0  # fmt: skip
    random_bandwidth_hz: Pos = 5.0


def _any_on(v: Any) -> bool:
    return any(v) if isinstance(v, tuple) else bool(v)


class SensorsSection(_Model):
    """``[sensors]``: what the controller measures instead of the true ``(q, qd)`` (all off by
    default; docs/sensors.md gives the equations).

    * ``encoder_counts_per_rev``: 0 (ideal) or the counts per revolution N of each joint's
      encoder, ``q_m = round(q / step) step`` with ``step = 2 pi / N`` (one number or one per
      joint);
    * ``position_noise_std_rad``, ``velocity_noise_std_rad_s``: white Gaussian noise on the
      measured position (before the quantisation) and velocity (one number or one per joint);
    * ``velocity_source``: ``"measured"`` (``qd + noise``) or ``"finite_difference"``
      (``(q_m[k] - q_m[k-1]) / K + noise``, of the quantised, noisy position);
    * ``delay_samples``: the controller at sample k sees the measurement of sample
      ``max(k - d, 0)``.
    """

    encoder_counts_per_rev: _one_or_per_joint(
        integer=True, text="0 (ideal) or an integer >= 2 and < 2**53 (counts per revolution), "
        "or a list of one per joint") = 0  # fmt: skip
    position_noise_std_rad: _one_or_per_joint(
        text="a number in 0..1e3 (rad) or a list of one per joint", le=1e3) = 0.0  # fmt: skip
    velocity_noise_std_rad_s: _one_or_per_joint(
        text="a number in 0..1e6 (rad/s) or a list of one per joint", le=1e6) = 0.0  # fmt: skip
    velocity_source: Annotated[
        Literal["measured", "finite_difference"], _Expect("'measured' or 'finite_difference'")
    ] = "measured"
    delay_samples: _int(ge=0, le=MAX_SAMPLES) = 0

    @property
    def active(self) -> bool:
        """True when the controller does not see the true state."""
        return (_any_on(self.encoder_counts_per_rev) or _any_on(self.position_noise_std_rad)
                or _any_on(self.velocity_noise_std_rad_s) or self.delay_samples > 0
                or self.velocity_source != "measured")  # fmt: skip


class ActuatorSection(_Model):
    """``[actuator]``: between the saturated command and the joint (off by default;
    docs/sensors.md): a transport delay of ``delay_samples`` samples (zero torque before the
    first command arrives), then a first-order lag ``T dtau/dt = u - tau`` with
    ``T = lag_time_constant_s`` (0: none), integrated exactly over each RK4 stage."""

    delay_samples: _int(ge=0, le=MAX_SAMPLES) = 0
    lag_time_constant_s: NonNeg = 0.0

    @property
    def active(self) -> bool:
        """True when the joint does not receive the saturated command as it is."""
        return self.delay_samples > 0 or self.lag_time_constant_s > 0.0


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
    """``[limits]``: symmetric actuator saturation, ``-tau_max <= tau <= tau_max`` (N·m)."""

    tau_max: _vec(_num(gt=0, le=1e9), what="one per joint") = (35.0, 55.0, 30.0)  # 1e9: drawable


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
    "for the baselines and torque limits +-[35, 55, 30] N·m."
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
    sensors: SensorsSection = Field(default_factory=SensorsSection)
    actuator: ActuatorSection = Field(default_factory=ActuatorSection)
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
        cartesian = out.get("reference") is not None and "joint_reference" not in out
        if cartesian:  # a Cartesian [reference] of this robot (numerical IK)
            defaults["name"] = f"{defaults['name'].removesuffix('_task')}_cartesian"
            defaults["description"] = (
                f"{RobotSection.model_validate(robot).display_name} tracking a Cartesian path "
                "of its end-effector ([reference], numerical IK: tdsmc.robots.ik); the other "
                "fields the robot's defaults (tdsmc.reference.robot_defaults)."
            )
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
        problems = _cross_problems(lambda path, whole=True: _get_path(self, path))
        problems.extend(self._robot_problems())
        if problems:
            raise _Problems(problems)
        return self

    def _robot_problems(self) -> list[tuple[tuple[str | int, ...], Any, str]]:
        """The rules that need the robot: one entry per joint of a robot other than the paper's
        (loaded from its file), the task's kind and its limits."""
        problems: list[tuple[tuple[str | int, ...], Any, str]] = []
        model = self.robot.display_name
        closed_form = self.robot.model in ROBOT_N_DOF and not self.robot.locked_joints
        robot = None  # the paper's robot is not loaded to validate its scenario
        if closed_form and self.robot.end_effector not in (None, "tool"):
            problems.append((("robot", "end_effector"), self.robot.end_effector,
                             "'tool' for fara_at2 (its closed-form inverse kinematics)"))  # fmt: skip
        if not closed_form or self.joint_reference is not None:
            try:
                robot = self.robot_info()
            except ValueError as exc:
                if self.robot.end_effector is not None and str(exc).startswith("ee_frame"):
                    return [(("robot", "end_effector"), self.robot.end_effector,
                             f"a frame of {model}: {str(exc).partition('; expected ')[2]}")]  # fmt: skip
                key = next(k for k in ("model", "urdf", "mjcf") if getattr(self.robot, k))
                return [(("robot", key), self.robot.source, f"a loadable robot: {exc}")]
        if not closed_form:  # the closed form's per-joint fields: _cross_problems
            n = robot.n_dof
            for sec, key in PER_JOINT_FIELDS:
                v = getattr(getattr(self, sec), key)
                if isinstance(v, tuple) and len(v) != n:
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
        elif self.reference is not None and not closed_form:
            from .robots.ik import chain

            try:
                n_move = int(chain(robot).on_chain.sum())
            except ValueError as exc:  # a frame fixed to the base
                n_move = None
                problems.append((("robot", "end_effector"), robot.ee_frame, f"a frame moved by "
                                 f"the arm's joints ({exc})"))  # fmt: skip
            if n_move is not None and n_move < 3:
                problems.append((("reference",), self.reference, (
                    f"[joint_reference] for {model} (a Cartesian [reference] moves the end "
                    f"effector's point in 3-D: it needs at least 3 joints moving frame "
                    f"{robot.ee_frame!r}, which has {n_move})")))  # fmt: skip
        if self.joint_reference is not None:
            from .reference import check_joint_task

            problems.extend(check_joint_task(self.joint_reference, robot))
        return problems

    # ------------------------------------------------------------------ construction helpers

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None) -> Scenario:
        """Validate a (TOML-shaped) mapping; raise :class:`ScenarioError` listing all problems.

        Partial data is not the paper: without ``name`` it is ``"paper+overrides"``, without
        ``description`` the description lists what differs from the paper
        (:func:`describe_changes`). ``from_dict({})`` is the paper.
        """
        if isinstance(data, (Mapping, list, tuple)):
            data = _limit_nesting(data)
        try:
            sc = cls.model_validate(data)
            if isinstance(data, Mapping) and data and not {"name", "description"} <= set(data):
                changed = bool(_changes(sc, Scenario()))
                update = {}
                if "name" not in data and changed:
                    update["name"] = "paper+overrides"
                if "description" not in data and changed:
                    update["description"] = describe_changes(sc)
                sc = sc.model_copy(update=update)
            return sc
        except ValidationError as exc:
            raise ScenarioError.from_validation_error(exc, cls, source=source, data=data) from None
        except RecursionError:  # pragma: no cover - _limit_nesting prevents it
            raise ScenarioError(["data nested too deeply"], source=source) from None

    @classmethod
    def from_toml(
        cls, text: str, *, source: str | None = None, base_dir: str | Path | None = None
    ) -> Scenario:
        """Parse and validate TOML text; a relative ``robot.urdf`` / ``robot.mjcf`` path is
        taken relative to ``base_dir`` (the scenario file's folder) when it is given."""
        data = _parse_toml(text, source)
        _resolve_robot_paths(data, base_dir)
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
        if sc.robot.model != "fara_at2":
            from .reference import robot_defaults

            d = robot_defaults(sc.robot)
            sc = sc.model_copy(update={"name": d["name"], "description": d["description"]})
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
        (``with_overrides(time__substeps=4, seed=3)``). Unless the overrides set them, a copy
        that differs gets its own identity: the name gains ``+overrides`` (``"paper"`` ->
        ``"paper+overrides"``) and the description lists the changes (:func:`describe_changes`).
        """
        items = dict(overrides or {})
        items.update({k.replace("__", "."): v for k, v in kwargs.items()})
        data: Any = self.model_dump(mode="python")
        for path, value in items.items():
            data = _set_path(data, path.split("."), value, path)
        new = type(self).from_dict(data)
        if not _changes(new, self):
            return new
        suffix = "+overrides"
        generated = self.description == _PAPER_DESCRIPTION or self.description.startswith(
            _CHANGES_PREFIX
        )
        update = {}
        if generated and self.name in ("paper", "paper" + suffix) and not _changes(new, Scenario()):
            # overridden back to the paper's values: the paper again
            update = {"name": "paper", "description": _PAPER_DESCRIPTION}
        else:
            # a changed scenario is not the one it came from: "paper" -> "paper+overrides"
            update["name"] = self.name if self.name.endswith(suffix) else self.name + suffix
            update["description"] = (
                describe_changes(new) if generated else describe_changes(new, base=self)
            )
        update = {k: v for k, v in update.items() if k not in items}
        return new.model_copy(update=update)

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
        return load_robot(section.source, locked_joints=section.locked_joints,
                          ee_frame=section.end_effector)  # fmt: skip
    except RobotError as exc:
        raise ValueError(str(exc)) from None


def _resolve_robot_paths(data: Any, base_dir: str | Path | None) -> None:
    """Make a relative ``robot.urdf`` / ``robot.mjcf`` of TOML ``data`` relative to ``base_dir``
    (the scenario file's folder), in place."""
    robot = data.get("robot") if isinstance(data, dict) else None
    if base_dir is None or not isinstance(robot, dict):
        return
    for key in ("urdf", "mjcf"):
        v = robot.get(key)
        if isinstance(v, str) and v and not Path(v).expanduser().is_absolute():
            robot[key] = str(Path(base_dir) / v)


# ------------------------------------------------------------------------ cross-field checks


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
    model = get(("robot", "model"))
    n = ROBOT_N_DOF.get(model) if isinstance(model, str) else None
    if get(("robot", "locked_joints")):  # any other robot: Scenario._robot_problems
        n = None
    if n is not None:
        for sec, key in PER_JOINT_FIELDS:
            v = get((sec, key))
            if isinstance(v, (list, tuple)) and len(v) != n:
                problems.append(
                    ((sec, key), v, f"a list of {n} numbers (one per joint of {model})")
                )
        terms = get(("disturbance", "terms"), False)
        n_terms = len(terms) if isinstance(terms, (list, tuple)) else 0
        for i in range(n_terms):
            joint = get(("disturbance", "terms", i, "joint"))
            if not isinstance(joint, _Bad) and joint >= n:
                problems.append(
                    (
                        ("disturbance", "terms", i, "joint"),
                        joint,
                        f"a joint index in 0..{n - 1} ({model} has {n} joints)",
                    )
                )
    T, K = get(("time", "duration_s")), get(("time", "sample_time_s"))
    if not isinstance(T, _Bad) and not isinstance(K, _Bad):
        steps = T / K
        if not math.isfinite(steps):
            problems.append(
                (
                    ("time", "sample_time_s"),
                    K,
                    f"a sample time giving a finite number of steps over time.duration_s ({T!r})",
                )
            )
        elif abs(steps - round(steps)) > 1e-9 * steps:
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


def _raw_getter(data: Any, bad_locs: list[tuple[str | int, ...]]):
    """``get`` for :func:`_cross_problems` on raw (unvalidated) data: a value that did not
    validate (any error at, above or below its path) is _BAD; an absent one is its default."""
    paper = Scenario.model_construct()  # defaults without validation (no recursion)

    def get(path: tuple[str | int, ...], whole: bool = True) -> Any:
        # whole=False: only an error at or above the path makes it _BAD (a list whose items
        # are checked one by one)
        for loc in bad_locs:
            above = len(loc) <= len(path) and tuple(path[: len(loc)]) == loc
            below = len(loc) > len(path) and loc[: len(path)] == tuple(path)
            if above or (whole and below):
                return _BAD
        node: Any = data
        default: Any = paper
        for part in path:
            if default is not _BAD:
                try:
                    default = default[part] if isinstance(part, int) else getattr(default, part)
                except (IndexError, AttributeError):
                    default = _BAD
            if node is _BAD:
                continue
            if isinstance(part, str) and isinstance(node, Mapping) and part in node:
                node = node[part]
            elif isinstance(part, int) and isinstance(node, (list, tuple)) and part < len(node):
                node = node[part]
            elif isinstance(part, str) and isinstance(node, BaseModel) and hasattr(node, part):
                node = getattr(node, part)
            elif isinstance(part, str) and isinstance(node, Mapping):
                node = _BAD  # absent: use the default
            else:
                return _BAD
        return default if node is _BAD else node

    return get


# ------------------------------------------------------------------------------------- errors


class ScenarioError(ValueError):
    """An invalid scenario. ``problems`` holds one line per problem (without the source)."""

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        # one line per problem, whatever a key, a value or a file name holds
        self.problems = [_one_line(p) for p in problems]
        self.source = _one_line(source) if source is not None else None
        prefix = f"{source}: " if source else ""
        super().__init__("\n".join(prefix + p for p in self.problems))

    @classmethod
    def from_validation_error(
        cls,
        exc: ValidationError,
        root: type[BaseModel] = Scenario,
        source: str | None = None,
        data: Any = None,
    ) -> ScenarioError:
        """One line per problem of ``exc``; with the raw ``data`` of a :class:`Scenario`, also
        the cross-field problems among the fields that did validate (all problems at once)."""
        lines: list[str] = []
        errors = exc.errors(include_url=False)
        for err in errors:
            lines.extend(_describe_error(err, root))
        if root is Scenario and isinstance(data, Mapping):
            get = _raw_getter(data, [tuple(e["loc"]) for e in errors])
            lines.extend(
                f"{_dotted(loc)}: got {_show(v)}; expected {what}"
                for loc, v, what in _cross_problems(get)
            )
        return cls(lines, source=source)


def _show(v: Any, limit: int = 120) -> str:
    """``repr`` of a value for a message, shortened when long (a 10**6-item list, a 500-deep
    nest) so that the message stays readable."""
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, BaseModel):
        v = v.model_dump(mode="json")
    try:
        text = repr(v)
    except RecursionError:  # pragma: no cover - deep data is cut by _limit_nesting first
        text = f"<{type(v).__name__} nested too deeply to show>"
    if len(text) > limit:
        size = f", {len(v)} items" if isinstance(v, (list, dict, str)) else ""
        text = f"{text[: limit - 20]}... ({len(text)} characters{size})"
    return text


class _TooDeep:
    """Stands in for data nested deeper than :data:`MAX_NESTING` (so that validation reports
    it as a wrong value, together with every other problem, instead of recursing into it)."""

    def __repr__(self) -> str:
        return f"<lists or tables nested more than {MAX_NESTING} levels deep>"


def _limit_nesting(data: Any) -> Any:
    """Copy of ``data`` with every list/table deeper than :data:`MAX_NESTING` replaced by a
    :class:`_TooDeep` marker. Iterative: no recursion, whatever the depth."""

    def shallow(node: Any) -> Any:
        if isinstance(node, Mapping):
            return dict(node)
        if isinstance(node, (list, tuple)):
            return list(node)
        return node

    root = shallow(data)
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        keys = list(node) if isinstance(node, dict) else range(len(node))
        for k in keys:
            child = node[k]
            if isinstance(child, (Mapping, list, tuple)):
                if depth >= MAX_NESTING:
                    node[k] = _TooDeep()
                else:
                    node[k] = shallow(child)
                    stack.append((node[k], depth + 1))
    return root


def _one_line(text: str) -> str:
    return str(text).replace("\r", "\\r").replace("\n", "\\n")


def _dotted(loc: tuple[str | int, ...]) -> str:
    """``time.duration_s``; a key that is not a plain name is quoted (``limits.'a b'``)."""
    parts = [p if isinstance(p, str) and p.isidentifier() else (
        str(p) if isinstance(p, int) else repr(p)) for p in loc]  # fmt: skip
    return ".".join(parts) if loc else "<scenario>"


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


def _to_toml(s: Scenario) -> str:
    """The scenario as TOML (``tomli_w``): the top-level fields, then one table per section;
    fields not set (``None``) are left out (TOML has no null). Every number is finite (the
    fields' validation), so the text loads back to an equal scenario."""
    import tomli_w

    data = s.model_dump(mode="python", exclude_none=True)
    return "# tdsmc scenario (written by Scenario.to_toml)\n" + tomli_w.dumps(data)


# ------------------------------------------------------------------------------------- loading


def scenario_dir() -> Path:
    """Directory of the scenarios shipped with tdsmc (``tdsmc/scenarios/*.toml``)."""
    return Path(__file__).resolve().parent / "scenarios"


def available_scenarios() -> list[str]:
    """Names accepted by :func:`load_scenario` besides paths (file stems in scenario_dir)."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def _is_path(name_or_path: str | Path) -> bool:
    """A Path, or a string with a path separator or a ``.toml`` suffix (else a shipped name)."""
    if isinstance(name_or_path, Path):
        return True
    return "/" in name_or_path or "\\" in name_or_path or name_or_path.endswith(".toml")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``"paper"``) or a TOML file by path.

    A string without a path separator and without a ``.toml`` suffix is a shipped name;
    anything else is a path. Problems raise :class:`ScenarioError` prefixed by the file.
    """
    if isinstance(name_or_path, str) and not _is_path(name_or_path):
        path = scenario_dir() / f"{name_or_path}.toml"
        if not path.is_file():
            names = ", ".join(available_scenarios()) or "none"
            raise ScenarioError(
                [
                    f"unknown scenario {name_or_path!r} (shipped: {names}); "
                    "pass a path to a .toml file for your own"
                ]
            )
    elif isinstance(name_or_path, (str, Path)):
        path = Path(name_or_path)
    else:
        raise ScenarioError(
            [
                f"scenario: got {_show(name_or_path)}; expected a shipped name "
                f"({', '.join(available_scenarios())}) or a path to a .toml file"
            ]
        )
    source = str(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ScenarioError(["no such file"], source=source) from None
    except (OSError, ValueError) as exc:
        raise ScenarioError([f"cannot read file: {_os_reason(exc)}"], source=source) from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError(["is a directory; expected a .toml file"], source=source)
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(["not a regular file; expected a .toml file"], source=source)
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(
            [
                f"file of {st.st_size} bytes; a scenario file is at most {MAX_FILE_BYTES} bytes "
                "(tdsmc.scenario.MAX_FILE_BYTES)"
            ],
            source=source,
        )
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError([f"cannot read file: {_os_reason(exc)}"], source=source) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(
            [f"file larger than {MAX_FILE_BYTES} bytes (tdsmc.scenario.MAX_FILE_BYTES)"],
            source=source,
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            [f"invalid TOML: not UTF-8 (byte offset {exc.start})"], source=source
        ) from None
    data = _parse_toml(text, source)
    if not data:
        raise ScenarioError(
            [
                "the file sets no field; a scenario file changes at least one field of the "
                "paper's scenario. To run the paper's scenario itself, name it: 'paper' "
                '(tdsmc check paper, tdsmc simulate --scenario paper, load_scenario("paper"))'
            ],
            source=source,
        )
    _resolve_robot_paths(data, path.parent)
    if "name" not in data:
        # a partial file is not the paper: it is named after the file (ts.toml -> "ts")
        data["name"] = path.stem if path.stem and path.stem != "paper" else "paper+overrides"
    return Scenario.from_dict(data, source=source)


def _parse_toml(text: str, source: str | None) -> dict[str, Any]:
    """``tomllib.loads`` with its failures (syntax, nesting too deep for the parser) as one
    :class:`ScenarioError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"invalid TOML: {exc}"], source=source) from None
    except RecursionError:
        raise ScenarioError(
            ["invalid TOML: arrays or inline tables nested too deeply to parse"], source=source
        ) from None


def _os_reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = d
    return out


def _changes(new: Scenario, old: Scenario) -> list[str]:
    """``field = new (paper: old)`` for every field of ``new`` that differs from ``old``
    (name, description excluded); a list field is compared whole."""
    a = _flat({k: v for k, v in new.to_dict().items() if k not in ("name", "description")})
    b = _flat({k: v for k, v in old.to_dict().items() if k not in ("name", "description")})
    return [f"{k} = {_show(a[k], 60)} (was {_show(b.get(k), 60)})" for k in a if a[k] != b.get(k)]


_CHANGES_PREFIX = "The paper's section-4 scenario with these changes: "


def describe_changes(scenario: Scenario, base: Scenario | None = None) -> str:
    """A description of ``scenario`` generated from how it differs from ``base`` (default: the
    paper's scenario), e.g. ``"The paper's section-4 scenario with these changes:
    time.sample_time_s = 0.002 (was 0.001)."``. Partial scenario files and
    :meth:`Scenario.with_overrides` describe themselves with it."""
    if base is None:
        changes = _changes(scenario, Scenario())
        if not changes:
            return "The paper's section-4 scenario, unchanged."
        return _CHANGES_PREFIX + "; ".join(changes) + "."
    changes = _changes(scenario, base)
    return f"{base.description.rstrip()} Changed: {'; '.join(changes) or 'nothing'}."


# ----------------------------------------------------------------------------------- pre-flight


def _did_you_mean(value: Any, choices: typing.Sequence[str]) -> str:
    if isinstance(value, str):
        close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.6)
        if close:
            return f" (did you mean {close[0]!r}?)"
    return ""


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
class Preflight:
    """What :func:`preflight` checked: the loaded scenario, the resolved controller (``None``
    when none was given), the plants, the RK4 substeps every run will use, the reference
    trajectory (already computed, cached) and the estimated memory of one run (bytes)."""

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
    from .controllers import REGISTRY

    return max(len(c().internals) for c in REGISTRY.values())


@functools.cache
def _controller_scenario_error() -> type[ScenarioError]:
    from .controllers import ControllerError

    class ControllerScenarioError(ScenarioError, ControllerError):
        """The problems of a pre-flight that include an unknown controller."""

    ControllerScenarioError.__module__ = __name__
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
              substeps: Any = None, *, max_bytes: int | None = None) -> Preflight:  # fmt: skip
    """Check, before any work, everything a run needs; raise one :class:`ScenarioError` with
    every problem found, else return what was checked (:class:`Preflight`).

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
      lies inside the divergence bounds (else the run would stop at its first sample).
    """
    from .controllers import REGISTRY, ControllerError, ControllerParams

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
    from .sim import PLANTS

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
    if problems:
        raise error(problems, source=source)
    return Preflight(sc, ctrl, plants, sub, ref, run_bytes)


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
    from .reference import ReferencePathError, make_reference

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
