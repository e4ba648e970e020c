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
never as 6x6 products; rigid inertias are kept as (m, m c, I); CRBA and RNEA work in body
frames, with joint subspaces applied as axis dot products; the ABA works in world axes about
the world origin (as Pinocchio's own ``aba``): each body's rigid inertia is transformed once,
articulated inertias (upper triangles of symmetric 6x6) then add up without transforms.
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
_S = 80  # joint motion subspace in world axes (ABA)
#: Columns of the per-body part of the work buffer; :func:`make_work` appends ``n + 1`` more
#: (M of :func:`fd_crba_into` in the first ``n``; the last one is spare).
WORK_COLS = 86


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
def _rigid_world(T, px, py, pz, m, h0, h1, h2, i00, i01, i02, i11, i12, i22):
    """A body's rigid inertia (m, h, I about its origin, body axes) in world axes about the
    world origin, the body frame being at ``p`` with orientation ``T`` (body -> world).

    Returns ``(hx, hy, hz, I00, I01, I02, I11, I12, I22)``: ``h' = T h + m p``,
    ``I' = T I T^T - [hr]x[p]x - [p]x[hr]x - m [p]x[p]x`` with ``hr = T h``.
    """
    hx = T[0] * h0 + T[1] * h1 + T[2] * h2
    hy = T[3] * h0 + T[4] * h1 + T[5] * h2
    hz = T[6] * h0 + T[7] * h1 + T[8] * h2
    r00, r01, r02, r11, r12, r22 = _sym3_rotate(T, (i00, i01, i02, i11, i12, i22))
    hp = hx * px + hy * py + hz * pz
    pp = px * px + py * py + pz * pz
    return (
        hx + m * px,
        hy + m * py,
        hz + m * pz,
        r00 + 2.0 * hp - 2.0 * px * hx + m * (pp - px * px),
        r01 - (px * hy + hx * py) - m * px * py,
        r02 - (px * hz + hx * pz) - m * px * pz,
        r11 + 2.0 * hp - 2.0 * py * hy + m * (pp - py * py),
        r12 - (py * hz + hy * pz) - m * py * pz,
        r22 + 2.0 * hp - 2.0 * pz * hz + m * (pp - pz * pz),
    )


@njit
def aba_into(rb, q, qd, tau, qdd_out, work):
    """``qdd_out = M(q)^-1 (tau - C(q, qd) qd - G(q))`` (articulated body algorithm, Pinocchio's
    aba). ``qdd_out`` must not alias ``tau``.

    Written in world axes about the world origin (as Pinocchio's own aba): each body's rigid
    inertia is rotated and shifted once, articulated inertias then add up without transforms,
    and the joint subspaces ``S = (s, p x s)`` (revolute) or ``(0, s)`` (prismatic) are 6-vectors.
    """
    parent, jtype, axis = rb[0], rb[1], rb[2]
    mass, lever, inertia, armature, grav = rb[5], rb[6], rb[7], rb[8], rb[9]
    n = parent.shape[0]
    _joint_transforms(rb, q, work)
    o = _IA
    # pass 1: placements, subspaces, velocities, c = v x S qd, rigid inertias, bias forces
    for i in range(n):
        p = parent[i]
        t0, t1, t2 = work[i, _T], work[i, _T + 1], work[i, _T + 2]
        t3, t4, t5 = work[i, _T + 3], work[i, _T + 4], work[i, _T + 5]
        t6, t7, t8 = work[i, _T + 6], work[i, _T + 7], work[i, _T + 8]
        lx, ly, lz = work[i, _P], work[i, _P + 1], work[i, _P + 2]
        if p >= 0:
            # oR_i = oR_p T_i, op_i = op_p + oR_p p_i
            R = (work[p, _T], work[p, _T + 1], work[p, _T + 2], work[p, _T + 3], work[p, _T + 4],
                 work[p, _T + 5], work[p, _T + 6], work[p, _T + 7], work[p, _T + 8])  # fmt: skip
            px = work[p, _P] + R[0] * lx + R[1] * ly + R[2] * lz
            py = work[p, _P + 1] + R[3] * lx + R[4] * ly + R[5] * lz
            pz = work[p, _P + 2] + R[6] * lx + R[7] * ly + R[8] * lz
            T = (R[0] * t0 + R[1] * t3 + R[2] * t6, R[0] * t1 + R[1] * t4 + R[2] * t7,
                 R[0] * t2 + R[1] * t5 + R[2] * t8,
                 R[3] * t0 + R[4] * t3 + R[5] * t6, R[3] * t1 + R[4] * t4 + R[5] * t7,
                 R[3] * t2 + R[4] * t5 + R[5] * t8,
                 R[6] * t0 + R[7] * t3 + R[8] * t6, R[6] * t1 + R[7] * t4 + R[8] * t7,
                 R[6] * t2 + R[7] * t5 + R[8] * t8)  # fmt: skip
            for a in range(9):
                work[i, _T + a] = T[a]
            work[i, _P], work[i, _P + 1], work[i, _P + 2] = px, py, pz
        else:
            T = (t0, t1, t2, t3, t4, t5, t6, t7, t8)
            px, py, pz = lx, ly, lz
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        sx = T[0] * ax + T[1] * ay + T[2] * az
        sy = T[3] * ax + T[4] * ay + T[5] * az
        sz = T[6] * ax + T[7] * ay + T[8] * az
        if jtype[i] == REVOLUTE:
            s0, s1, s2 = sx, sy, sz
            s3, s4, s5 = _cross(px, py, pz, sx, sy, sz)
        else:
            s0, s1, s2 = 0.0, 0.0, 0.0
            s3, s4, s5 = sx, sy, sz
        work[i, _S], work[i, _S + 1], work[i, _S + 2] = s0, s1, s2
        work[i, _S + 3], work[i, _S + 4], work[i, _S + 5] = s3, s4, s5
        vd = qd[i]
        if p >= 0:
            pw0, pw1, pw2 = work[p, _V], work[p, _V + 1], work[p, _V + 2]
            pv0, pv1, pv2 = work[p, _V + 3], work[p, _V + 4], work[p, _V + 5]
        else:
            pw0, pw1, pw2, pv0, pv1, pv2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        # c = v_p x_m (S qd) = (w x w_j, w x v_j + v x w_j) with S qd = (w_j, v_j)
        jw0, jw1, jw2 = s0 * vd, s1 * vd, s2 * vd
        jv0, jv1, jv2 = s3 * vd, s4 * vd, s5 * vd
        c0, c1, c2 = _cross(pw0, pw1, pw2, jw0, jw1, jw2)
        e0, e1, e2 = _cross(pw0, pw1, pw2, jv0, jv1, jv2)
        f0, f1, f2 = _cross(pv0, pv1, pv2, jw0, jw1, jw2)
        work[i, _C], work[i, _C + 1], work[i, _C + 2] = c0, c1, c2
        work[i, _C + 3], work[i, _C + 4], work[i, _C + 5] = e0 + f0, e1 + f1, e2 + f2
        wx, wy, wz = pw0 + jw0, pw1 + jw1, pw2 + jw2
        vx, vy, vz = pv0 + jv0, pv1 + jv1, pv2 + jv2
        work[i, _V], work[i, _V + 1], work[i, _V + 2] = wx, wy, wz
        work[i, _V + 3], work[i, _V + 4], work[i, _V + 5] = vx, vy, vz
        m = mass[i]
        hx, hy, hz, i00, i01, i02, i11, i12, i22 = _rigid_world(
            T, px, py, pz, m, lever[i, 0], lever[i, 1], lever[i, 2], inertia[i, 0, 0],
            inertia[i, 0, 1], inertia[i, 0, 2], inertia[i, 1, 1], inertia[i, 1, 2],
            inertia[i, 2, 2],
        )  # fmt: skip
        # pA = v x_f (I v): I v = (I w + h x v, m v - h x w)
        g0, g1, g2 = _cross(hx, hy, hz, vx, vy, vz)
        k0, k1, k2 = _cross(hx, hy, hz, wx, wy, wz)
        n0 = i00 * wx + i01 * wy + i02 * wz + g0
        n1 = i01 * wx + i11 * wy + i12 * wz + g1
        n2 = i02 * wx + i12 * wy + i22 * wz + g2
        l0, l1, l2 = m * vx - k0, m * vy - k1, m * vz - k2
        d0, d1, d2 = _cross(wx, wy, wz, n0, n1, n2)
        r0, r1, r2 = _cross(vx, vy, vz, l0, l1, l2)
        z0, z1, z2 = _cross(wx, wy, wz, l0, l1, l2)
        work[i, _F], work[i, _F + 1], work[i, _F + 2] = d0 + r0, d1 + r1, d2 + r2
        work[i, _F + 3], work[i, _F + 4], work[i, _F + 5] = z0, z1, z2
        # IA = [[I, [h]x], [[h]x^T, m 1]], upper triangle
        work[i, o], work[i, o + 1], work[i, o + 2] = i00, i01, i02
        work[i, o + 7], work[i, o + 8], work[i, o + 14] = i11, i12, i22
        work[i, o + 3], work[i, o + 4], work[i, o + 5] = 0.0, -hz, hy
        work[i, o + 9], work[i, o + 10], work[i, o + 11] = hz, 0.0, -hx
        work[i, o + 15], work[i, o + 16], work[i, o + 17] = -hy, hx, 0.0
        work[i, o + 21], work[i, o + 22], work[i, o + 23] = m, 0.0, 0.0
        work[i, o + 28], work[i, o + 29], work[i, o + 35] = m, 0.0, m
    # pass 2: articulated inertias and bias forces, leaves to root (no transforms)
    for i in range(n - 1, -1, -1):
        a00, a01, a02 = work[i, o], work[i, o + 1], work[i, o + 2]
        a11, a12, a22 = work[i, o + 7], work[i, o + 8], work[i, o + 14]
        b00, b01, b02 = work[i, o + 3], work[i, o + 4], work[i, o + 5]
        b10, b11, b12 = work[i, o + 9], work[i, o + 10], work[i, o + 11]
        b20, b21, b22 = work[i, o + 15], work[i, o + 16], work[i, o + 17]
        k00, k01, k02 = work[i, o + 21], work[i, o + 22], work[i, o + 23]
        k11, k12, k22 = work[i, o + 28], work[i, o + 29], work[i, o + 35]
        s0, s1, s2 = work[i, _S], work[i, _S + 1], work[i, _S + 2]
        s3, s4, s5 = work[i, _S + 3], work[i, _S + 4], work[i, _S + 5]
        # U = IA S
        u0 = a00 * s0 + a01 * s1 + a02 * s2 + b00 * s3 + b01 * s4 + b02 * s5
        u1 = a01 * s0 + a11 * s1 + a12 * s2 + b10 * s3 + b11 * s4 + b12 * s5
        u2 = a02 * s0 + a12 * s1 + a22 * s2 + b20 * s3 + b21 * s4 + b22 * s5
        u3 = b00 * s0 + b10 * s1 + b20 * s2 + k00 * s3 + k01 * s4 + k02 * s5
        u4 = b01 * s0 + b11 * s1 + b21 * s2 + k01 * s3 + k11 * s4 + k12 * s5
        u5 = b02 * s0 + b12 * s1 + b22 * s2 + k02 * s3 + k12 * s4 + k22 * s5
        D = s0 * u0 + s1 * u1 + s2 * u2 + s3 * u3 + s4 * u4 + s5 * u5 + armature[i]
        u = tau[i] - (
            s0 * work[i, _F] + s1 * work[i, _F + 1] + s2 * work[i, _F + 2]
            + s3 * work[i, _F + 3] + s4 * work[i, _F + 4] + s5 * work[i, _F + 5]
        )  # fmt: skip
        work[i, _U], work[i, _U + 1], work[i, _U + 2] = u0, u1, u2
        work[i, _U + 3], work[i, _U + 4], work[i, _U + 5] = u3, u4, u5
        work[i, _D] = D
        work[i, _UU] = u
        p = parent[i]
        if p >= 0:
            Dinv = 1.0 / D
            v0, v1, v2, v3, v4, v5 = (
                u0 * Dinv,
                u1 * Dinv,
                u2 * Dinv,
                u3 * Dinv,
                u4 * Dinv,
                u5 * Dinv,
            )
            a00 -= v0 * u0
            a01 -= v0 * u1
            a02 -= v0 * u2
            a11 -= v1 * u1
            a12 -= v1 * u2
            a22 -= v2 * u2
            b00 -= v0 * u3
            b01 -= v0 * u4
            b02 -= v0 * u5
            b10 -= v1 * u3
            b11 -= v1 * u4
            b12 -= v1 * u5
            b20 -= v2 * u3
            b21 -= v2 * u4
            b22 -= v2 * u5
            k00 -= v3 * u3
            k01 -= v3 * u4
            k02 -= v3 * u5
            k11 -= v4 * u4
            k12 -= v4 * u5
            k22 -= v5 * u5
            c0, c1, c2 = work[i, _C], work[i, _C + 1], work[i, _C + 2]
            c3, c4, c5 = work[i, _C + 3], work[i, _C + 4], work[i, _C + 5]
            work[p, _F] += (work[i, _F] + v0 * u + a00 * c0 + a01 * c1 + a02 * c2
                            + b00 * c3 + b01 * c4 + b02 * c5)  # fmt: skip
            work[p, _F + 1] += (work[i, _F + 1] + v1 * u + a01 * c0 + a11 * c1 + a12 * c2
                                + b10 * c3 + b11 * c4 + b12 * c5)  # fmt: skip
            work[p, _F + 2] += (work[i, _F + 2] + v2 * u + a02 * c0 + a12 * c1 + a22 * c2
                                + b20 * c3 + b21 * c4 + b22 * c5)  # fmt: skip
            work[p, _F + 3] += (work[i, _F + 3] + v3 * u + b00 * c0 + b10 * c1 + b20 * c2
                                + k00 * c3 + k01 * c4 + k02 * c5)  # fmt: skip
            work[p, _F + 4] += (work[i, _F + 4] + v4 * u + b01 * c0 + b11 * c1 + b21 * c2
                                + k01 * c3 + k11 * c4 + k12 * c5)  # fmt: skip
            work[p, _F + 5] += (work[i, _F + 5] + v5 * u + b02 * c0 + b12 * c1 + b22 * c2
                                + k02 * c3 + k12 * c4 + k22 * c5)  # fmt: skip
            work[p, o] += a00
            work[p, o + 1] += a01
            work[p, o + 2] += a02
            work[p, o + 7] += a11
            work[p, o + 8] += a12
            work[p, o + 14] += a22
            work[p, o + 3] += b00
            work[p, o + 4] += b01
            work[p, o + 5] += b02
            work[p, o + 9] += b10
            work[p, o + 10] += b11
            work[p, o + 11] += b12
            work[p, o + 15] += b20
            work[p, o + 16] += b21
            work[p, o + 17] += b22
            work[p, o + 21] += k00
            work[p, o + 22] += k01
            work[p, o + 23] += k02
            work[p, o + 28] += k11
            work[p, o + 29] += k12
            work[p, o + 35] += k22
    # pass 3: accelerations, root to leaves: a = a_p + c + S qdd (a_base = (0, -g))
    for i in range(n):
        p = parent[i]
        if p < 0:
            a0, a1, a2, a3, a4, a5 = 0.0, 0.0, 0.0, -grav[0], -grav[1], -grav[2]
        else:
            a0, a1, a2 = work[p, _A], work[p, _A + 1], work[p, _A + 2]
            a3, a4, a5 = work[p, _A + 3], work[p, _A + 4], work[p, _A + 5]
        a0 += work[i, _C]
        a1 += work[i, _C + 1]
        a2 += work[i, _C + 2]
        a3 += work[i, _C + 3]
        a4 += work[i, _C + 4]
        a5 += work[i, _C + 5]
        acc = (
            work[i, _U] * a0 + work[i, _U + 1] * a1 + work[i, _U + 2] * a2
            + work[i, _U + 3] * a3 + work[i, _U + 4] * a4 + work[i, _U + 5] * a5
        )  # fmt: skip
        qdd = (work[i, _UU] - acc) / work[i, _D]
        qdd_out[i] = qdd
        work[i, _A] = a0 + work[i, _S] * qdd
        work[i, _A + 1] = a1 + work[i, _S + 1] * qdd
        work[i, _A + 2] = a2 + work[i, _S + 2] * qdd
        work[i, _A + 3] = a3 + work[i, _S + 3] * qdd
        work[i, _A + 4] = a4 + work[i, _S + 4] * qdd
        work[i, _A + 5] = a5 + work[i, _S + 5] * qdd


# ------------------------------------------------------------------ CRBA + Cholesky alternative


@njit
def fd_crba_into(rb, q, qd, tau, qdd_out, work):
    """Forward dynamics by ``M = crba``, ``h = bias``, ``qdd = M^-1 (tau - h)`` (Cholesky).

    Same result as :func:`aba_into` (to rounding); M (and its Cholesky factor) lives in the
    work buffer's columns ``WORK_COLS .. WORK_COLS + n``, h in ``qdd_out`` until it is
    overwritten. ``qdd_out`` must not alias ``tau``.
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
