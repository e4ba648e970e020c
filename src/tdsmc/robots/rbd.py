"""Compiled rigid-body dynamics of any serial (tree) arm: CRBA, RNEA and ABA in numba.

The model is plain arrays extracted once from a Pinocchio model (:func:`from_pinocchio`), held
by the frozen, picklable :class:`RBDModel`; :meth:`RBDModel.arrays` gives the tuple ``rb`` the
compiled functions take. Every compiled function writes into caller-provided arrays and a work
buffer from :func:`make_work`, and allocates nothing, so it can run inside a compiled closed
loop (160,000 forward-dynamics calls for a 20 s run at 1 kHz with 2 RK4 substeps).

Equations (the paper's eq. 25 without friction and disturbance)::

    M(q) qdd + C(q, qd) qd + G(q) = tau

with ``M`` including the joint armature on its diagonal (``M + diag(armature)``, as Pinocchio).

Compiled functions (``rb = model.arrays()``, ``work = make_work(model)``; every array float64
and C-contiguous, vectors of length ``n = model.n_dof``)::

    crba_into(rb, q, M_out, work)              M_out (n, n) <- M(q)   (full, symmetric)
    bias_into(rb, q, qd, h_out, work)          h_out (n,)   <- C(q, qd) qd + G(q)
    gravity_into(rb, q, g_out, work)           g_out (n,)   <- G(q)
    rnea_into(rb, q, qd, qdd, tau_out, work)   tau_out (n,) <- M qdd + C qd + G
    aba_into(rb, q, qd, tau, qdd_out, work)    qdd_out (n,) <- M^-1 (tau - C qd - G)  (ABA)
    fd_crba_into(rb, q, qd, tau, qdd_out, work)  the same qdd by CRBA + Cholesky + RNEA bias

They do no shape checks (compiled code must not raise): the caller checks shapes once at the
public boundary, e.g. with :func:`check_arrays` (the :class:`~tdsmc.robots.loader.Robot` facade
does). ``qdd_out`` may not alias ``tau``; the other outputs may not alias the inputs.

Conventions (Featherstone's, angular part first; they are internal, the results are joint-space):

* body ``i`` is moved by joint ``i`` (0-based); ``parent[i] < i`` (``-1``: the fixed base);
* ``rot[i]``, ``trans[i]``: the placement of joint ``i``'s frame in its parent's frame at
  ``q_i = 0`` (``x_parent = rot[i] @ x_child + trans[i]``, Pinocchio's ``jointPlacements``);
* joint ``i`` turns (``jtype[i] == REVOLUTE``) about, or slides (``PRISMATIC``) along, the unit
  vector ``axis[i]`` of its own frame; the joint motion follows the placement
  (Pinocchio's ``liMi = jointPlacement * M_joint(q)``);
* ``mass[i]``, ``lever[i] = mass * c`` (the first moment, ``c`` the centre of mass) and
  ``inertia[i]`` (3x3 rotational inertia about the *frame origin*, not the centre of mass), all in
  body ``i``'s frame;
* ``gravity``: the gravity acceleration vector in the base frame (``(0, 0, -9.81)``).

Implementation notes: spatial transforms are applied as a 3x3 rotation and a cross product,
never as 6x6 products; rigid inertias are kept as (m, m c, I); articulated inertias as 6x6
symmetric blocks transformed block-wise; the joint subspaces are applied as axis dot products.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit, njit_inline

#: ``jtype`` codes.
REVOLUTE = 0
PRISMATIC = 1

# columns of one body's row in the work buffer
_T = 0  # joint transform rotation (child -> parent), row-major 3x3
_P = 9  # joint transform translation (child origin in parent frame)
_V = 12  # spatial velocity (w, v)
_C = 18  # velocity-product acceleration c (ABA) / acceleration (RNEA)
_F = 24  # force / bias force pA
_IA = 30  # articulated inertia 6x6 (ABA) / composite inertia (m, h, I) (CRBA)
_U = 66  # U = IA S
_D = 72  # D = S^T U + armature
_UU = 73  # u = tau - S^T pA
_A = 74  # spatial acceleration (ABA pass 3)
#: Columns of the per-body part of the work buffer; :func:`make_work` appends ``n + 1`` more
#: for :func:`fd_crba_into` (M and the bias).
WORK_COLS = 80


@dataclass(frozen=True, eq=False)
class RBDModel:
    """Plain-array rigid-body model of a fixed-base tree of revolute/prismatic joints.

    See the module docstring for the meaning and frames of every field. Build it with
    :func:`from_pinocchio`; the arrays are copied and made read-only.
    """

    name: str
    joint_names: tuple[str, ...]
    parent: np.ndarray  # int64 (n,)
    jtype: np.ndarray  # int64 (n,)
    axis: np.ndarray  # (n, 3)
    rot: np.ndarray  # (n, 3, 3)
    trans: np.ndarray  # (n, 3)
    mass: np.ndarray  # (n,)
    lever: np.ndarray  # (n, 3) = mass * com
    inertia: np.ndarray  # (n, 3, 3) about the frame origin
    armature: np.ndarray  # (n,)
    gravity: np.ndarray  # (3,)

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        spec = {
            "parent": ((n,), np.int64),
            "jtype": ((n,), np.int64),
            "axis": ((n, 3), np.float64),
            "rot": ((n, 3, 3), np.float64),
            "trans": ((n, 3), np.float64),
            "mass": ((n,), np.float64),
            "lever": ((n, 3), np.float64),
            "inertia": ((n, 3, 3), np.float64),
            "armature": ((n,), np.float64),
            "gravity": ((3,), np.float64),
        }
        problems = []
        for field, (shape, dtype) in spec.items():
            a = np.array(getattr(self, field), dtype=dtype, order="C", copy=True)
            if a.shape != shape:
                problems.append(f"RBDModel.{field}: shape {a.shape}, expected {shape}")
                continue
            if dtype == np.float64 and not np.all(np.isfinite(a)):
                problems.append(f"RBDModel.{field}: non-finite values, expected finite numbers")
            a.flags.writeable = False
            object.__setattr__(self, field, a)
        if not problems:
            for i, p in enumerate(self.parent):
                if not -1 <= p < i:
                    problems.append(
                        f"RBDModel.parent[{i}] = {p}: expected -1 <= parent < {i} (a tree in "
                        "topological order)"
                    )
            for i, t in enumerate(self.jtype):
                if t not in (REVOLUTE, PRISMATIC):
                    problems.append(
                        f"RBDModel.jtype[{i}] = {t}: expected {REVOLUTE} or {PRISMATIC}"
                    )
            nrm = np.linalg.norm(self.axis, axis=1)
            for i in np.flatnonzero(np.abs(nrm - 1.0) > 1e-9):
                problems.append(f"RBDModel.axis[{i}] has norm {nrm[i]!r}: expected a unit vector")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def n_dof(self) -> int:
        """Number of joints (= bodies = generalized coordinates)."""
        return len(self.joint_names)

    def arrays(self) -> tuple:
        """``rb``: the tuple of arrays every compiled function takes first.

        ``(parent, jtype, axis, rot, trans, mass, lever, inertia, armature, gravity)``.
        """
        return (
            self.parent,
            self.jtype,
            self.axis,
            self.rot,
            self.trans,
            self.mass,
            self.lever,
            self.inertia,
            self.armature,
            self.gravity,
        )

    def replace(self, **changes) -> RBDModel:
        """A copy with some fields changed (validated again), e.g. scaled masses."""
        kw = {k: getattr(self, k) for k in self.__dataclass_fields__}
        kw.update(changes)
        return RBDModel(**kw)


def make_work(model: RBDModel) -> np.ndarray:
    """The work buffer of the compiled functions for ``model``: zeros, shape (n, WORK_COLS + n + 1)."""
    n = model.n_dof
    return np.zeros((n, WORK_COLS + n + 1))


def check_arrays(model: RBDModel, work: np.ndarray, *vectors: np.ndarray, matrix=None) -> None:
    """Raise ValueError unless ``work``, the vectors and ``matrix`` fit ``model``.

    The compiled functions index these arrays without checks; call this once where the arrays
    are created (not per call in a hot loop).
    """
    n = model.n_dof
    problems = []

    def check(name, a, shape):
        if not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.shape != shape:
            got = (a.dtype, a.shape) if isinstance(a, np.ndarray) else type(a).__name__
            problems.append(f"{name}: got {got}, expected a float64 array of shape {shape}")
        elif not a.flags.c_contiguous:
            problems.append(f"{name}: expected a C-contiguous array")

    check("work", work, (n, WORK_COLS + n + 1))
    for k, v in enumerate(vectors):
        check(f"vector argument {k}", v, (n,))
    if matrix is not None:
        check("matrix argument", matrix, (n, n))
    if problems:
        raise ValueError("; ".join(problems))


# --------------------------------------------------------------------- extraction from Pinocchio

_REVOLUTE_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_UNBOUNDED_AXES = {"JointModelRUBX": 0, "JointModelRUBY": 1, "JointModelRUBZ": 2}
_PRISMATIC_AXES = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
#: Pinocchio joint kinds :func:`from_pinocchio` accepts (revolute, continuous, prismatic).
SUPPORTED_PINOCCHIO_JOINTS = (
    tuple(_REVOLUTE_AXES)
    + ("JointModelRevoluteUnaligned",)
    + tuple(_UNBOUNDED_AXES)
    + ("JointModelRevoluteUnboundedUnaligned",)
    + tuple(_PRISMATIC_AXES)
    + ("JointModelPrismaticUnaligned",)
)


def joint_kind(joint) -> tuple[int, bool] | None:
    """``(jtype, continuous)`` of a Pinocchio joint model, or None if unsupported."""
    sn = joint.shortname()
    if sn in _REVOLUTE_AXES or sn == "JointModelRevoluteUnaligned":
        return REVOLUTE, False
    if sn in _UNBOUNDED_AXES or sn == "JointModelRevoluteUnboundedUnaligned":
        return REVOLUTE, True
    if sn in _PRISMATIC_AXES or sn == "JointModelPrismaticUnaligned":
        return PRISMATIC, False
    return None


def _joint_axes(pmodel) -> list[np.ndarray]:
    """Each joint's unit axis in its own frame: the joint's motion subspace ``S``, read as the
    body velocity Pinocchio computes for a unit joint rate (every other rate zero)."""
    import pinocchio as pin

    data = pmodel.createData()
    q0 = pin.neutral(pmodel)
    axes = []
    for i in range(1, pmodel.njoints):
        j = pmodel.joints[i]
        v = np.zeros(pmodel.nv)
        v[j.idx_v] = 1.0
        pin.forwardKinematics(pmodel, data, q0, v)
        m = data.v[i]
        lin, ang = np.array(m.linear), np.array(m.angular)
        axes.append(ang if joint_kind(j)[0] == REVOLUTE else lin)
    return axes


def from_pinocchio(pmodel, name: str | None = None) -> RBDModel:
    """Extract the plain-array model from a Pinocchio ``Model`` (reduce locked joints first).

    Every joint must be one of :data:`SUPPORTED_PINOCCHIO_JOINTS` (one velocity each); a
    ValueError lists the others.
    """
    parent, jtype, axis, rot, trans = [], [], [], [], []
    mass, lever, inertia, armature, names = [], [], [], [], []
    bad = [
        f"{pmodel.names[i]} ({pmodel.joints[i].shortname()})"
        for i in range(1, pmodel.njoints)
        if joint_kind(pmodel.joints[i]) is None
    ]
    if bad:
        raise ValueError(
            f"joints {', '.join(bad)}: unsupported joint type, expected revolute, continuous or "
            "prismatic (fixed joints are merged)"
        )
    axes = _joint_axes(pmodel)
    for i in range(1, pmodel.njoints):
        j = pmodel.joints[i]
        kind = joint_kind(j)
        t, _ = kind
        ax = axes[i - 1]
        names.append(pmodel.names[i])
        parent.append(pmodel.parents[i] - 1)
        jtype.append(t)
        axis.append(ax / np.linalg.norm(ax))
        M = pmodel.jointPlacements[i]
        rot.append(np.array(M.rotation))
        trans.append(np.array(M.translation))
        Y = pmodel.inertias[i]
        m = float(Y.mass)
        c = np.array(Y.lever)
        mass.append(m)
        lever.append(m * c)
        inertia.append(np.array(Y.inertia) + m * (c @ c * np.eye(3) - np.outer(c, c)))
        armature.append(float(pmodel.armature[j.idx_v]))
    return RBDModel(
        name=name if name is not None else pmodel.name,
        joint_names=tuple(names),
        parent=parent,
        jtype=jtype,
        axis=axis,
        rot=np.reshape(rot, (-1, 3, 3)),
        trans=np.reshape(trans, (-1, 3)),
        mass=mass,
        lever=np.reshape(lever, (-1, 3)),
        inertia=np.reshape(inertia, (-1, 3, 3)),
        armature=armature,
        gravity=np.array(pmodel.gravity.linear),
    )


# ------------------------------------------------------------------------ scalar 3-vector kernels


@njit
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit_inline
def _joint_transforms(rb, q, work):
    """Fill each body's joint transform (rotation child->parent, translation) into ``work``."""
    parent, jtype, axis, rot, trans = rb[0], rb[1], rb[2], rb[3], rb[4]
    n = parent.shape[0]
    for i in range(n):
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        if jtype[i] == REVOLUTE and ax == 0.0 and ay == 0.0 and az == 1.0:
            # about z: T = P Rz, 12 products instead of the 27 + Rodrigues below
            s = math.sin(q[i])
            c = math.cos(q[i])
            for a in range(3):
                p0 = rot[i, a, 0]
                p1 = rot[i, a, 1]
                work[i, _T + 3 * a] = c * p0 + s * p1
                work[i, _T + 3 * a + 1] = c * p1 - s * p0
                work[i, _T + 3 * a + 2] = rot[i, a, 2]
                work[i, _P + a] = trans[i, a]
        elif jtype[i] == REVOLUTE and ax == 0.0 and ay == 1.0 and az == 0.0:
            s = math.sin(q[i])
            c = math.cos(q[i])
            for a in range(3):
                p0 = rot[i, a, 0]
                p2 = rot[i, a, 2]
                work[i, _T + 3 * a] = c * p0 - s * p2
                work[i, _T + 3 * a + 1] = rot[i, a, 1]
                work[i, _T + 3 * a + 2] = s * p0 + c * p2
                work[i, _P + a] = trans[i, a]
        elif jtype[i] == REVOLUTE and ax == 1.0 and ay == 0.0 and az == 0.0:
            s = math.sin(q[i])
            c = math.cos(q[i])
            for a in range(3):
                p1 = rot[i, a, 1]
                p2 = rot[i, a, 2]
                work[i, _T + 3 * a] = rot[i, a, 0]
                work[i, _T + 3 * a + 1] = c * p1 + s * p2
                work[i, _T + 3 * a + 2] = c * p2 - s * p1
                work[i, _P + a] = trans[i, a]
        elif jtype[i] == REVOLUTE:
            s = math.sin(q[i])
            c = math.cos(q[i])
            t = 1.0 - c
            # Rodrigues: Rj = c I + s [a]x + t a a^T
            r00 = c + t * ax * ax
            r01 = t * ax * ay - s * az
            r02 = t * ax * az + s * ay
            r10 = t * ay * ax + s * az
            r11 = c + t * ay * ay
            r12 = t * ay * az - s * ax
            r20 = t * az * ax - s * ay
            r21 = t * az * ay + s * ax
            r22 = c + t * az * az
            for a in range(3):
                p0 = rot[i, a, 0]
                p1 = rot[i, a, 1]
                p2 = rot[i, a, 2]
                work[i, _T + 3 * a] = p0 * r00 + p1 * r10 + p2 * r20
                work[i, _T + 3 * a + 1] = p0 * r01 + p1 * r11 + p2 * r21
                work[i, _T + 3 * a + 2] = p0 * r02 + p1 * r12 + p2 * r22
                work[i, _P + a] = trans[i, a]
        else:
            d = q[i]
            for a in range(3):
                work[i, _T + 3 * a] = rot[i, a, 0]
                work[i, _T + 3 * a + 1] = rot[i, a, 1]
                work[i, _T + 3 * a + 2] = rot[i, a, 2]
                work[i, _P + a] = trans[i, a] + d * (
                    rot[i, a, 0] * ax + rot[i, a, 1] * ay + rot[i, a, 2] * az
                )


