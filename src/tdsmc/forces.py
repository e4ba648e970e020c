"""The external joint torques of eq. (25): viscous + Coulomb friction ``tau_F`` and the
sinusoidal disturbance ``tau_d`` (section 4), as compiled kernels.

They sit in the foundation because two plants use them: the compiled closed-form and tree
plants (:mod:`tdsmc.plant`, which re-exports :func:`friction` and :func:`disturbance`) and the
FARA AT2's MuJoCo plant (:mod:`tdsmc.robots.mujoco_plant`), which applies them once per engine
step. Nothing here knows a robot or a scenario: the coefficients come in as arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = ["disturbance", "friction"]


@njit
def _friction1(v, viscous, coulomb):
    """tau_F of one joint at velocity ``v``."""
    s = 0.0
    if v > 0.0:
        s = 1.0
    elif v < 0.0:
        s = -1.0
    return viscous * v + coulomb * s


@njit
def _disturbance_term(t, amp, omega, phase):
    return amp * math.sin(omega * t + phase)


@njit
def friction(qd, viscous, coulomb):
    """tau_F(qd) = viscous * qd + coulomb * sign(qd) (section 4), per joint."""
    n = qd.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = _friction1(qd[i], viscous[i], coulomb[i])
    return out


@njit
def disturbance(t, n_dof, d_joint, d_amp, d_omega, d_phase):
    """tau_d(t) = sum_k amp_k sin(omega_k t + phase_k) on joint ``d_joint[k]`` (section 4)."""
    out = np.zeros(n_dof)
    for k in range(d_joint.shape[0]):
        out[d_joint[k]] += _disturbance_term(t, d_amp[k], d_omega[k], d_phase[k])
    return out
