"""Controller parameter objects and the plain-Python ``init`` / ``step`` interface.

Every controller is a pair: a frozen, validated parameter model (pydantic) and a compiled kernel
``kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, internals_out)`` that
reads the packed parameter vector ``p``, updates the explicit ``state`` array in place (TDE's
delayed torque and positions, the auxiliary state gamma, integrators) and writes the commanded
torque. ``M0, h0`` are the nominal model's inertia and bias (``V0 qd + G0``) at ``(q, qd)``; a
model-free law ignores them. The simulator calls the kernels from its compiled loop; users call
:meth:`ControllerParams.init` and :meth:`ControllerParams.step` (or the function
:meth:`ControllerParams.make_step` returns) from plain Python. Those never hand a kernel an
array whose shape the caller chose unchecked: one compiled call (:mod:`._checked`) checks every
length and value, runs the kernel on a copy of the state and returns the applied torque
(eq. 33) by default.
"""

from __future__ import annotations

import math
import operator
import re
import weakref
from typing import Annotated, ClassVar

import numpy as np
from numba.core import config as numba_config
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError

from .common import as_joint_vector


def _a_number(value):
    """Refuse what pydantic's lax mode would turn into a float: ``True`` (1.0) and strings."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise PydanticCustomError("float_type", "Input should be a valid number")
    return value


PositiveFloat = Annotated[float, BeforeValidator(_a_number), Field(gt=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, BeforeValidator(_a_number), Field(allow_inf_nan=False)]
#: a plain number setting (its range given by the field): ``True`` and strings are refused, as
#: for every other number of a controller
Number = Annotated[float, BeforeValidator(_a_number)]
#: a gain that is either one number for every joint or one per joint
PerJoint = PositiveFloat | Annotated[tuple[PositiveFloat, ...], Field(min_length=1)]


class ControllerError(ValueError):
    """Invalid controller parameters or step inputs; the message names the field or argument,
    the value and what was expected, one line per problem."""


class StepInputError(ControllerError, TypeError):
    """An argument of a step function (``state``, ``t``, ``q``, ``qd``, ``ref``, ``M0``, ``h0``)
    of the wrong type, shape or dtype, or not finite. Both a ``ValueError`` and a ``TypeError``."""


class StepOutputError(ControllerError, ArithmeticError):
    """The control law's torque or new state is not finite for finite inputs (inputs far outside
    the law's numerical range). Nothing is returned; the caller's state is unchanged."""


#: pydantic error types -> what was expected, in plain words
_EXPECTED = {
    "finite_number": "a finite number",
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "a string",
    "tuple_type": "a list of numbers",
    "list_type": "a list",
    "missing": "a value (required)",
}
_TYPE_ERRORS = {"float_type", "float_parsing", "int_type", "int_parsing", "tuple_type", "list_type"}
_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def _expected(e: dict) -> str:
    ctx = e.get("ctx") or {}
    kind = e["type"]
    for key, op in _BOUNDS.items():
        if key in ctx and kind.startswith(("greater", "less")):
            bound = ctx[key]
            if isinstance(bound, float) and bound.is_integer():
                bound = int(bound)
            return f"a number {op} {bound}"
    if kind == "literal_error":
        return str(ctx.get("expected", "?"))
    if kind == "too_short":
        return f"at least {ctx.get('min_length', 1)} value(s)"
    if kind == "too_long":
        return f"at most {ctx.get('max_length', '?')} value(s)"
    if kind in _EXPECTED:
        return _EXPECTED[kind]
    return str(e.get("msg", kind)).removeprefix("Input should be ")  # pragma: no cover


def _short_repr(value, limit: int = 80) -> str:
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001  (a user object whose repr fails)
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_validation_error(model: str, err: ValidationError) -> str:
    """One line per problem: ``<Model>.<field>: got <value>; expected <condition>``.

    A per-joint gain (one number or one per joint) is a union for pydantic, which reports each
    alternative; only the one the value was meant as is shown (a number for a number, the
    list's entries for a list), with entries named ``field[i]``.
    """
    by_field: dict[str, list[tuple[str | None, dict]]] = {}
    lines = []
    for e in err.errors():
        loc = e["loc"]
        if not loc:
            if e["type"] == "value_error":
                # a model validator's own message (the paper's conditions), already of the form
                # "<Model>.<field>: got <value>; expected <condition>"
                lines.append(str(e["ctx"]["error"]))
            else:  # pragma: no cover
                lines.append(f"{model}: got {_short_repr(e.get('input'))}; expected {_expected(e)}")
            continue
        field = str(loc[0])
        tag = next((x for x in loc[1:] if isinstance(x, str)), None)  # the union alternative
        by_field.setdefault(field, []).append((tag, e))
    for field, errs in by_field.items():
        if errs[0][1]["type"] == "extra_forbidden":
            lines.append(f"{model}.{field}: unknown parameter")
            continue
        tags = {tag for tag, _ in errs}
        if len(tags) > 1:  # a union: keep the alternative matching the value's kind
            value = errs[0][1].get("input")
            as_list = isinstance(value, (list, tuple))
            chosen = [(t, e) for t, e in errs if (t or "").startswith(("tuple", "list")) == as_list]
            if all(e["type"] in _TYPE_ERRORS and len(e["loc"]) == 2 for _, e in chosen):
                lines.append(f"{model}.{field}: got {_short_repr(value)}; expected a number or a "
                             "list of numbers (one per joint)")  # fmt: skip
                continue
            errs = chosen
        for _, e in errs:
            index = "".join(f"[{x}]" for x in e["loc"][1:] if isinstance(x, int))
            lines.append(
                f"{model}.{field}{index}: got {_short_repr(e.get('input'))}; "
                f"expected {_expected(e)}"
            )
    return "\n".join(lines)


def _failed_fields(err: ValidationError) -> set[str]:
    return {str(e["loc"][0]) for e in err.errors() if e["loc"]}


def _conditions_without(cls, data: dict, failed: set[str]) -> list[str]:
    """The model conditions (the paper's) that the fields other than ``failed`` break.

    Pydantic checks them only once every field is valid; checking them with the failed fields
    at their defaults reports every problem at once. A condition that names a failed field is
    left out (it would be about the default, not the user's value).
    """
    rest = {k: v for k, v in data.items() if k not in failed}
    probe = object.__new__(cls)
    try:
        BaseModel.__init__(probe, **rest)
    except ValidationError as err:
        lines = format_validation_error(cls.__name__, err).splitlines()
        names = [re.compile(rf"(?<![\w.]){re.escape(f)}\b|\.{re.escape(f)}\b") for f in failed]
        return [ln for ln in lines if not any(rx.search(ln) for rx in names)]
    return []


class ControllerParams(BaseModel):
    """Base of every controller's parameters: frozen, unknown keys rejected, finite numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: name used by the CLI and :func:`tdsmc.simulate`
    name: ClassVar[str] = ""
    #: True when the law uses the nominal model (J0, V0, G0)
    uses_model: ClassVar[bool] = False
    #: which nominal terms the simulator passes when ``uses_model``: ``"full"`` (``M0 = J0``,
    #: ``h0 = V0 qd + G0``), ``"gravity"`` (``M0 = 0``, ``h0 = G0``) or ``"inertia"``
    #: (``M0 = J0``, ``h0 = 0``)
    model_terms: ClassVar[str] = "full"
    #: names of the per-joint internal signals the kernel writes, in order
    internals: ClassVar[tuple[str, ...]] = ()
    #: the gains ``tdsmc tune`` may change (a :class:`.search.SearchSpace`; None: not tunable)
    search_space: ClassVar[object | None] = None

    def __init__(self, **data):
        try:
            super().__init__(**data)
        except ValidationError as err:
            model = type(self).__name__
            lines = format_validation_error(model, err).splitlines()
            failed = _failed_fields(err)
            if failed:  # the paper's conditions run only on valid fields: check the others too
                lines += _conditions_without(type(self), data, failed)
            raise ControllerError("\n".join(lines)) from None

    # -- to be provided by subclasses --------------------------------------------------------
    def pack(self, n_dof: int, sample_time: float, tau_max) -> np.ndarray:  # pragma: no cover
        """The packed float64 parameter vector ``p`` the compiled kernel reads (layout in the
        subclass's module); ``sample_time`` is K (the TDE delay) and ``tau_max`` the actuator
        limits of eq. (33) for laws that use them."""
        raise NotImplementedError

    def state_size(self, n_dof: int) -> int:  # pragma: no cover
        """Length of the explicit controller state vector for ``n_dof`` joints."""
        raise NotImplementedError

    @staticmethod
    def kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):  # noqa: D401
        """The compiled control law (set by each subclass to its module's ``*_kernel``)."""
        raise NotImplementedError  # pragma: no cover

    # -- shared helpers ------------------------------------------------------------------------
    def vec(self, field: str, n_dof: int) -> np.ndarray:
        """A per-joint parameter as a vector of length ``n_dof`` (a scalar is broadcast)."""
        try:
            return as_joint_vector(getattr(self, field), n_dof, f"{type(self).__name__}.{field}")
        except ValueError as e:
            raise ControllerError(str(e)) from None

    def init(self, n_dof: int) -> np.ndarray:
        """A fresh controller state (all zeros: no history, gamma = 0, integrators empty)."""
        problem = _check_n_dof(n_dof)
        if problem:
            raise ControllerError(f"{type(self).__name__}.init: {problem}")
        return np.zeros(self.state_size(operator.index(n_dof)))

    def step(self, state, t, q, qd, ref, *, sample_time=1e-3, tau_max=None, M0=None, h0=None,
             returns="applied"):  # fmt: skip
        """One control sample from plain Python: ``(tau, new_state)``, ``tau`` in N·m.

        The same as ``self.make_step(len(q), sample_time=..., tau_max=..., returns=...)`` called
        with ``(state, t, q, qd, ref, M0, h0)`` (see :meth:`make_step` for the arguments, the
        checks and which torque is returned: by default the applied, saturated one of
        eq. 33); the number of joints is ``len(q)``. The step function is built once per
        (number of joints, ``sample_time``, ``tau_max``, ``returns``) and reused, so calling
        :meth:`make_step`'s function directly only skips that lookup.
        """
        try:
            n = len(q)
        except Exception:  # noqa: BLE001  (no length: reported below)
            n = None
        tm = tau_max
        if tm.__class__ is np.ndarray:
            tm = (tm.ndim, tm.dtype.num, tm.tobytes())
        elif tm is not None and tm.__class__ is not tuple:
            try:
                a = np.asarray(tm)
                tm = (a.ndim, a.dtype.num, a.tobytes())
            except Exception:  # noqa: BLE001  (make_step reports it)
                tm = []  # unhashable: never cached
        try:
            cache = _STEP_CACHES[id(self)]
        except KeyError:
            cache = _step_cache(self)
        key = (n, sample_time.__class__, sample_time, tm, returns)
        try:
            fn = cache[key]
        except (KeyError, TypeError):  # not built yet, or an unhashable argument
            fn = self._new_step(cache, key, n, q, sample_time, tau_max, returns)
        return fn(state, t, q, qd, ref, M0, h0)

    def _new_step(self, cache, key, n, q, sample_time, tau_max, returns):
        """:meth:`step`'s cache miss: build the step function for ``len(q)`` joints and keep it."""
        expected = f"a vector of 1 to {MAX_N_DOF} joint positions (rad), one per joint"
        if n is None or _check_n_dof(n):
            got = _describe(q)
            try:
                got += f" (shape {np.shape(q)})"
            except Exception:  # noqa: BLE001
                pass
            raise StepInputError(f"q: got {got}; expected {expected}")
        problems = []
        _StepInputs(self.name, n, 0, False)._array(q, "q", (n,), expected, problems)  # equivalent: _array reads neither n_state nor needs_model  # pragma: no mutate
        if problems:
            raise StepInputError(problems[0])
        try:
            fn = self.make_step(n, sample_time=sample_time, tau_max=tau_max, returns=returns)
        except ControllerError as e:
            if "n_dof" not in str(e) and "of them" not in str(e):
                raise
            raise StepInputError(f"q: got {n} joint positions, so n_dof = {n}; but\n{e}") from None
        if len(cache) >= _STEP_CACHE_SIZE:
            cache.clear()
        try:
            cache[key] = fn
        except TypeError:  # an unhashable tau_max or sample_time that make_step accepted
            pass
        return fn

    def make_step(self, n_dof: int, *, sample_time=1e-3, tau_max=None, returns="applied"):
        """Return ``step(state, t, q, qd, ref, M0=None, h0=None) -> (tau, new_state)``.

        ``state`` comes from :meth:`init` (then from the previous call), ``t`` is the sample's
        time (s), ``q, qd`` the measured joint positions (rad) and velocities (rad/s),
        ``ref = (q_ref, qd_ref, qdd_ref)`` the reference at ``t`` (or an array of shape
        (3, n)); ``M0, h0`` the nominal inertia J0(q) (n x n) and bias V0 qd + G0 (n) for the
        model-based laws (NTSMC, NFTSMC, GNTSMC, ctc), ignored by the proposed law.
        ``sample_time`` is the control period K (s, the TDE delay) and ``tau_max`` the actuator
        limits (N·m; one number or one per joint; default no limit, ``inf`` allowed);
        ``n_dof`` is an integer from 1 to ``MAX_N_DOF`` (1000).

        ``tau`` is, by default (``returns="applied"``), the torque to send to the actuators:
        ``tau_applied = tau_SAT(tau_cmd)`` of eq. (33), the commanded torque clipped to
        ``[-tau_max, tau_max]``, i.e. the torque the proposed law's TDE assumes was applied.
        ``returns="commanded"`` returns the law's commanded torque ``tau_cmd`` unclipped (to
        log it, or to saturate it yourself); the state is the same either way.

        Each call is checked before any work, in the same compiled call as the law: every
        argument must be finite and of the step's own length (``n_dof``; ``state`` of length
        :meth:`state_size`), or :class:`StepInputError` names it, its shape or values and what
        was expected (integer arrays and lists are converted; bool, complex, object, strings
        are not). The input ``state`` is never modified; ``new_state`` is a new array. A law
        whose torque or new state is not finite (inputs far outside its numerical range)
        raises :class:`StepOutputError` instead of returning NaN. Typical cost: 2-3 us per call
        (``benchmarks/bench_step.py``).
        """
        name = type(self).__name__
        problems = []
        n_problem = _check_n_dof(n_dof)
        if n_problem:
            problems.append(f"{name}.make_step.{n_problem}")
        if isinstance(sample_time, (bool, np.bool_)) or not isinstance(
            sample_time, (int, float, np.integer, np.floating)
        ) or not (math.isfinite(sample_time) and sample_time > 0):  # fmt: skip
            problems.append(f"{name}.make_step.sample_time: got {_short_repr(sample_time)}; "
                            "expected a finite number > 0 (the control period, s)")  # fmt: skip
        if returns not in ("applied", "commanded"):
            problems.append(f"{name}.make_step.returns: got {_short_repr(returns)}; "
                            "expected 'applied' or 'commanded'")  # fmt: skip
        if n_problem:
            raise ControllerError("\n".join(problems))
        n = operator.index(n_dof)
        tau_max_vec, tm_problem = _tau_max_vector(tau_max, n)
        if tm_problem:
            problems.append(f"{name}.make_step.{tm_problem}")
        try:
            p = self.pack(n, float(sample_time), tau_max_vec) if not problems else None
        except ControllerError as e:
            problems.append(str(e))
        if problems:
            raise ControllerError("\n".join(problems))
        n_state = self.state_size(n)
        from ._checked import N_META, checked_step_for

        kernel = type(self).kernel
        n_int = max(len(self.internals), 1)
        applied = returns == "applied"
        inertia = bool(self.uses_model) and self.model_terms != "gravity"  # the law uses M0
        meta = [n, n_state, 1.0 if inertia else 0.0, n_int, 1.0 if applied else 0.0]
        p_full = np.concatenate([p, tau_max_vec, np.asarray(meta, dtype=np.float64)])
        assert len(meta) == N_META
        p_full.flags.writeable = False
        zeros_M = np.zeros((n, n))
        zeros_h = np.zeros(n)
        zeros_M.flags.writeable = zeros_h.flags.writeable = False
        needs = bool(self.uses_model)
        needs_h0 = needs and self.model_terms != "inertia"  # an inertia-only law reads no h0
        inputs = _StepInputs(self.name, n, n_state, needs, inertia, needs_h0)
        try:  # the checks and the law in one compiled call, bound to this law's kernel
            checked = checked_step_for(kernel)
        except Exception:  # noqa: BLE001 - a law numba cannot compile: checked in Python
            checked = _python_checked(kernel, p_full, n, n_state, n_int, tau_max_vec, applied,
                                      inertia)  # fmt: skip
        convert = inputs.convert
        empty = np.empty
        output_error = inputs.output_error

        # set once a call needed conversions (lists, ints): skip the try. Without the compiler
        # (NUMBA_DISABLE_JIT=1) nothing refuses a list or a wrong dtype, so always convert first.
        converting = bool(numba_config.DISABLE_JIT)

        def step(state, t, q, qd, ref, M0=None, h0=None):
            nonlocal converting
            if M0 is None or h0 is None:
                if needs and (M0 is None or needs_h0):
                    raise StepInputError(inputs.missing_model(M0, h0))
                if M0 is None:
                    M0 = zeros_M
                if h0 is None:
                    h0 = zeros_h
            if converting:
                code = -1
            else:
                try:
                    if t.__class__ is bool:
                        raise TypeError
                    q_ref, qd_ref, qdd_ref = ref
                    tau = empty(n)
                    new_state = empty(n_state)
                    code = checked(p_full, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau,
                                   new_state)  # fmt: skip
                except (TypeError, ValueError):  # a type or layout the compiled call refuses
                    code = -2
            if code < 0:  # convert what can be converted, name what cannot (outside the except)
                args = convert(state, t, q, qd, ref, M0, h0, False)
                if code == -2:  # numba's refusal costs ~0.2 ms: not at every call
                    converting = True
                tau = empty(n)
                new_state = empty(n_state)
                code = checked(p_full, *args, tau, new_state)
            if code:
                if code == 1:  # says which argument and why (the compiled call only knows that)
                    convert(state, t, q, qd, ref, M0, h0)
                    raise StepInputError("step: an input was rejected")  # pragma: no cover
                raise output_error(tau, new_state, state, t, q, qd, ref, M0, h0)
            return tau, new_state

        step.packed_params = p_full[: len(p)]
        step.n_dof = n
        step.returns = returns
        step.__doc__ = (
            f"One checked sample of {name} for {n} joints: (state, t, q, qd, ref, M0=None, "
            f"h0=None) -> (tau, new_state); tau is the {returns} torque (N·m). See "
            "ControllerParams.make_step."
        )
        return step

    def table(self) -> dict[str, object]:
        """Parameters as a flat dict (for the report's Table 1 and metadata)."""
        return self.model_dump(mode="json")


#: the largest number of joints a step accepts (a bound on what it allocates)
MAX_N_DOF = 1000


def _check_n_dof(n_dof) -> str | None:
    """None if ``n_dof`` is a valid number of joints, else the problem (``n_dof: got ...``)."""
    if not isinstance(n_dof, (bool, np.bool_)):
        try:
            n = operator.index(n_dof)
        except TypeError:
            n = None
        if n is not None and 1 <= n <= MAX_N_DOF:
            return None
    return f"n_dof: got {_short_repr(n_dof)}; expected an integer from 1 to {MAX_N_DOF}"


def _describe(x) -> str:
    """A short description of a value for a message: its repr, or an array's shape and dtype."""
    if isinstance(x, np.ndarray):
        if x.ndim == 1 and x.size <= 8 and x.dtype.kind in "biufc":
            text = np.array2string(x, separator=", ", precision=6)
            return f"{text} (shape {x.shape}, dtype {x.dtype})"
        return f"an array of shape {x.shape}, dtype {x.dtype}"
    return f"{type(x).__name__} {_short_repr(x, 60)}"


#: numpy dtype kinds a step or tau_max does not take, in words
_KIND_WORDS = {"b": "bool", "c": "complex", "O": "object", "U": "str", "S": "bytes",
               "M": "datetime", "m": "timedelta", "V": "void"}  # fmt: skip


def _tau_max_vector(tau_max, n: int) -> tuple[np.ndarray, str | None]:
    """``tau_max`` as n limits (N·m) and None, or (anything, the problem)."""
    if tau_max is None:
        return np.full(n, np.inf), None
    expected = f"a number > 0 or {n} of them (N·m, inf for no limit)"
    try:
        arr = np.asarray(tau_max)
        ok_kind = arr.dtype.kind in "iuf" and arr.ndim <= 1
    except Exception:  # noqa: BLE001  (ragged or unconvertible)
        ok_kind = False
    if not ok_kind:
        got = _describe(tau_max)
        if not isinstance(tau_max, np.ndarray) and "arr" in locals():
            got += (
                f" (as an array: shape {arr.shape}, {_KIND_WORDS.get(arr.dtype.kind, arr.dtype)})"
            )
        return np.empty(0), f"tau_max: got {got}; expected {expected}"
    arr = arr.astype(np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        return arr, f"tau_max: got {arr.shape[0]} values; expected {expected}"
    bad = [i for i, v in enumerate(arr) if not v > 0]  # NaN, 0, negative
    if bad:
        shown = ", ".join(f"tau_max[{i}] = {float(arr[i])!r}" for i in bad[:4])
        return arr, f"tau_max: got {shown}; expected {expected}"
    return arr.copy(), None


class _StepInputs:
    """Conversion and diagnosis of a step's arguments (the slow path; the compiled call does the
    fast one). Every problem is collected, then raised at once."""

    def __init__(self, law: str, n: int, n_state: int, needs_model: bool, inertia: bool = False,
                 needs_h0: bool | None = None):  # fmt: skip
        self.law, self.n, self.n_state, self.needs_model = law, n, n_state, needs_model
        self.inertia = inertia
        self.needs_h0 = needs_model if needs_h0 is None else needs_h0

    def missing_model(self, M0, h0) -> str:
        if not self.needs_h0:  # an inertia-only law (scheduled_tde): M0 alone
            return (f"M0: got None; expected the nominal inertia at q: M0 = J0(q), shape "
                    f"({self.n}, {self.n}): the {self.law} law's TDE gain is scheduled on it")  # fmt: skip
        missing = " and ".join(k for k, v in (("M0", M0), ("h0", h0)) if v is None)
        return (f"{missing}: got None; expected the nominal model at (q, qd): M0 = J0(q), "
                f"shape ({self.n}, {self.n}), and h0 = V0 qd + G0, shape ({self.n},): the "
                f"{self.law} law is model-based, so it needs M0 and h0")  # fmt: skip

    def _array(self, x, name, shape, what, problems, values=True):
        """``x`` as a C-contiguous float64 array of ``shape``, or None (the problem appended)."""
        want = f"shape {shape}: {what}, finite"
        try:
            arr = np.asarray(x)
            kind = arr.dtype.kind
        except Exception:  # noqa: BLE001  (a ragged nested list, an object numpy rejects)
            problems.append(f"{name}: got {_describe(x)}; expected an array of {want}")
            return None
        if kind not in "iuf":
            if isinstance(x, np.ndarray):
                got = _describe(x)
            else:
                words = _KIND_WORDS.get(kind, str(arr.dtype))
                got = f"{type(x).__name__} {_short_repr(x, 60)} (as an array: {words} values)"
            problems.append(f"{name}: got {got}; expected real numbers (float or int), {want}")
            return None
        if arr.shape != shape:
            problems.append(f"{name}: got shape {arr.shape}; expected {want}")
            return None
        with np.errstate(over="ignore", invalid="ignore"):
            arr = np.array(arr, dtype=np.float64, order="C")
        if not values:
            return arr
        finite = np.isfinite(arr)
        if not finite.all():
            idx = np.argwhere(~finite)[:4]
            shown = ", ".join(
                f"{name}[{', '.join(str(int(j)) for j in ix)}] = {float(arr[tuple(ix)])!r}"
                for ix in idx
            )
            problems.append(f"{name}: got {shown}; expected finite numbers ({what})")
            return None
        return arr

    def convert(self, state, t, q, qd, ref, M0, h0, values=True):
        """The arguments converted for the compiled call; :class:`StepInputError` with every
        problem if any is invalid (with ``values`` False, NaN and inf are left to the compiled
        call to find)."""
        n, problems = self.n, []
        a = self._array
        vec = (n,)
        st = a(state, "state", (self.n_state,), f"the state from init({n}) or the previous step",
               problems, values)  # fmt: skip
        if isinstance(t, (bool, np.bool_)):
            t_val = None
        else:
            try:
                t_arr = np.asarray(t)
                t_val = float(t_arr) if t_arr.ndim == 0 and t_arr.dtype.kind in "iuf" else None
            except Exception:  # noqa: BLE001
                t_val = None
        if t_val is None or (values and not math.isfinite(t_val)):
            problems.append(f"t: got {_describe(t)}; expected a finite number (the time, s)")
        q_ = a(q, "q", vec, "the joint positions (rad)", problems, values)
        qd_ = a(qd, "qd", vec, "the joint velocities (rad/s)", problems, values)
        refs = [None, None, None]
        if (isinstance(ref, (tuple, list)) and len(ref) == 3) or (
            isinstance(ref, np.ndarray) and ref.ndim == 2 and ref.shape[0] == 3
        ):
            whats = ("q_ref (rad)", "qd_ref (rad/s)", "qdd_ref (rad/s^2)")
            for i in range(3):
                refs[i] = a(ref[i], f"ref[{i}]", vec, whats[i], problems, values)
        else:
            got = f"{type(ref).__name__} of length {len(ref)}" if isinstance(
                ref, (tuple, list)) else _describe(ref)  # fmt: skip
            problems.append(
                f"ref: got {got}; expected a tuple (q_ref, qd_ref, qdd_ref) of 3 vectors of "
                f"shape {vec} (or an array of shape (3, {n}))"
            )
        M0_ = a(M0, "M0", (n, n), "the nominal inertia J0(q)", problems, values)
        h0_ = a(h0, "h0", vec, "the nominal bias V0 qd + G0", problems, values)
        if M0_ is not None and self.inertia and values and not _is_inertia_matrix(M0_):
            problems.append(
                f"M0: got {' '.join(np.array2string(M0_, precision=4, separator=', ').split())}, "
                "which is not symmetric positive definite; "
                f"expected the nominal inertia J0(q), shape ({n}, {n}) (the {self.law} law uses "
                "it as an inertia: a wrong sign, a transposed or non-physical matrix would pass "
                "silently into the torque)"
            )
        if problems:
            raise StepInputError("\n".join(problems))
        return st, t_val, q_, qd_, refs[0], refs[1], refs[2], M0_, h0_

    def output_error(self, tau, new_state, state, t, q, qd, ref, M0, h0) -> StepOutputError:
        """The error for a law whose output is not finite, with the inputs' magnitudes."""
        sizes = []
        for name, x in (("q", q), ("qd", qd), ("ref[0]", ref[0]), ("ref[1]", ref[1]),
                        ("ref[2]", ref[2]), ("h0", h0), ("M0", M0), ("state", state)):  # fmt: skip
            sizes.append(f"{name} {float(np.max(np.abs(x), initial=0.0)):.3g}")
        which = "tau" if not np.isfinite(tau).all() else "new_state"
        return StepOutputError(
            f"{which}: the {self.law} law's output is not finite (tau_cmd = "
            f"{np.array2string(tau, precision=4)}) at t = {float(t)!r} for finite inputs "
            f"(largest magnitudes: {', '.join(sizes)}): they are outside the law's numerical "
            "range. Nothing is returned; the state you hold is unchanged."
        )


def _is_inertia_matrix(M) -> bool:
    """:func:`._checked._is_inertia` in numpy: symmetric to 1e-9 of its diagonal, positive
    definite."""
    d = np.abs(np.diag(M))
    if (np.abs(M - M.T) > 1e-9 * (d[:, None] + d[None, :])).any():
        return False
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


def _python_checked(kernel, p_full, n, n_state, n_int, tau_max, applied, inertia=False):
    """The checked call of :mod:`._checked` for a kernel it does not dispatch to (a law defined
    outside tdsmc): the same checks, in Python."""
    from ._checked import BAD_INPUT, BAD_OUTPUT, OK

    io = np.empty((n_int, n))

    def checked(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, new_state):
        arrays = (state, q, qd, q_ref, qd_ref, qdd_ref, M0, h0)
        shapes = ((n_state,), (n,), (n,), (n,), (n,), (n,), (n, n), (n,))
        for a, shape in zip(arrays, shapes, strict=True):  # equivalent: two fixed tuples of 8  # pragma: no mutate
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous):
                raise TypeError
            if a.shape != shape or not np.isfinite(a).all():
                return BAD_INPUT
        if not isinstance(t, (float, int)) or not math.isfinite(t):
            return BAD_INPUT
        if inertia and not _is_inertia_matrix(M0):
            return BAD_INPUT
        new_state[:] = state
        kernel(p, new_state, float(t), q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)
        if not (np.isfinite(tau).all() and np.isfinite(new_state).all()):
            return BAD_OUTPUT
        if applied:
            np.clip(tau, -tau_max, tau_max, out=tau)
        return OK

    return checked


#: functions built by :meth:`ControllerParams.step`, per parameter object (keyed by ``id``; an
#: entry is dropped when its object is garbage-collected). Parameter objects are frozen, so a
#: cached function can never go stale. (A dict on the object itself would take part in
#: pydantic's ``==``.)
_STEP_CACHES: dict[int, dict] = {}
_STEP_CACHE_SIZE = 8


def _step_cache(params: ControllerParams) -> dict:
    key = id(params)
    cache = _STEP_CACHES.get(key)
    if cache is None:
        cache = _STEP_CACHES[key] = {}
        weakref.finalize(params, _STEP_CACHES.pop, key, None)
    return cache
