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

from typing import Annotated, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .common import as_joint_vector

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
#: a gain that is either one number for every joint or one per joint
PerJoint = PositiveFloat | tuple[PositiveFloat, ...]


class ControllerError(ValueError):
    """Invalid controller parameters; the message names the field, the value and the condition."""


def format_validation_error(model: str, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(model)"
        if e["type"] == "extra_forbidden":
            lines.append(f"{model}.{loc}: unknown parameter")
        else:
            lines.append(f"{model}.{loc}: got {e.get('input')!r}; expected {e['msg']}")
    return "\n".join(lines)


class ControllerParams(BaseModel):
    """Base of every controller's parameters: frozen, unknown keys rejected, finite numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: name used by the CLI and :func:`tdsmc.simulate`
    name: ClassVar[str] = ""
    #: the kernel's index in the simulator's dispatch
    kernel_id: ClassVar[int] = -1
    #: True when the law uses the nominal model (J0, V0, G0)
    uses_model: ClassVar[bool] = False
    #: names of the per-joint internal signals the kernel writes, in order
    internals: ClassVar[tuple[str, ...]] = ()

    def __init__(self, **data):
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ControllerError(format_validation_error(type(self).__name__, err)) from None

    # -- to be provided by subclasses --------------------------------------------------------
    def pack(self, n_dof: int, sample_time: float, tau_max) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def state_size(self, n_dof: int) -> int:  # pragma: no cover
        raise NotImplementedError

    @staticmethod
    def kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):  # noqa: D401
        raise NotImplementedError  # pragma: no cover

    # -- shared helpers ------------------------------------------------------------------------
    def vec(self, field: str, n_dof: int) -> np.ndarray:
        return as_joint_vector(getattr(self, field), n_dof, f"{type(self).__name__}.{field}")

    def init(self, n_dof: int) -> np.ndarray:
        """A fresh controller state (all zeros: no history, gamma = 0, integrators empty)."""
        return np.zeros(self.state_size(n_dof))

    def step(self, state, t, q, qd, ref, *, sample_time=1e-3, tau_max=None, M0=None, h0=None):
        """One control sample from plain Python: ``(tau_cmd, new_state)``.

        ``ref = (q_ref, qd_ref, qdd_ref)``. ``tau_max`` (needed by laws that know their
        actuator limits) defaults to no limit. ``M0, h0`` are the nominal model terms for
        model-based laws. The input ``state`` is not modified. For a hard real-time loop, use
        :meth:`make_step` which packs the parameters once.
        """
        q = np.asarray(q, dtype=np.float64)
        n = q.shape[0]
        fn = self.make_step(n, sample_time=sample_time, tau_max=tau_max)
        return fn(state, t, q, qd, ref, M0=M0, h0=h0)

    def make_step(self, n_dof: int, *, sample_time=1e-3, tau_max=None):
        """Return ``step(state, t, q, qd, ref, M0=None, h0=None) -> (tau_cmd, new_state)``.

        The parameters are packed once; each call runs the compiled kernel.
        """
        if tau_max is None:
            tau_max = np.full(n_dof, np.inf)
        p = self.pack(n_dof, sample_time, tau_max)
        kernel = type(self).kernel
        n_int = len(self.internals)
        zeros_M = np.zeros((n_dof, n_dof))
        zeros_h = np.zeros(n_dof)
        if self.uses_model:
            needs = True
        else:
            needs = False

        def step(state, t, q, qd, ref, M0=None, h0=None):
            if needs and (M0 is None or h0 is None):
                raise ValueError(f"{self.name}: model-based law needs M0 and h0")
            new_state = np.array(state, dtype=np.float64, copy=True)
            tau = np.empty(n_dof)
            internals = np.empty((max(n_int, 1), n_dof))
            q_ref, qd_ref, qdd_ref = ref
            kernel(
                p,
                new_state,
                float(t),
                np.asarray(q, dtype=np.float64),
                np.asarray(qd, dtype=np.float64),
                np.asarray(q_ref, dtype=np.float64),
                np.asarray(qd_ref, dtype=np.float64),
                np.asarray(qdd_ref, dtype=np.float64),
                zeros_M if M0 is None else np.asarray(M0, dtype=np.float64),
                zeros_h if h0 is None else np.asarray(h0, dtype=np.float64),
                tau,
                internals,
            )
            return tau, new_state

        step.packed_params = p
        return step

    def table(self) -> dict[str, object]:
        """Parameters as a flat dict (for the report's Table 1 and metadata)."""
        return self.model_dump(mode="json")
