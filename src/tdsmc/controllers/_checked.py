"""The checked real-time step: one compiled call that checks, runs a control law and saturates.

:func:`checked_step` is what the function :meth:`ControllerParams.make_step` returns calls. It
is compiled for one exact signature (C-contiguous float64 vectors, a C-contiguous float64
matrix ``M0``, a float ``t``), so an argument of any other type or layout never reaches compiled
code: numba's dispatcher refuses it with a ``TypeError``, and the Python side then converts or
rejects it with a message naming the argument. Inside, before any work, every length is
compared with the step's own and every input checked finite; the law's kernel then runs on a
copy of the state (the caller's state is never written), the commanded torque and the new state
are checked finite, and the torque is saturated (eq. 33) when the applied torque is asked for.

``p`` is the law's packed parameter vector followed by ``tau_max`` (n entries) and five numbers:
n_dof, the state's length, 1.0 when the law uses an inertia matrix ``M0`` (then it must be
symmetric positive definite, as an inertia is: a wrong sign or a transposed layout would
otherwise pass silently into the torque; 0.0 else), the number of internal signals and 1.0 to
return the applied torque (0.0 for the commanded one). ``tau`` (n) and ``new_state`` receive the
results; returned is 0 (ok), 1 (an input of the wrong length or not finite: nothing was
computed) or 2 (the law's output is not finite).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from .._specialise import source_tag, specialise

#: number of trailing entries of ``p`` after ``tau_max``
N_META = 5
OK, BAD_INPUT, BAD_OUTPUT = 0, 1, 2

_vec_in = types.Array(types.float64, 1, "C", readonly=True)
_mat_in = types.Array(types.float64, 2, "C", readonly=True)
_vec_out = types.Array(types.float64, 1, "C")
_SIGNATURE = types.int64(
    _vec_in, _vec_in, types.float64, _vec_in, _vec_in, _vec_in, _vec_in, _vec_in, _mat_in, _vec_in,
    _vec_out, _vec_out,
)  # fmt: skip


@numba.njit(inline="always")
def _is_inertia(M, n):
    """``M`` symmetric (to 1e-9 of its diagonal) and positive definite (a Cholesky
    factorisation succeeds), as an inertia matrix is."""
    for i in range(n):
        for j in range(i):
            if abs(M[i, j] - M[j, i]) > 1e-9 * (abs(M[i, i]) + abs(M[j, j])):
                return False
    L = np.empty((n, n))
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return True


@numba.njit(inline="always")
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


def _checked_step(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, new_state):
    """One checked sample; see the module docstring for ``p`` and the return value. The law is
    ``KERNEL``, bound per controller by :func:`checked_step_for`."""
    m = p.shape[0]
    n = int(p[m - 5])
    n_state = int(p[m - 4])
    n_int = int(p[m - 2])
    applied = p[m - 1] > 0.5
    o_tau_max = m - N_META - n
    # --- every length and every value, before any work
    if (
        state.shape[0] != n_state
        or q.shape[0] != n
        or qd.shape[0] != n
        or q_ref.shape[0] != n
        or qd_ref.shape[0] != n
        or qdd_ref.shape[0] != n
        or M0.shape[0] != n
        or M0.shape[1] != n
        or h0.shape[0] != n
        or tau.shape[0] != n
        or new_state.shape[0] != n_state
    ):
        return BAD_INPUT
    if not (
        math.isfinite(t)
        and _all_finite(state)
        and _all_finite(q)
        and _all_finite(qd)
        and _all_finite(q_ref)
        and _all_finite(qd_ref)
        and _all_finite(qdd_ref)
        and _all_finite(h0)
    ):
        return BAD_INPUT
    for i in range(n):
        for j in range(n):
            if not math.isfinite(M0[i, j]):
                return BAD_INPUT
    if p[m - 3] > 0.5 and not _is_inertia(M0, n):  # the law uses M0: it must be an inertia
        return BAD_INPUT
    # --- the law, on a copy of the state
    for i in range(n_state):
        new_state[i] = state[i]
    io = np.empty((n_int, n))
    KERNEL(p, new_state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)  # noqa: F821
    if not (_all_finite(tau) and _all_finite(new_state)):
        return BAD_OUTPUT
    # --- tau_SAT, eq. (33)
    if applied:
        for i in range(n):
            lim = p[o_tau_max + i]
            tau[i] = min(max(tau[i], -lim), lim)
    return OK


_CHECKED: dict = {}


def checked_step_for(kernel):
    """:func:`_checked_step` compiled for one controller kernel (eagerly, for the exact
    signature; cached on disk and kept for the process)."""
    fn = _CHECKED.get(kernel)
    if fn is None:
        compile_with = numba.njit(_SIGNATURE, cache=True, nogil=True, error_model="numpy")  # equivalent: the disk cache and the GIL change speed, not results  # pragma: no mutate
        fn = specialise(_checked_step, source_tag(kernel), compile_with, KERNEL=kernel)
        _CHECKED[kernel] = fn
    return fn
