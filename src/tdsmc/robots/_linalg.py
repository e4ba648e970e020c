"""Small dense linear algebra for the IK's compiled kernels (:mod:`tdsmc.robots.ik`), written out
so that numba inlines them and nothing allocates: LU with partial pivoting and its solve,
a 3x3 solve, ``J J^T + mu^2 I`` and the smallest eigenvalue of a symmetric 3x3 matrix."""

from __future__ import annotations

import math

from .._jit import njit


@njit
def _lu(A, perm, m):
    """LU factorisation of ``A[:m, :m]`` in place (partial pivoting, row order in ``perm``).
    Returns the smallest pivot magnitude relative to the largest entry of ``A`` (0: singular)."""
    scale = 0.0
    for i in range(m):
        perm[i] = i
        for j in range(m):
            scale = max(scale, abs(A[i, j]))
    if scale == 0.0:
        return 0.0
    smallest = math.inf
    for c in range(m):
        piv = c
        for i in range(c + 1, m):
            if abs(A[i, c]) > abs(A[piv, c]):
                piv = i
        if A[piv, c] == 0.0:
            return 0.0
        if piv != c:
            for j in range(m):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            perm[c], perm[piv] = perm[piv], perm[c]
        smallest = min(smallest, abs(A[c, c]) / scale)
        inv = 1.0 / A[c, c]
        for i in range(c + 1, m):
            f = A[i, c] * inv
            A[i, c] = f
            if f != 0.0:
                for j in range(c + 1, m):
                    A[i, j] -= f * A[c, j]
    return smallest


@njit
def _lu_solve(A, perm, b, y, m):
    """``y = A^-1 b`` from :func:`_lu`'s factors (``b`` is not changed)."""
    for i in range(m):
        s = b[perm[i]]
        for j in range(i):
            s -= A[i, j] * y[j]
        y[i] = s
    for i in range(m - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, m):
            s -= A[i, j] * y[j]
        y[i] = s / A[i, i]


@njit
def _solve3(G, b, y):
    """``y = G^-1 b`` for a symmetric positive (semi-)definite 3 x 3 ``G`` (Cramer's rule);
    returns ``det G``."""
    c00 = G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]
    c01 = G[1, 2] * G[2, 0] - G[1, 0] * G[2, 2]
    c02 = G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]
    det = G[0, 0] * c00 + G[0, 1] * c01 + G[0, 2] * c02
    inv = 1.0 / det
    c11 = G[0, 0] * G[2, 2] - G[0, 2] * G[2, 0]
    c12 = G[0, 2] * G[1, 0] - G[0, 0] * G[1, 2]
    c22 = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
    b0, b1, b2 = b[0], b[1], b[2]
    y[0] = (c00 * b0 + c01 * b1 + c02 * b2) * inv
    y[1] = (c01 * b0 + c11 * b1 + c12 * b2) * inv
    y[2] = (c02 * b0 + c12 * b1 + c22 * b2) * inv
    return det


@njit
def _jjt(J, mu2, G):
    """``G = J J^T + mu2 I`` (3 x 3)."""
    n = J.shape[1]
    for a in range(3):
        for b in range(a, 3):
            s = 0.0
            for j in range(n):
                s += J[a, j] * J[b, j]
            G[a, b] = s + (mu2 if a == b else 0.0)
            G[b, a] = G[a, b]


@njit
def _sym3_min_eig(G):
    """Smallest eigenvalue of a symmetric 3 x 3 matrix (trigonometric solution of the
    characteristic cubic; absolute error of order eps * the largest eigenvalue)."""
    p1 = G[0, 1] * G[0, 1] + G[0, 2] * G[0, 2] + G[1, 2] * G[1, 2]
    tr = (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0
    if p1 == 0.0:
        return min(G[0, 0], min(G[1, 1], G[2, 2]))
    d0, d1, d2 = G[0, 0] - tr, G[1, 1] - tr, G[2, 2] - tr
    p = math.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1) / 6.0)
    # B = (G - tr I) / p; r = det(B) / 2
    b00, b11, b22 = d0 / p, d1 / p, d2 / p
    b01, b02, b12 = G[0, 1] / p, G[0, 2] / p, G[1, 2] / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
               + b02 * (b01 * b12 - b11 * b02))  # fmt: skip
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    return tr + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