@njit_inline
def _motion_to_child(work, i, s, k, j):
    """``work[i, j:j+6] = X_i work[s, k:k+6]``: a motion vector from the parent's frame to the
    child's (``X_i`` from row ``i``'s transform ``T``, ``p``): ``w_c = T^T w_p``,
    ``v_c = T^T (v_p + w_p x p)``.
    """
    wx, wy, wz = work[s, k], work[s, k + 1], work[s, k + 2]
    cx, cy, cz = _cross(wx, wy, wz, work[i, _P], work[i, _P + 1], work[i, _P + 2])
    vx, vy, vz = work[s, k + 3] + cx, work[s, k + 4] + cy, work[s, k + 5] + cz
    for a in range(3):
        work[i, j + a] = work[i, _T + a] * wx + work[i, _T + 3 + a] * wy + work[i, _T + 6 + a] * wz
        work[i, j + 3 + a] = (
            work[i, _T + a] * vx + work[i, _T + 3 + a] * vy + work[i, _T + 6 + a] * vz
        )


@njit_inline
def _force_to_parent_add(work, i, k, d, j):
    """``work[d, j:j+6] += X_i^T work[i, k:k+6]``: a force from child ``i``'s frame to its
    parent's: ``f_p = T f_c``, ``n_p = T n_c + p x f_p``.
    """
    nx, ny, nz = work[i, k], work[i, k + 1], work[i, k + 2]
    fx, fy, fz = work[i, k + 3], work[i, k + 4], work[i, k + 5]
    t0, t1, t2 = work[i, _T], work[i, _T + 1], work[i, _T + 2]
    t3, t4, t5 = work[i, _T + 3], work[i, _T + 4], work[i, _T + 5]
    t6, t7, t8 = work[i, _T + 6], work[i, _T + 7], work[i, _T + 8]
    px = t0 * fx + t1 * fy + t2 * fz
    py = t3 * fx + t4 * fy + t5 * fz
    pz = t6 * fx + t7 * fy + t8 * fz
    cx, cy, cz = _cross(work[i, _P], work[i, _P + 1], work[i, _P + 2], px, py, pz)
    work[d, j] += t0 * nx + t1 * ny + t2 * nz + cx
    work[d, j + 1] += t3 * nx + t4 * ny + t5 * nz + cy
    work[d, j + 2] += t6 * nx + t7 * ny + t8 * nz + cz
    work[d, j + 3] += px
    work[d, j + 4] += py
    work[d, j + 5] += pz


