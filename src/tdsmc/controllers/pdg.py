"""PD plus gravity compensation (not in the paper; the worked example of docs/extending.md).

    tau = Kp (q_d - q) + Kd (qd_d - qd) + G0(q)

``G0 = s_G G`` is the nominal gravity torque (the scenario's ``[uncertainty] gravity_scale``, as
for the model-based baselines). With the exact gravity, a constant reference and positive gains
the regulation error goes to zero (Takegaki and Arimoto, 1981); on a moving reference a PD law
lags, which is what the sliding-mode laws are for. Gains are in N·m/rad and N·m·s/rad.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .._jit import njit_inline
from .base import ControllerParams, PerJoint
from .search import Float, SearchSpace

# packed layout: Kp (n), Kd (n)
V_KP, V_KD = range(2)


class PDGParams(ControllerParams):
    """PD + gravity: ``Kp`` (N·m/rad) and ``Kd`` (N·m·s/rad), one number or one per joint."""

    name: ClassVar[str] = "pdg"
    uses_model: ClassVar[bool] = True
    model_terms: ClassVar[str] = "gravity"  # h0 = G0(q), M0 = 0
    internals: ClassVar[tuple[str, ...]] = ()

    Kp: PerJoint = 100.0
    Kd: PerJoint = 10.0

    def pack(self, n_dof, sample_time, tau_max):
        return np.concatenate([self.vec("Kp", n_dof), self.vec("Kd", n_dof)])

    def state_size(self, n_dof):
        return 1


@njit_inline
def pdg_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of PD + gravity; ``h0`` holds G0(q) (``model_terms = "gravity"``)."""
    n = q.shape[0]
    for i in range(n):
        tau_out[i] = (p[V_KP * n + i] * (q_ref[i] - q[i]) + p[V_KD * n + i] * (qd_ref[i] - qd[i])
                      + h0[i])  # fmt: skip
    state[0] += 1.0


PDGParams.kernel = staticmethod(pdg_kernel)


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): positive gains in N·m/rad and
# N·m·s/rad on the paper's robot (scaled per joint on others, tdsmc.gains.gain_scale)
SEARCH_SPACE = SearchSpace(
    dims=(Float("Kp", 5.0, 2000.0, log=True), Float("Kd", 0.5, 200.0, log=True))
)
PDGParams.search_space = SEARCH_SPACE
