"""The numbers of the paper's section 4 (the experiment), as plain data, and the sinusoid that
every path of tdsmc is made of.

One source for the two places that need them below the scenario: the scenario schema's
defaults (:class:`tdsmc.scenario.Scenario` ``()`` *is* section 4) and the FARA AT2's exported
URDF / MJCF (:mod:`tdsmc.robots.export`, whose joint ranges are the range section 4's task
needs). Nothing here imports anything of tdsmc.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "DISTURBANCE_TERMS",
    "DURATION_S",
    "ELBOW",
    "FRICTION_COULOMB",
    "FRICTION_VISCOUS",
    "MAX_ABS_QD_RAD_S",
    "PATH_AMPLITUDE_M",
    "PATH_OFFSET_M",
    "PATH_OMEGA_RAD_S",
    "PATH_PHASE_RAD",
    "Q_OFFSET_RAD",
    "SAMPLE_TIME_S",
    "TAU_MAX",
    "sinusoids",
]

#: Run length (s) and sampling time K (s): "20 s at 1 ms".
DURATION_S = 20.0
SAMPLE_TIME_S = 0.001

#: Tool-point path ``X_d = 0.43 + 0.02 sin t``, ``Y_d = 0.1 sin t``, ``Z_d = 0.26 + 0.1 cos 0.5t``,
#: written as ``offset + amplitude sin(omega t + phase)`` (the cosine as a sine with phase pi/2).
PATH_OFFSET_M = (0.43, 0.0, 0.26)
PATH_AMPLITUDE_M = (0.02, 0.1, 0.1)
PATH_OMEGA_RAD_S = (1.0, 1.0, 0.5)
PATH_PHASE_RAD = (0.0, 0.0, math.pi / 2)

#: The inverse-kinematics branch of the paper's path (continuous with q_d(0)).
ELBOW = -1

#: Friction ``tau_F = viscous qd + coulomb sign(qd)`` per joint.
FRICTION_VISCOUS = (2.0, 2.0, 2.0)
FRICTION_COULOMB = (0.01, 0.01, 0.01)

#: ``tau_d = [-2 sin 0.5t - 2 sin t, 2 sin 0.5t + 1.5 sin 0.75t, -1.5 sin 0.5t - 0.8 sin 0.25t]``
#: as ``(joint, amplitude, omega)`` terms, phase 0.
DISTURBANCE_TERMS = (
    (0, -2.0, 0.5),
    (0, -2.0, 1.0),
    (1, 2.0, 0.5),
    (1, 1.5, 0.75),
    (2, -1.5, 0.5),
    (2, -0.8, 0.25),
)

#: Symmetric torque limits ``|tau| <= tau_max`` (N·m): tau_min = [-35, -55, -30].
TAU_MAX = (35.0, 55.0, 30.0)

#: Initial offset ``q(0) - q_d(0)`` (rad); the arm starts at rest.
Q_OFFSET_RAD = (0.15, -0.08, 0.10)

#: The divergence bound on |qd| (rad/s) of the scenario's defaults (not the paper's: beyond it a
#: run counts as diverged; the exported URDF writes it as the joints' velocity limit).
MAX_ABS_QD_RAD_S = 1e4


def sinusoids(t, offset, amplitude, omega, phase):
    """``y_i = offset_i + amplitude_i sin(omega_i t + phase_i)`` and its first two time
    derivatives, each of shape ``t.shape + (m,)`` (m = the number of components): the Cartesian
    path of section 4 and every joint-space task are of this form."""
    tt = np.asarray(t, dtype=np.float64)
    off = np.asarray(offset, dtype=np.float64)
    amp = np.asarray(amplitude, dtype=np.float64)
    w = np.asarray(omega, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.float64)
    arg = tt[..., None] * w + ph
    s, c = np.sin(arg), np.cos(arg)
    return off + amp * s, amp * w * c, -amp * w * w * s