@njit_inline
def _rigid_times(m, hx, hy, hz, I, i, wx, wy, wz, vx, vy, vz):
    """Spatial rigid inertia (m, h, ``I[i]`` about the origin) times the motion (w, v) -> force
    (n, f).

    ``n = I w + h x v``, ``f = m v - h x w``.
    """
    a, b, c = _cross(hx, hy, hz, vx, vy, vz)
    d, e, f = _cross(hx, hy, hz, wx, wy, wz)
    nx = I[i, 0, 0] * wx + I[i, 0, 1] * wy + I[i, 0, 2] * wz + a
    ny = I[i, 1, 0] * wx + I[i, 1, 1] * wy + I[i, 1, 2] * wz + b
    nz = I[i, 2, 0] * wx + I[i, 2, 1] * wy + I[i, 2, 2] * wz + c
    return nx, ny, nz, m * vx - d, m * vy - e, m * vz - f


@njit_inline
def _rnea(rb, q, qd, qdd, use_qd, use_qdd, tau_out, work):
    """Recursive Newton-Euler: ``tau_out = M qdd + C qd + G`` with qd / qdd taken as zero
    unless ``use_qd`` / ``use_qdd``."""
    parent, jtype, axis = rb[0], rb[1], rb[2]
    mass, lever, inertia, armature, grav = rb[5], rb[6], rb[7], rb[8], rb[9]
    n = parent.shape[0]
    _joint_transforms(rb, q, work)
    for i in range(n):
        p = parent[i]
        if p < 0:
            for a in range(3):
                work[i, _V + a] = 0.0
                work[i, _V + 3 + a] = 0.0
                work[i, _C + a] = 0.0
            # base acceleration -g (gravity as a fictitious upward acceleration), in child frame
            gx, gy, gz = -grav[0], -grav[1], -grav[2]
            for a in range(3):
                work[i, _C + 3 + a] = (
                    work[i, _T + a] * gx + work[i, _T + 3 + a] * gy + work[i, _T + 6 + a] * gz
                )
        else:
            _motion_to_child(work, i, p, _V, _V)
            _motion_to_child(work, i, p, _C, _C)
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        vd = qd[i] if use_qd else 0.0
        ad = qdd[i] if use_qdd else 0.0
        wx, wy, wz = work[i, _V], work[i, _V + 1], work[i, _V + 2]
        vx, vy, vz = work[i, _V + 3], work[i, _V + 4], work[i, _V + 5]
        if jtype[i] == REVOLUTE:
            # v ×m (S qd) with S qd = (a qd, 0): (w x a qd, v x a qd)
            c0, c1, c2 = _cross(wx, wy, wz, ax * vd, ay * vd, az * vd)
            c3, c4, c5 = _cross(vx, vy, vz, ax * vd, ay * vd, az * vd)
            work[i, _C] += c0 + ax * ad
            work[i, _C + 1] += c1 + ay * ad
            work[i, _C + 2] += c2 + az * ad
            work[i, _C + 3] += c3
            work[i, _C + 4] += c4
            work[i, _C + 5] += c5
            wx += ax * vd
            wy += ay * vd
            wz += az * vd
        else:
            c3, c4, c5 = _cross(wx, wy, wz, ax * vd, ay * vd, az * vd)
            work[i, _C + 3] += c3 + ax * ad
            work[i, _C + 4] += c4 + ay * ad
            work[i, _C + 5] += c5 + az * ad
            vx += ax * vd
            vy += ay * vd
            vz += az * vd
        work[i, _V], work[i, _V + 1], work[i, _V + 2] = wx, wy, wz
        work[i, _V + 3], work[i, _V + 4], work[i, _V + 5] = vx, vy, vz
        m = mass[i]
        hx, hy, hz = lever[i, 0], lever[i, 1], lever[i, 2]
        # f = I a + v ×f (I v)
        fa = _rigid_times(m, hx, hy, hz, inertia, i, work[i, _C], work[i, _C + 1], work[i, _C + 2], work[i, _C + 3], work[i, _C + 4],
                          work[i, _C + 5])  # fmt: skip
        iv = _rigid_times(m, hx, hy, hz, inertia, i, wx, wy, wz, vx, vy, vz)
        # (w, v) ×f (n, f) = (w x n + v x f, w x f)
        e0, e1, e2 = _cross(wx, wy, wz, iv[0], iv[1], iv[2])
        g0, g1, g2 = _cross(vx, vy, vz, iv[3], iv[4], iv[5])
        k0, k1, k2 = _cross(wx, wy, wz, iv[3], iv[4], iv[5])
        work[i, _F] = fa[0] + e0 + g0
        work[i, _F + 1] = fa[1] + e1 + g1
        work[i, _F + 2] = fa[2] + e2 + g2
        work[i, _F + 3] = fa[3] + k0
        work[i, _F + 4] = fa[4] + k1
        work[i, _F + 5] = fa[5] + k2
    for i in range(n - 1, -1, -1):
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        k = _F if jtype[i] == REVOLUTE else _F + 3
        t = ax * work[i, k] + ay * work[i, k + 1] + az * work[i, k + 2]
        if use_qdd:
            t += armature[i] * qdd[i]
        tau_out[i] = t
        p = parent[i]
        if p >= 0:
            _force_to_parent_add(work, i, _F, p, _F)


