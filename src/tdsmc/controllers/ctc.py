"""Computed-torque reference controller (not in the paper): exact rigid-body model plus PD.

    tau = M(q) (qdd_d - Kp e - Kd e') + C(q, qd) qd + G(q)

Friction and disturbance stay unknown to it, as to every controller. The simulator hands it the
true model (scale 1), whatever the scenario's nominal-model uncertainty; it exists to exercise
the loop and as a yardstick.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .._jit import njit_inline
from .base import ControllerParams, PerJoint
from .common import apply_nominal_model
from .search import Float, SearchSpace

V_KP, V_KD = range(2)


class CTCParams(ControllerParams):
    """Computed torque: ``Kp`` (1/s^2) and ``Kd`` (1/s); default critically damped at 20 rad/s."""

    name: ClassVar[str] = "ctc"
    uses_model: ClassVar[bool] = True
    internals: ClassVar[tuple[str, ...]] = ()

    Kp: PerJoint = 400.0
    Kd: PerJoint = 40.0

    def pack(self, n_dof, sample_time, tau_max):
        return np.concatenate([self.vec("Kp", n_dof), self.vec("Kd", n_dof)])

    def state_size(self, n_dof):
        return 1


@njit_inline
def ctc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of computed torque."""
    n = q.shape[0]
    for i in range(n):
        x_eq = p[V_KP * n + i] * (q[i] - q_ref[i]) + p[V_KD * n + i] * (qd[i] - qd_ref[i])
        tau_out[i] = qdd_ref[i] - x_eq  # (v = 0)
    apply_nominal_model(M0, h0, tau_out)
    state[0] += 1.0


CTCParams.kernel = staticmethod(ctc_kernel)


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): positive PD gains (1/s^2, 1/s)
SEARCH_SPACE = SearchSpace(
    dims=(Float("Kp", 10.0, 10000.0, log=True), Float("Kd", 1.0, 200.0, log=True))
)
CTCParams.search_space = SEARCH_SPACE
