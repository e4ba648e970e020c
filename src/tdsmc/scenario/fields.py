"""The building blocks of the scenario schema: limits, strict field types with the words
their errors use (:class:`~tdsmc.scenario.errors._Expect`), and the frozen model base whose
constructor errors are :class:`~tdsmc.scenario.errors.ScenarioError`."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainValidator,
    ValidationError,
)

from .errors import ScenarioError, _Expect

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