@njit
def rnea_into(rb, q, qd, qdd, tau_out, work):
    """Inverse dynamics ``tau_out = M(q) qdd + C(q, qd) qd + G(q)`` (RNEA, Pinocchio's rnea)."""
    _rnea(rb, q, qd, qdd, True, True, tau_out, work)


@njit
def bias_into(rb, q, qd, h_out, work):
    """``h_out = C(q, qd) qd + G(q)`` (RNEA with qdd = 0; Pinocchio's nonLinearEffects)."""
    _rnea(rb, q, qd, qd, True, False, h_out, work)


@njit
def gravity_into(rb, q, g_out, work):
    """``g_out = G(q)`` (RNEA with qd = qdd = 0; Pinocchio's computeGeneralizedGravity)."""
    _rnea(rb, q, q, q, False, False, g_out, work)


# ---------------------------------------------------------------------------------------- CRBA


@njit
def _sym3_rotate(T, A):
    """``T A T^T`` for symmetric A given as (a00, a01, a02, a11, a12, a22); T row-major 9-tuple."""
    a00, a01, a02, a11, a12, a22 = A
    # B = T A (3x3)
    b00 = T[0] * a00 + T[1] * a01 + T[2] * a02
    b01 = T[0] * a01 + T[1] * a11 + T[2] * a12
    b02 = T[0] * a02 + T[1] * a12 + T[2] * a22
    b10 = T[3] * a00 + T[4] * a01 + T[5] * a02
    b11 = T[3] * a01 + T[4] * a11 + T[5] * a12
    b12 = T[3] * a02 + T[4] * a12 + T[5] * a22
    b20 = T[6] * a00 + T[7] * a01 + T[8] * a02
    b21 = T[6] * a01 + T[7] * a11 + T[8] * a12
    b22 = T[6] * a02 + T[7] * a12 + T[8] * a22
    # C = B T^T (symmetric)
    c00 = b00 * T[0] + b01 * T[1] + b02 * T[2]
    c01 = b00 * T[3] + b01 * T[4] + b02 * T[5]
    c02 = b00 * T[6] + b01 * T[7] + b02 * T[8]
    c11 = b10 * T[3] + b11 * T[4] + b12 * T[5]
    c12 = b10 * T[6] + b11 * T[7] + b12 * T[8]
    c22 = b20 * T[6] + b21 * T[7] + b22 * T[8]
    return c00, c01, c02, c11, c12, c22


