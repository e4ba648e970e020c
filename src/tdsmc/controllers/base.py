"""Controller parameter objects and the plain-Python ``init`` / ``step`` interface.

Every controller is a pair: a frozen, validated parameter model (pydantic) and a compiled kernel
``kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, internals_out)`` that
reads the packed parameter vector ``p``, updates the explicit ``state`` array in place (TDE's
delayed torque and positions, the auxiliary state gamma, integrators) and writes the commanded
torque. ``M0, h0`` are the nominal model's inertia and bias (``V0 qd + G0``) at ``(q, qd)``; a
model-free law ignores them. The simulator calls the kernels from its compiled loop; users call
:meth:`ControllerParams.init` and :meth:`ControllerParams.step` from plain Python.
"""

from __future__ import annotations

import weakref
from typing import Annotated, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .common import as_joint_vector

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
#: a gain that is either one number for every joint or one per joint
PerJoint = PositiveFloat | Annotated[tuple[PositiveFloat, ...], Field(min_length=1)]


class ControllerError(ValueError):
    """Invalid controller parameters; the message names the field, the value and the condition."""


def format_validation_error(model: str, err: ValidationError) -> str:
    """One line per problem: ``<Model>.<field>: got <value>; expected <condition>``."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(model)"
        if e["type"] == "extra_forbidden":
            lines.append(f"{model}.{loc}: unknown parameter")
        elif e["type"] == "value_error" and not e["loc"]:
            # a model validator's own message (the paper's conditions), already of the form
            # "<Model>.<field>: got <value>; expected <condition>"
            lines.append(str(e["ctx"]["error"]))
        else:
            lines.append(f"{model}.{loc}: got {e.get('input')!r}; expected {e['msg']}")
    return "\n".join(lines)


class ControllerParams(BaseModel):
    """Base of every controller's parameters: frozen, unknown keys rejected, finite numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: name used by the CLI and :func:`tdsmc.simulate`
    name: ClassVar[str] = ""
    #: True when the law uses the nominal model (J0, V0, G0)
    uses_model: ClassVar[bool] = False
    #: which nominal terms the simulator passes when ``uses_model``: ``"full"`` (``M0 = J0``,
    #: ``h0 = V0 qd + G0``) or ``"gravity"`` (``M0 = 0``, ``h0 = G0``)
    model_terms: ClassVar[str] = "full"
    #: names of the per-joint internal signals the kernel writes, in order
    internals: ClassVar[tuple[str, ...]] = ()

    def __init__(self, **data):
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ControllerError(format_validation_error(type(self).__name__, err)) from None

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
        return np.zeros(self.state_size(n_dof))

    def step(self, state, t, q, qd, ref, *, sample_time=1e-3, tau_max=None, M0=None, h0=None):
        """One control sample from plain Python: ``(tau_cmd, new_state)``.

        ``ref = (q_ref, qd_ref, qdd_ref)``. ``tau_max`` (needed by laws that know their
        actuator limits) defaults to no limit. ``M0, h0`` are the nominal model terms for
        model-based laws. The input ``state`` is not modified. The function :meth:`make_step`
        returns is built once per (number of joints, ``sample_time``, ``tau_max``) and reused;
        calling it directly skips that lookup.
        """
        n = len(q)
        key = (n, float(sample_time),
               None if tau_max is None else np.asarray(tau_max, dtype=np.float64).tobytes())  # fmt: skip
        cache = _STEP_CACHES.get(id(self))
        if cache is None:
            cache = _step_cache(self)
        fn = cache.get(key)
        if fn is None:
            fn = self.make_step(n, sample_time=sample_time, tau_max=tau_max)
            if len(cache) >= _STEP_CACHE_SIZE:
                cache.clear()
            cache[key] = fn
        return fn(state, t, q, qd, ref, M0=M0, h0=h0)

    def make_step(self, n_dof: int, *, sample_time=1e-3, tau_max=None):
        """Return ``step(state, t, q, qd, ref, M0=None, h0=None) -> (tau_cmd, new_state)``.

        The parameters are packed once; each call copies ``state`` and runs the compiled
        kernel (a few microseconds, mostly the cost of calling compiled code from Python).
        """
        if tau_max is None:
            tau_max = np.full(n_dof, np.inf)
        p = self.pack(n_dof, sample_time, tau_max)
        kernel = type(self).kernel
        zeros_M = np.zeros((n_dof, n_dof))
        zeros_h = np.zeros(n_dof)
        # the kernel's internal signals: written at every call, never returned, so one scratch
        # array serves every call
        internals = np.empty((max(len(self.internals), 1), n_dof))
        needs = bool(self.uses_model)
        name = self.name
        f64 = np.float64
        asarray = np.asarray
        empty = np.empty

        def step(state, t, q, qd, ref, M0=None, h0=None):
            if M0 is None or h0 is None:
                if needs:
                    raise ValueError(f"{name}: model-based law needs M0 and h0")
                M0 = zeros_M if M0 is None else M0
                h0 = zeros_h if h0 is None else h0
            new_state = np.array(state, dtype=f64)
            tau = empty(n_dof)
            q_ref, qd_ref, qdd_ref = ref
            kernel(p, new_state, float(t), asarray(q, f64), asarray(qd, f64), asarray(q_ref, f64),
                   asarray(qd_ref, f64), asarray(qdd_ref, f64), asarray(M0, f64),
                   asarray(h0, f64), tau, internals)  # fmt: skip
            return tau, new_state

        step.packed_params = p
        return step

    def table(self) -> dict[str, object]:
        """Parameters as a flat dict (for the report's Table 1 and metadata)."""
        return self.model_dump(mode="json")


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
