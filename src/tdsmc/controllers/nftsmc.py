"""NFTSMC baseline, eqs. (62)-(64) (based on the paper's ref. [46]), with the nominal model.

    s   = e + K [e]^h1 + T [e']^h2                                (62)
    tau = J0 (qdd_d - P) + V0 qd + G0 - J0 (kappa1 sign(s) + kappa2 s)   (63)
    P_i = [e'_i]^(2 - h2) / (h2 T_i) (1 + K_i h1 |e_i|^(h1 - 1))  (64)

Eq. (64) as printed lacks the factor h1 that d/dt K[e]^h1 = K h1 |e|^(h1-1) e' brings
(ambiguity 10); ``p_form="printed"`` keeps the literal reading.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import model_validator

from .._jit import njit_inline
from .base import ControllerParams, PerJoint, PositiveFloat
from .common import apply_nominal_model, sgn, spow
from .search import Float, SearchSpace

V_K, V_T, V_K1, V_K2 = range(4)


class NFTSMCParams(ControllerParams):
    """NFTSMC parameters; defaults are the paper's Table 1."""

    name: ClassVar[str] = "nftsmc"
    uses_model: ClassVar[bool] = True
    internals: ClassVar[tuple[str, ...]] = ("s",)

    K: PerJoint = 5.0
    T: PerJoint = 0.3
    kappa1: PerJoint = 14.0
    kappa2: PerJoint = 5.0
    h1: PositiveFloat = 1.61
    h2: PositiveFloat = 1.4
    p_form: Literal["derived", "printed"] = "derived"

    @model_validator(mode="after")
    def _paper_conditions(self):
        errs = []
        if not 1.0 < self.h2 < 2.0:
            errs.append(f"NFTSMCParams.h2: got {self.h2!r}; expected 1 < h2 < 2")
        if not self.h1 > self.h2:
            errs.append(f"NFTSMCParams.h1: got {self.h1!r}; expected h1 > h2 = {self.h2!r}")
        if errs:
            raise ValueError("\n".join(errs))
        return self

    def pack(self, n_dof, sample_time, tau_max):
        vecs = [self.vec(f, n_dof) for f in ("K", "T", "kappa1", "kappa2")]
        factor = self.h1 if self.p_form == "derived" else 1.0
        return np.concatenate(vecs + [np.array([self.h1, self.h2, factor])])

    def state_size(self, n_dof):
        return 1


@njit_inline
def nftsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of NFTSMC, eqs. (62)-(64). Internal written: s."""
    n = q.shape[0]
    h1 = p[4 * n]
    h2 = p[4 * n + 1]
    factor = p[4 * n + 2]
    for i in range(n):
        Kg = p[V_K * n + i]
        T = p[V_T * n + i]
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        s = e + Kg * spow(e, h1) + T * spow(ed, h2)
        x_eq = spow(ed, 2.0 - h2) / (h2 * T) * (1.0 + Kg * factor * abs(e) ** (h1 - 1.0))
        v = p[V_K1 * n + i] * sgn(s) + p[V_K2 * n + i] * s
        tau_out[i] = qdd_ref[i] - x_eq - v  # J0 and h0 applied below (eq. 63)
        int_out[0, i] = s
    apply_nominal_model(M0, h0, tau_out)
    state[0] += 1.0


NFTSMCParams.kernel = staticmethod(nftsmc_kernel)


def _nftsmc_fields(values):
    """A point of the search space -> fields: ``h1 = h2 + (h1 - h2)`` with ``h1 - h2 > 0``."""
    out = {k: v for k, v in values.items() if k != "h1-h2"}
    out["h1"] = values["h2"] + values["h1-h2"]
    return out


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): the paper's conditions (K, T,
# kappa1, kappa2 > 0; 1 < h2 < 2; h1 > h2) hold by construction: h1 is sampled as h2 plus a
# positive difference (Table 1: h2 = 1.4, h1 - h2 = 0.21).
SEARCH_SPACE = SearchSpace(
    dims=(
        Float("K", 0.5, 50.0, log=True),
        Float("T", 0.03, 3.0, log=True),
        Float("kappa1", 0.5, 100.0, log=True),
        Float("kappa2", 0.5, 50.0, log=True),
        Float("h2", 1.05, 1.95),
        Float("h1-h2", 0.02, 1.0, log=True),
    ),
    derive=_nftsmc_fields,
    not_tuned="p_form (the reading of the paper's ambiguity 10)",
)
NFTSMCParams.search_space = SEARCH_SPACE