@njit_inline
def _composite_to_parent_add(work, i, d):
    """Add the composite rigid inertia (m, h, I) of row ``i`` (child frame) to row ``d`` (parent).

    ``h' = T h + m p``; ``I' = T I T^T - (p h'^T + h' p^T) + 2 (h'.p) 1 ... `` written out with
    ``hr = T h``: ``I' = Ir - [hr]x[p]x - [p]x[hr]x - m [p]x[p]x``.
    """
    T = (work[i, _T], work[i, _T + 1], work[i, _T + 2], work[i, _T + 3], work[i, _T + 4], work[i, _T + 5], work[i, _T + 6], work[i, _T + 7],
         work[i, _T + 8])  # fmt: skip
    px, py, pz = work[i, _P], work[i, _P + 1], work[i, _P + 2]
    m = work[i, _IA]
    h0, h1, h2 = work[i, _IA + 1], work[i, _IA + 2], work[i, _IA + 3]
    hx = T[0] * h0 + T[1] * h1 + T[2] * h2
    hy = T[3] * h0 + T[4] * h1 + T[5] * h2
    hz = T[6] * h0 + T[7] * h1 + T[8] * h2
    r00, r01, r02, r11, r12, r22 = _sym3_rotate(
        T,
        (
            work[i, _IA + 4],
            work[i, _IA + 5],
            work[i, _IA + 6],
            work[i, _IA + 7],
            work[i, _IA + 8],
            work[i, _IA + 9],
        ),
    )
    # -[h]x[p]x - [p]x[h]x = 2 (h.p) 1 - (p h^T + h p^T);  -m [p]x[p]x = m ((p.p) 1 - p p^T)
    hp = hx * px + hy * py + hz * pz
    pp = px * px + py * py + pz * pz
    work[d, _IA] += m
    work[d, _IA + 1] += hx + m * px
    work[d, _IA + 2] += hy + m * py
    work[d, _IA + 3] += hz + m * pz
    work[d, _IA + 4] += r00 + 2.0 * hp - 2.0 * px * hx + m * (pp - px * px)
    work[d, _IA + 5] += r01 - (px * hy + hx * py) - m * px * py
    work[d, _IA + 6] += r02 - (px * hz + hx * pz) - m * px * pz
    work[d, _IA + 7] += r11 + 2.0 * hp - 2.0 * py * hy + m * (pp - py * py)
    work[d, _IA + 8] += r12 - (py * hz + hy * pz) - m * py * pz
    work[d, _IA + 9] += r22 + 2.0 * hp - 2.0 * pz * hz + m * (pp - pz * pz)


