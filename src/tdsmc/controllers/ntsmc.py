"""NTSMC baseline, eqs. (58)-(61) (the paper's ref. [45]), with the nominal model J0, V0, G0.

    s   = l(e) + H [e']^(z1/z2)                                   (58)
    l_i = (1 + e_i^2)^(z1/z2) arctan(e_i)                         (59)
    tau = J0 (qdd_d - M) + V0 qd + G0 - J0 (kappa1 sign(s) + kappa2 s)   (60)
    M_i = z2 / (H_i z1) (1 + e_i^2)^(z1/z2 - 1) [e'_i]^(2 - z1/z2) (1 + 2 z1 e_i arctan(e_i) / z2)  (61)

Powers of e' with odd numerator and denominator are real odd roots, i.e. signed powers
(ambiguity 14).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import model_validator

from .._jit import njit_inline
from .base import ControllerParams, PerJoint
from .common import apply_nominal_model, sgn, spow
from .search import Choice, Float, SearchSpace, odd_ratios

V_H, V_K1, V_K2 = range(3)


class NTSMCParams(ControllerParams):
    """NTSMC parameters; defaults are the paper's Table 1 (zeta1 = 7, zeta2 = 5)."""

    name: ClassVar[str] = "ntsmc"
    uses_model: ClassVar[bool] = True
    internals: ClassVar[tuple[str, ...]] = ("s",)

    H: PerJoint = 0.3
    kappa1: PerJoint = 14.0
    kappa2: PerJoint = 5.0
    zeta1: int = 7
    zeta2: int = 5

    @model_validator(mode="after")
    def _paper_conditions(self):
        errs = []
        for k in ("zeta1", "zeta2"):
            v = getattr(self, k)
            if v <= 0 or v % 2 == 0:
                errs.append(f"NTSMCParams.{k}: got {v!r}; expected a positive odd integer")
        if self.zeta2 > 0 and not 1.0 < self.zeta1 / self.zeta2 < 2.0:
            errs.append(
                f"NTSMCParams.zeta1/zeta2: got {self.zeta1}/{self.zeta2}; expected 1 < zeta1/zeta2 < 2"
            )
        if errs:
            raise ValueError("\n".join(errs))
        return self

    def pack(self, n_dof, sample_time, tau_max):
        vecs = [self.vec(f, n_dof) for f in ("H", "kappa1", "kappa2")]
        return np.concatenate(vecs + [np.array([self.zeta1 / self.zeta2])])

    def state_size(self, n_dof):
        return 1


@njit_inline
def ntsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_out, int_out):
    """One sample of NTSMC, eqs. (58)-(61). Internal written: s."""
    n = q.shape[0]
    rho = p[3 * n]  # zeta1 / zeta2
    for i in range(n):
        H = p[V_H * n + i]
        e = q[i] - q_ref[i]
        ed = qd[i] - qd_ref[i]
        at = math.atan(e)
        base = 1.0 + e * e
        s = base**rho * at + H * spow(ed, rho)
        x_eq = (base ** (rho - 1.0)) * spow(ed, 2.0 - rho) * (1.0 + 2.0 * rho * e * at) / (H * rho)
        v = p[V_K1 * n + i] * sgn(s) + p[V_K2 * n + i] * s
        tau_out[i] = qdd_ref[i] - x_eq - v  # J0 and h0 applied below (eq. 60)
        int_out[0, i] = s
    apply_nominal_model(M0, h0, tau_out)
    state[0] += 1.0


NTSMCParams.kernel = staticmethod(ntsmc_kernel)


def _ntsmc_fields(values):
    """A point of the search space -> fields: the odd ratio ``"p/q"`` -> ``zeta1 = p``,
    ``zeta2 = q``."""
    p, q = (int(x) for x in values["zeta1/zeta2"].split("/"))
    return {"H": values["H"], "kappa1": values["kappa1"], "kappa2": values["kappa2"],
            "zeta1": p, "zeta2": q}  # fmt: skip


# -- search space of ``tdsmc tune`` (tdsmc.controllers.search): the paper's conditions (H, kappa1,
# kappa2 > 0; zeta1, zeta2 positive odd with 1 < zeta1/zeta2 < 2) hold by construction: the ratio
# is one of the odd ratios in (1, 2) with numerator <= 15 (Table 1's 7/5 among them).
SEARCH_SPACE = SearchSpace(
    dims=(
        Float("H", 0.03, 3.0, log=True),
        Float("kappa1", 0.5, 100.0, log=True),
        Float("kappa2", 0.5, 50.0, log=True),
        Choice("zeta1/zeta2", odd_ratios(1.0, 2.0)),
    ),
    derive=_ntsmc_fields,
)
NTSMCParams.search_space = SEARCH_SPACE
