"""The simulated plant: the paper's eq. (25) with friction and disturbance, integrated by RK4.

    M(q) qdd + C(q, qd) qd + G(q) + tau_F(qd) = tau_applied - tau_d(t)          (eq. 25)

``tau_F = viscous * qd + coulomb * sign(qd)`` per joint (section 4) and ``tau_d`` a sum of
sinusoids ``amplitude * sin(omega t + phase)`` on given joints (section 4's disturbance is of
this form). The torque is held constant over a control period (zero-order hold) and the plant
advances by fixed-step classical RK4 substeps; no adaptive solver ever sees the controller.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit
from .robots import fara_at2 as _fara


@njit
def friction(qd, viscous, coulomb):
    """tau_F(qd) = viscous * qd + coulomb * sign(qd) (section 4), per joint."""
    n = qd.shape[0]
    out = np.empty(n)
    for i in range(n):
        s = 0.0
        if qd[i] > 0.0:
            s = 1.0
        elif qd[i] < 0.0:
            s = -1.0
        out[i] = viscous[i] * qd[i] + coulomb[i] * s
    return out


@njit
def disturbance(t, n_dof, d_joint, d_amp, d_omega, d_phase):
    """tau_d(t) = sum_k amp_k sin(omega_k t + phase_k) on joint ``d_joint[k]`` (section 4)."""
    out = np.zeros(n_dof)
    for k in range(d_joint.shape[0]):
        out[d_joint[k]] += d_amp[k] * math.sin(d_omega[k] * t + d_phase[k])
    return out


@njit
def plant_accel(t, q, qd, tau_applied, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase):
    """qdd of eq. (25) for the closed-form FARA AT2, with friction and disturbance."""
    rhs = (
        tau_applied
        - disturbance(t, q.shape[0], d_joint, d_amp, d_omega, d_phase)
        - friction(qd, viscous, coulomb)
        - _fara.bias(q, qd, rp)
    )
    return _fara.solve_mass(_fara.mass_matrix(q, rp), rhs)


@njit
def rk4_step(t, q, qd, tau_applied, h, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase):
    """One classical RK4 step of length ``h`` of eq. (25) with ``tau_applied`` held constant."""
    k1q = qd
    k1v = plant_accel(t, q, qd, tau_applied, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase)
    q2 = q + 0.5 * h * k1q
    v2 = qd + 0.5 * h * k1v
    k2v = plant_accel(
        t + 0.5 * h, q2, v2, tau_applied, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase
    )
    q3 = q + 0.5 * h * v2
    v3 = qd + 0.5 * h * k2v
    k3v = plant_accel(
        t + 0.5 * h, q3, v3, tau_applied, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase
    )
    q4 = q + h * v3
    v4 = qd + h * k3v
    k4v = plant_accel(
        t + h, q4, v4, tau_applied, rp, viscous, coulomb, d_joint, d_amp, d_omega, d_phase
    )
    q_new = q + (h / 6.0) * (k1q + 2.0 * v2 + 2.0 * v3 + v4)
    qd_new = qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q_new, qd_new