@njit_inline
def _crba(rb, q, M_out, ldm, work):
    """CRBA into ``M_out[0:n, 0:n]`` (``ldm`` unused; kept for a work-resident M)."""
    parent, jtype, axis = rb[0], rb[1], rb[2]
    mass, lever, inertia, armature = rb[5], rb[6], rb[7], rb[8]
    n = parent.shape[0]
    _joint_transforms(rb, q, work)
    for i in range(n):
        work[i, _IA] = mass[i]
        work[i, _IA + 1] = lever[i, 0]
        work[i, _IA + 2] = lever[i, 1]
        work[i, _IA + 3] = lever[i, 2]
        work[i, _IA + 4] = inertia[i, 0, 0]
        work[i, _IA + 5] = inertia[i, 0, 1]
        work[i, _IA + 6] = inertia[i, 0, 2]
        work[i, _IA + 7] = inertia[i, 1, 1]
        work[i, _IA + 8] = inertia[i, 1, 2]
        work[i, _IA + 9] = inertia[i, 2, 2]
    for i in range(n - 1, -1, -1):
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        m = work[i, _IA]
        hx, hy, hz = work[i, _IA + 1], work[i, _IA + 2], work[i, _IA + 3]
        i00, i01, i02 = work[i, _IA + 4], work[i, _IA + 5], work[i, _IA + 6]
        i11, i12, i22 = work[i, _IA + 7], work[i, _IA + 8], work[i, _IA + 9]
        # F = Ic S into work[i, _F:_F+6]
        if jtype[i] == REVOLUTE:
            work[i, _F] = i00 * ax + i01 * ay + i02 * az
            work[i, _F + 1] = i01 * ax + i11 * ay + i12 * az
            work[i, _F + 2] = i02 * ax + i12 * ay + i22 * az
            f0, f1, f2 = _cross(hx, hy, hz, ax, ay, az)
            work[i, _F + 3] = -f0
            work[i, _F + 4] = -f1
            work[i, _F + 5] = -f2
        else:
            f0, f1, f2 = _cross(hx, hy, hz, ax, ay, az)
            work[i, _F] = f0
            work[i, _F + 1] = f1
            work[i, _F + 2] = f2
            work[i, _F + 3] = m * ax
            work[i, _F + 4] = m * ay
            work[i, _F + 5] = m * az
        k = _F if jtype[i] == REVOLUTE else _F + 3
        M_out[i, i] = ax * work[i, k] + ay * work[i, k + 1] + az * work[i, k + 2] + armature[i]
        # walk up the chain carrying F in the _U slot
        for a in range(6):
            work[i, _U + a] = work[i, _F + a]
        j = i
        while parent[j] >= 0:
            p = parent[j]
            for a in range(6):
                work[p, _UU + 1 + a] = 0.0  # scratch: _UU+1 .. _UU+6 (inside the _A slot)
            _force_to_parent_add(work, j, _U, p, _UU + 1)
            for a in range(6):
                work[p, _U + a] = work[p, _UU + 1 + a]
            j = p
            bx, by, bz = axis[j, 0], axis[j, 1], axis[j, 2]
            k = _U if jtype[j] == REVOLUTE else _U + 3
            v = bx * work[p, k] + by * work[p, k + 1] + bz * work[p, k + 2]
            M_out[i, j] = v
            M_out[j, i] = v
        if parent[i] >= 0:
            _composite_to_parent_add(work, i, parent[i])
    # non-ancestor pairs are zero
    for i in range(n):
        for j in range(i):
            # j < i: j is an ancestor of i or not
            a = i
            while a > j:
                a = parent[a]
            if a != j:
                M_out[i, j] = 0.0
                M_out[j, i] = 0.0


@njit
def crba_into(rb, q, M_out, work):
    """``M_out = M(q)`` (composite rigid body algorithm, Pinocchio's crba, both triangles)."""
    _crba(rb, q, M_out, 0, work)


# ----------------------------------------------------------------------------------------- ABA


@njit_inline
def _aba_rotate_shift_add(work, i, d):
    """``dst += X^T src X`` for a symmetric 6x6 spatial inertia ``src`` (angular-first blocks).

    ``src`` is row ``i`` (also the transform), ``dst`` row ``d``; the 6x6 is at ``_IA``
    row-major. Blocks
    ``[[A, B], [B^T, C]]``. Rotate (``A_r = T A T^T`` etc.), then shift by ``p``:
    ``C' = C_r``, ``B' = B_r + [p]x C_r``, ``A' = A_r - B_r [p]x + [p]x B_r^T - [p]x C_r [p]x``.
    Only the upper triangle of the 6x6 is read and written (``r <= c``; the lower one is
    never used).
    """
    T = (work[i, _T], work[i, _T + 1], work[i, _T + 2], work[i, _T + 3], work[i, _T + 4], work[i, _T + 5], work[i, _T + 6], work[i, _T + 7],
         work[i, _T + 8])  # fmt: skip
    px, py, pz = work[i, _P], work[i, _P + 1], work[i, _P + 2]
    o = _IA
    Ar = _sym3_rotate(
        T,
        (
            work[i, o],
            work[i, o + 1],
            work[i, o + 2],
            work[i, o + 7],
            work[i, o + 8],
            work[i, o + 14],
        ),
    )
    Cr = _sym3_rotate(
        T,
        (
            work[i, o + 21],
            work[i, o + 22],
            work[i, o + 23],
            work[i, o + 28],
            work[i, o + 29],
            work[i, o + 35],
        ),
    )
    # B (general 3x3) at rows 0-2, cols 3-5: Br = T B T^T
    b = (work[i, o + 3], work[i, o + 4], work[i, o + 5], work[i, o + 9], work[i, o + 10], work[i, o + 11], work[i, o + 15],
         work[i, o + 16], work[i, o + 17])  # fmt: skip
    t0 = (T[0] * b[0] + T[1] * b[3] + T[2] * b[6], T[0] * b[1] + T[1] * b[4] + T[2] * b[7],
          T[0] * b[2] + T[1] * b[5] + T[2] * b[8])  # fmt: skip
    t1 = (T[3] * b[0] + T[4] * b[3] + T[5] * b[6], T[3] * b[1] + T[4] * b[4] + T[5] * b[7],
          T[3] * b[2] + T[4] * b[5] + T[5] * b[8])  # fmt: skip
    t2 = (T[6] * b[0] + T[7] * b[3] + T[8] * b[6], T[6] * b[1] + T[7] * b[4] + T[8] * b[7],
          T[6] * b[2] + T[7] * b[5] + T[8] * b[8])  # fmt: skip
    B00 = t0[0] * T[0] + t0[1] * T[1] + t0[2] * T[2]
    B01 = t0[0] * T[3] + t0[1] * T[4] + t0[2] * T[5]
    B02 = t0[0] * T[6] + t0[1] * T[7] + t0[2] * T[8]
    B10 = t1[0] * T[0] + t1[1] * T[1] + t1[2] * T[2]
    B11 = t1[0] * T[3] + t1[1] * T[4] + t1[2] * T[5]
    B12 = t1[0] * T[6] + t1[1] * T[7] + t1[2] * T[8]
    B20 = t2[0] * T[0] + t2[1] * T[1] + t2[2] * T[2]
    B21 = t2[0] * T[3] + t2[1] * T[4] + t2[2] * T[5]
    B22 = t2[0] * T[6] + t2[1] * T[7] + t2[2] * T[8]
    c00, c01, c02, c11, c12, c22 = Cr
    # [p]x C (3x3): rows of [p]x are (0,-pz,py), (pz,0,-px), (-py,px,0)
    pc00 = -pz * c01 + py * c02
    pc01 = -pz * c11 + py * c12
    pc02 = -pz * c12 + py * c22
    pc10 = pz * c00 - px * c02
    pc11 = pz * c01 - px * c12
    pc12 = pz * c02 - px * c22
    pc20 = -py * c00 + px * c01
    pc21 = -py * c01 + px * c11
    pc22 = -py * c02 + px * c12
    # B' = Br + [p]x C
    N00, N01, N02 = B00 + pc00, B01 + pc01, B02 + pc02
    N10, N11, N12 = B10 + pc10, B11 + pc11, B12 + pc12
    N20, N21, N22 = B20 + pc20, B21 + pc21, B22 + pc22
    # A' = Ar - Br [p]x + [p]x Br^T - [p]x C [p]x
    #    = Ar + S + S^T - [p]x C [p]x with S = [p]x Br^T  (since -Br [p]x = ([p]x Br^T)^T)
    # ([p]x C [p]x)^T = [p]x C [p]x (symmetric, [p]x^T = -[p]x appears twice)
    # [p]x Br^T:
    s00 = -pz * B01 + py * B02
    s01 = -pz * B11 + py * B12
    s02 = -pz * B21 + py * B22
    s10 = pz * B00 - px * B02
    s11 = pz * B10 - px * B12
    s12 = pz * B20 - px * B22
    s20 = -py * B00 + px * B01
    s21 = -py * B10 + px * B11
    s22 = -py * B20 + px * B21
    # K = ([p]x C) [p]x: row r of pc times columns of [p]x: col0 = (0, pz, -py),
    # col1 = (-pz, 0, px), col2 = (py, -px, 0)
    k00 = pc01 * pz - pc02 * py
    k01 = -pc00 * pz + pc02 * px
    k02 = pc00 * py - pc01 * px
    k11 = -pc10 * pz + pc12 * px
    k12 = pc10 * py - pc11 * px
    k22 = pc20 * py - pc21 * px
    a00, a01, a02, a11, a12, a22 = Ar
    A00 = a00 + 2.0 * s00 - k00
    A01 = a01 + s01 + s10 - k01
    A02 = a02 + s02 + s20 - k02
    A11 = a11 + 2.0 * s11 - k11
    A12 = a12 + s12 + s21 - k12
    A22 = a22 + 2.0 * s22 - k22
    work[d, o] += A00
    work[d, o + 1] += A01
    work[d, o + 2] += A02
    work[d, o + 7] += A11
    work[d, o + 8] += A12
    work[d, o + 14] += A22
    work[d, o + 3] += N00
    work[d, o + 4] += N01
    work[d, o + 5] += N02
    work[d, o + 9] += N10
    work[d, o + 10] += N11
    work[d, o + 11] += N12
    work[d, o + 15] += N20
    work[d, o + 16] += N21
    work[d, o + 17] += N22
    work[d, o + 21] += c00
    work[d, o + 22] += c01
    work[d, o + 23] += c02
    work[d, o + 28] += c11
    work[d, o + 29] += c12
    work[d, o + 35] += c22


@njit
def _ut(r, c):
    """Column of entry (r, c) of the symmetric 6x6 at ``_IA`` kept as its upper triangle."""
    if r <= c:
        return _IA + 6 * r + c
    return _IA + 6 * c + r


@njit
def aba_into(rb, q, qd, tau, qdd_out, work):
    """``qdd_out = M(q)^-1 (tau - C(q, qd) qd - G(q))`` (articulated body algorithm, Pinocchio's
    aba). ``qdd_out`` must not alias ``tau``."""
    parent, jtype, axis = rb[0], rb[1], rb[2]
    mass, lever, inertia, armature, grav = rb[5], rb[6], rb[7], rb[8], rb[9]
    n = parent.shape[0]
    _joint_transforms(rb, q, work)
    o = _IA
    # pass 1: velocities, velocity-product accelerations c, rigid inertias, bias forces
    for i in range(n):
        p = parent[i]
        if p < 0:
            for a in range(6):
                work[i, _V + a] = 0.0
        else:
            _motion_to_child(work, i, p, _V, _V)
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        vd = qd[i]
        wx, wy, wz = work[i, _V], work[i, _V + 1], work[i, _V + 2]
        vx, vy, vz = work[i, _V + 3], work[i, _V + 4], work[i, _V + 5]
        if jtype[i] == REVOLUTE:
            c0, c1, c2 = _cross(wx, wy, wz, ax * vd, ay * vd, az * vd)
            c3, c4, c5 = _cross(vx, vy, vz, ax * vd, ay * vd, az * vd)
            wx += ax * vd
            wy += ay * vd
            wz += az * vd
        else:
            c0, c1, c2 = 0.0, 0.0, 0.0
            c3, c4, c5 = _cross(wx, wy, wz, ax * vd, ay * vd, az * vd)
            vx += ax * vd
            vy += ay * vd
            vz += az * vd
        work[i, _V], work[i, _V + 1], work[i, _V + 2] = wx, wy, wz
        work[i, _V + 3], work[i, _V + 4], work[i, _V + 5] = vx, vy, vz
        work[i, _C], work[i, _C + 1], work[i, _C + 2] = c0, c1, c2
        work[i, _C + 3], work[i, _C + 4], work[i, _C + 5] = c3, c4, c5
        m = mass[i]
        hx, hy, hz = lever[i, 0], lever[i, 1], lever[i, 2]
        iv = _rigid_times(m, hx, hy, hz, inertia, i, wx, wy, wz, vx, vy, vz)
        e0, e1, e2 = _cross(wx, wy, wz, iv[0], iv[1], iv[2])
        g0, g1, g2 = _cross(vx, vy, vz, iv[3], iv[4], iv[5])
        k0, k1, k2 = _cross(wx, wy, wz, iv[3], iv[4], iv[5])
        work[i, _F] = e0 + g0
        work[i, _F + 1] = e1 + g1
        work[i, _F + 2] = e2 + g2
        work[i, _F + 3] = k0
        work[i, _F + 4] = k1
        work[i, _F + 5] = k2
        # IA = rigid inertia [[I, [h]x], [[h]x^T, m 1]], upper triangle only (r <= c)
        work[i, o], work[i, o + 1], work[i, o + 2] = (
            inertia[i, 0, 0],
            inertia[i, 0, 1],
            inertia[i, 0, 2],
        )
        work[i, o + 7], work[i, o + 8] = inertia[i, 1, 1], inertia[i, 1, 2]
        work[i, o + 14] = inertia[i, 2, 2]
        work[i, o + 3], work[i, o + 4], work[i, o + 5] = 0.0, -hz, hy
        work[i, o + 9], work[i, o + 10], work[i, o + 11] = hz, 0.0, -hx
        work[i, o + 15], work[i, o + 16], work[i, o + 17] = -hy, hx, 0.0
        work[i, o + 21], work[i, o + 22], work[i, o + 23] = m, 0.0, 0.0
        work[i, o + 28], work[i, o + 29] = m, 0.0
        work[i, o + 35] = m
    # pass 2: articulated inertias and bias forces, leaves to root
    for i in range(n - 1, -1, -1):
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        c0 = 0 if jtype[i] == REVOLUTE else 3  # column block of S
        # U = IA S (S selects a combination of columns c0..c0+2); IA holds its upper triangle
        for r in range(6):
            work[i, _U + r] = (
                work[i, _ut(r, c0)] * ax
                + work[i, _ut(r, c0 + 1)] * ay
                + work[i, _ut(r, c0 + 2)] * az
            )
        D = (
            ax * work[i, _U + c0]
            + ay * work[i, _U + c0 + 1]
            + az * work[i, _U + c0 + 2]
            + armature[i]
        )
        u = tau[i] - (ax * work[i, _F + c0] + ay * work[i, _F + c0 + 1] + az * work[i, _F + c0 + 2])
        work[i, _D] = D
        work[i, _UU] = u
        p = parent[i]
        if p >= 0:
            Dinv = 1.0 / D
            # Ia = IA - U U^T / D (in place, upper triangle); pa = pA + Ia c + U u / D (into
            # the _A slot)
            for r in range(6):
                ur = work[i, _U + r] * Dinv
                for c in range(r, 6):
                    work[i, o + 6 * r + c] -= ur * work[i, _U + c]
            for r in range(6):
                acc = work[i, _F + r] + work[i, _U + r] * u * Dinv
                for c in range(6):
                    acc += work[i, _ut(r, c)] * work[i, _C + c]
                work[i, _A + r] = acc
            _aba_rotate_shift_add(work, i, p)
            _force_to_parent_add(work, i, _A, p, _F)
    # pass 3: accelerations, root to leaves
    for i in range(n):
        p = parent[i]
        if p < 0:
            gx, gy, gz = -grav[0], -grav[1], -grav[2]
            for a in range(3):
                work[i, _A + a] = work[i, _C + a]
                work[i, _A + 3 + a] = (
                    work[i, _T + a] * gx
                    + work[i, _T + 3 + a] * gy
                    + work[i, _T + 6 + a] * gz
                    + work[i, _C + 3 + a]
                )
        else:
            _motion_to_child(work, i, p, _A, _A)
            for a in range(6):
                work[i, _A + a] += work[i, _C + a]
        acc = 0.0
        for r in range(6):
            acc += work[i, _U + r] * work[i, _A + r]
        qdd = (work[i, _UU] - acc) / work[i, _D]
        qdd_out[i] = qdd
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        k = _A if jtype[i] == REVOLUTE else _A + 3
        work[i, k] += ax * qdd
        work[i, k + 1] += ay * qdd
        work[i, k + 2] += az * qdd


# ------------------------------------------------------------------ CRBA + Cholesky alternative


@njit
def fd_crba_into(rb, q, qd, tau, qdd_out, work):
    """Forward dynamics by ``M = crba``, ``h = bias``, ``qdd = M^-1 (tau - h)`` (Cholesky).

    Same result as :func:`aba_into` (to rounding); M and h live in the work buffer's last
    ``n + 1`` columns. ``qdd_out`` must not alias ``tau``.
    """
    n = q.shape[0]
    M = work[:, WORK_COLS : WORK_COLS + n]  # noqa: E203
    _crba(rb, q, M, 0, work)
    _rnea(rb, q, qd, qd, True, False, qdd_out, work)
    for i in range(n):
        qdd_out[i] = tau[i] - qdd_out[i]
    # in-place Cholesky M = L L^T (lower triangle)
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        ljj = math.sqrt(s)
        M[j, j] = ljj
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / ljj
    for i in range(n):
        s = qdd_out[i]
        for k in range(i):
            s -= M[i, k] * qdd_out[k]
        qdd_out[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):
        s = qdd_out[i]
        for k in range(i + 1, n):
            s -= M[k, i] * qdd_out[k]
        qdd_out[i] = s / M[i, i]
