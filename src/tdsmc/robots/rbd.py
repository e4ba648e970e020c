"""Compiled rigid-body dynamics of any serial (tree) arm: CRBA, RNEA and ABA in numba.

The model is plain arrays extracted once from a Pinocchio model (:func:`from_pinocchio`), held
by the frozen, picklable :class:`RBDModel`; :meth:`RBDModel.arrays` gives the model table ``rb``
(one float64 array, a row per body) the compiled functions take. Every compiled function writes into caller-provided arrays and a work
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

and the same algorithms on joint vectors held in columns of the work buffer (row ``i`` joint
``i``; inputs ``WORK_Q``, ``WORK_QD``, ``WORK_IN``, result in ``WORK_OUT``), which is what the
functions above copy their vectors into, and what a compiled loop calls directly::

    aba_in_work(rb, work)                      WORK_OUT <- qdd   (WORK_IN: tau)
    rnea_in_work(rb, work, use_qd, use_qdd)    WORK_OUT <- tau   (WORK_IN: qdd)
    crba_in_work(rb, work, M_out)              M_out <- M(q)

They do no shape checks (compiled code must not raise): the caller checks shapes once at the
public boundary, e.g. with :func:`check_arrays` (the :class:`~tdsmc.robots.loader.Robot` facade
does). Outputs may alias inputs (the vectors are copied into the work buffer first).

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
The kind of each joint (revolute about a +-axis of its frame, about any axis, prismatic) is
chosen once, when the table is built; a joint about a frame axis costs 12 products and no
Rodrigues formula, and its world subspace is a column of the body's rotation. No fastmath
and no fused multiply-add (numba emits separate IEEE multiplies and adds; LLVM does not
contract them without fastmath flags), so the results are the same bits on any x86-64/ARM
with the same libm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit, njit_inline

#: ``jtype`` codes.
REVOLUTE = 0
PRISMATIC = 1

# columns of the model table ``rb`` (:meth:`RBDModel.arrays`), one row per body
PARENT_COL = 0  # parent index (-1: the base), as a float
KIND_COL = 1  # joint kind, chosen once when the table is built: _RX, _RY, _RZ, _RA or _PR
SIGN_COL = 2  # +-1: the sign of an axis-aligned revolute joint's axis (_RX, _RY, _RZ)
AXIS_COL = 3  # 3: unit axis in the joint frame
ROT_COL = 6  # 9: placement rotation (child -> parent at q = 0), row-major
TRANS_COL = 15  # 3: placement translation
MASS_COL = 18
LEVER_COL = 19  # 3: mass * centre of mass
INERTIA_COL = 22  # 6: rotational inertia about the frame origin, (00, 01, 02, 11, 12, 22)
ARMATURE_COL = 28
GRAVITY_COL = 29  # 3: gravity in the base frame (the same on every row)
#: Columns of the model table.
MODEL_COLS = 32

# joint kinds (KIND_COL): revolute about +-x, +-y, +-z of its frame, about any axis, prismatic
_RX, _RY, _RZ, _RA, _PR = 0, 1, 2, 3, 4

# columns of one body's row in the work buffer
_T = 0  # joint transform rotation (child -> parent; ABA: body -> world), row-major 3x3
_P = 9  # joint transform translation (child origin in parent frame; ABA: in world)
_V = 12  # spatial velocity (w, v)
_C = 18  # velocity-product acceleration c (ABA) / acceleration (RNEA)
_F = 24  # force / bias force pA
_IA = 30  # articulated inertia 6x6 (ABA) / composite inertia (m, h, I) (CRBA)
_U = 66  # U = IA S
_D = 72  # D = S^T U + armature
_UU = 73  # u = tau - S^T pA
_A = 74  # spatial acceleration (ABA pass 3)
_S = 80  # joint motion subspace in world axes (ABA)
#: Columns of the joint vectors the ``*_in_work`` functions read and write: q, qd, the third
#: input (tau for the ABA, qdd for the RNEA) and the output (qdd, tau). Row ``i`` is joint ``i``.
WORK_Q = 86
WORK_QD = 87
WORK_IN = 88
WORK_OUT = 89
#: Columns of the per-body part of the work buffer; :func:`make_work` appends ``n + 1`` more
#: (M of :func:`fd_crba_into` in the first ``n``; the last one is spare).
WORK_COLS = 90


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

    def arrays(self) -> np.ndarray:
        """``rb``: the model table every compiled function takes first.

        One read-only C-contiguous float64 array of shape ``(n, MODEL_COLS)``, row ``i`` body
        ``i``: its parent, joint kind and axis, placement, mass, first moment, inertia (upper
        triangle), armature and gravity (columns ``*_COL``). One array rather than a tuple of
        ten, so that a compiled call crosses the function boundary with one reference count
        instead of ten (docs/performance.md). Built once per model.
        """
        table = self.__dict__.get("_table")
        if table is None:
            table = _model_table(self)
            object.__setattr__(self, "_table", table)
        return table

    def replace(self, **changes) -> RBDModel:
        """A copy with some fields changed (validated again), e.g. scaled masses."""
        kw = {k: getattr(self, k) for k in self.__dataclass_fields__}
        kw.update(changes)
        return RBDModel(**kw)


def make_work(model: RBDModel) -> np.ndarray:
    """The work buffer of the compiled functions for ``model``: zeros, shape (n, WORK_COLS + n + 1)."""
    n = model.n_dof
    return np.zeros((n, WORK_COLS + n + 1))


def _model_table(model: RBDModel) -> np.ndarray:
    """The model table of :meth:`RBDModel.arrays` (joint kinds chosen here, once)."""
    n = model.n_dof
    t = np.zeros((n, MODEL_COLS))
    for i in range(n):
        ax = model.axis[i]
        kind, sign = _RA, 1.0
        if model.jtype[i] == PRISMATIC:
            kind = _PR
        else:
            for k in range(3):
                others = [ax[m] for m in range(3) if m != k]
                if others == [0.0, 0.0] and abs(ax[k]) == 1.0:
                    kind, sign = (_RX, _RY, _RZ)[k], float(ax[k])
        I = model.inertia[i]
        t[i, PARENT_COL] = model.parent[i]
        t[i, KIND_COL] = kind
        t[i, SIGN_COL] = sign
        t[i, AXIS_COL : AXIS_COL + 3] = ax
        t[i, ROT_COL : ROT_COL + 9] = model.rot[i].reshape(-1)
        t[i, TRANS_COL : TRANS_COL + 3] = model.trans[i]
        t[i, MASS_COL] = model.mass[i]
        t[i, LEVER_COL : LEVER_COL + 3] = model.lever[i]
        t[i, INERTIA_COL : INERTIA_COL + 6] = I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]
        t[i, ARMATURE_COL] = model.armature[i]
        t[i, GRAVITY_COL : GRAVITY_COL + 3] = model.gravity
    t.flags.writeable = False
    return t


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
def _local_transform(rb, i, qi):
    """Joint ``i``'s transform at ``q_i`` (child -> parent): ``placement * M_joint(q_i)``, as
    ``(r00, r01, ..., r22, px, py, pz)`` (rotation row-major, translation), by the joint's kind.

    About a frame axis (``+-x``, ``+-y``, ``+-z``) the rotation is the placement's with two
    columns mixed by ``c = cos q``, ``s = +-sin q`` (12 products); about any other axis it is
    ``P R(q)`` with Rodrigues' ``R``; a prismatic joint moves the translation along ``P a``.
    """
    r = ROT_COL
    p00, p01, p02 = rb[i, r], rb[i, r + 1], rb[i, r + 2]
    p10, p11, p12 = rb[i, r + 3], rb[i, r + 4], rb[i, r + 5]
    p20, p21, p22 = rb[i, r + 6], rb[i, r + 7], rb[i, r + 8]
    lx, ly, lz = rb[i, TRANS_COL], rb[i, TRANS_COL + 1], rb[i, TRANS_COL + 2]
    kind = rb[i, KIND_COL]
    if kind == _PR:
        ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
        return (p00, p01, p02, p10, p11, p12, p20, p21, p22,
                lx + qi * (p00 * ax + p01 * ay + p02 * az),
                ly + qi * (p10 * ax + p11 * ay + p12 * az),
                lz + qi * (p20 * ax + p21 * ay + p22 * az))  # fmt: skip
    c = math.cos(qi)
    s = rb[i, SIGN_COL] * math.sin(qi)  # sin(-q) = -sin(q): an axis -e_k turns by -q about e_k
    if kind == _RZ:
        return (c * p00 + s * p01, c * p01 - s * p00, p02,
                c * p10 + s * p11, c * p11 - s * p10, p12,
                c * p20 + s * p21, c * p21 - s * p20, p22, lx, ly, lz)  # fmt: skip
    if kind == _RY:
        return (c * p00 - s * p02, p01, s * p00 + c * p02,
                c * p10 - s * p12, p11, s * p10 + c * p12,
                c * p20 - s * p22, p21, s * p20 + c * p22, lx, ly, lz)  # fmt: skip
    if kind == _RX:
        return (p00, c * p01 + s * p02, c * p02 - s * p01,
                p10, c * p11 + s * p12, c * p12 - s * p11,
                p20, c * p21 + s * p22, c * p22 - s * p21, lx, ly, lz)  # fmt: skip
    # any axis a: Rodrigues, Rj = c I + s [a]x + t a a^T
    ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
    t = 1.0 - c
    r00 = c + t * ax * ax
    r01 = t * ax * ay - s * az
    r02 = t * ax * az + s * ay
    r10 = t * ay * ax + s * az
    r11 = c + t * ay * ay
    r12 = t * ay * az - s * ax
    r20 = t * az * ax - s * ay
    r21 = t * az * ay + s * ax
    r22 = c + t * az * az
    return (p00 * r00 + p01 * r10 + p02 * r20, p00 * r01 + p01 * r11 + p02 * r21,
            p00 * r02 + p01 * r12 + p02 * r22,
            p10 * r00 + p11 * r10 + p12 * r20, p10 * r01 + p11 * r11 + p12 * r21,
            p10 * r02 + p11 * r12 + p12 * r22,
            p20 * r00 + p21 * r10 + p22 * r20, p20 * r01 + p21 * r11 + p22 * r21,
            p20 * r02 + p21 * r12 + p22 * r22, lx, ly, lz)  # fmt: skip


@njit_inline
def _joint_transforms(rb, work):
    """Fill each body's joint transform (rotation child->parent, translation) into ``work``,
    at the joint positions of its ``WORK_Q`` column."""
    n = rb.shape[0]
    for i in range(n):
        x = _local_transform(rb, i, work[i, WORK_Q])
        for a in range(9):
            work[i, _T + a] = x[a]
        work[i, _P], work[i, _P + 1], work[i, _P + 2] = x[9], x[10], x[11]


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
    n0, n1, n2, f0, f1, f2 = _force_to_parent(work, i, work[i, k], work[i, k + 1], work[i, k + 2],
                                              work[i, k + 3], work[i, k + 4], work[i, k + 5])  # fmt: skip
    work[d, j] += n0
    work[d, j + 1] += n1
    work[d, j + 2] += n2
    work[d, j + 3] += f0
    work[d, j + 4] += f1
    work[d, j + 5] += f2


@njit_inline
def _force_to_parent(work, i, nx, ny, nz, fx, fy, fz):
    """The force ``(n, f)`` in child ``i``'s frame expressed in its parent's, as
    :func:`_force_to_parent_add` computes it: ``f_p = T f``, ``n_p = T n + p x f_p``."""
    t0, t1, t2 = work[i, _T], work[i, _T + 1], work[i, _T + 2]
    t3, t4, t5 = work[i, _T + 3], work[i, _T + 4], work[i, _T + 5]
    t6, t7, t8 = work[i, _T + 6], work[i, _T + 7], work[i, _T + 8]
    px = t0 * fx + t1 * fy + t2 * fz
    py = t3 * fx + t4 * fy + t5 * fz
    pz = t6 * fx + t7 * fy + t8 * fz
    cx, cy, cz = _cross(work[i, _P], work[i, _P + 1], work[i, _P + 2], px, py, pz)
    return (
        t0 * nx + t1 * ny + t2 * nz + cx,
        t3 * nx + t4 * ny + t5 * nz + cy,
        t6 * nx + t7 * ny + t8 * nz + cz,
        px,
        py,
        pz,
    )


@njit_inline
def _rigid_times(rb, i, wx, wy, wz, vx, vy, vz):
    """Body ``i``'s spatial rigid inertia (m, h, I about its origin, from the model table) times
    the motion (w, v) -> force (n, f): ``n = I w + h x v``, ``f = m v - h x w``.
    """
    m = rb[i, MASS_COL]
    hx, hy, hz = rb[i, LEVER_COL], rb[i, LEVER_COL + 1], rb[i, LEVER_COL + 2]
    o = INERTIA_COL
    i00, i01, i02 = rb[i, o], rb[i, o + 1], rb[i, o + 2]
    i11, i12, i22 = rb[i, o + 3], rb[i, o + 4], rb[i, o + 5]
    a, b, c = _cross(hx, hy, hz, vx, vy, vz)
    d, e, f = _cross(hx, hy, hz, wx, wy, wz)
    nx = i00 * wx + i01 * wy + i02 * wz + a
    ny = i01 * wx + i11 * wy + i12 * wz + b
    nz = i02 * wx + i12 * wy + i22 * wz + c
    return nx, ny, nz, m * vx - d, m * vy - e, m * vz - f


@njit_inline
def _load(work, col, x):
    """``work[:, col] = x`` (a joint vector into its work column)."""
    for i in range(x.shape[0]):
        work[i, col] = x[i]


@njit_inline
def _store(work, col, out):
    """``out = work[:, col]``."""
    for i in range(out.shape[0]):
        out[i] = work[i, col]


# ---------------------------------------------------------------------------------------- RNEA


@njit
def rnea_in_work(rb, work, use_qd, use_qdd):
    """Recursive Newton-Euler on the joint vectors in the work buffer: column ``WORK_OUT`` <-
    ``M qdd + C qd + G`` at ``q = WORK_Q``, ``qd = WORK_QD``, ``qdd = WORK_IN``, with qd / qdd
    taken as zero unless ``use_qd`` / ``use_qdd`` (their columns are then not read)."""
    n = rb.shape[0]
    _joint_transforms(rb, work)
    for i in range(n):
        p = int(rb[i, PARENT_COL])
        if p < 0:
            for a in range(3):
                work[i, _V + a] = 0.0
                work[i, _V + 3 + a] = 0.0
                work[i, _C + a] = 0.0
            # base acceleration -g (gravity as a fictitious upward acceleration), in child frame
            gx, gy, gz = -rb[i, GRAVITY_COL], -rb[i, GRAVITY_COL + 1], -rb[i, GRAVITY_COL + 2]
            for a in range(3):
                work[i, _C + 3 + a] = (
                    work[i, _T + a] * gx + work[i, _T + 3 + a] * gy + work[i, _T + 6 + a] * gz
                )
        else:
            _motion_to_child(work, i, p, _V, _V)
            _motion_to_child(work, i, p, _C, _C)
        ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
        vd = work[i, WORK_QD] if use_qd else 0.0
        ad = work[i, WORK_IN] if use_qdd else 0.0
        wx, wy, wz = work[i, _V], work[i, _V + 1], work[i, _V + 2]
        vx, vy, vz = work[i, _V + 3], work[i, _V + 4], work[i, _V + 5]
        if rb[i, KIND_COL] != _PR:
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
        # f = I a + v ×f (I v)
        fa = _rigid_times(rb, i, work[i, _C], work[i, _C + 1], work[i, _C + 2], work[i, _C + 3],
                          work[i, _C + 4], work[i, _C + 5])  # fmt: skip
        iv = _rigid_times(rb, i, wx, wy, wz, vx, vy, vz)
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
        ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
        k = _F if rb[i, KIND_COL] != _PR else _F + 3
        t = ax * work[i, k] + ay * work[i, k + 1] + az * work[i, k + 2]
        if use_qdd:
            t += rb[i, ARMATURE_COL] * work[i, WORK_IN]
        work[i, WORK_OUT] = t
        p = int(rb[i, PARENT_COL])
        if p >= 0:
            _force_to_parent_add(work, i, _F, p, _F)


@njit
def rnea_into(rb, q, qd, qdd, tau_out, work):
    """Inverse dynamics ``tau_out = M(q) qdd + C(q, qd) qd + G(q)`` (RNEA, Pinocchio's rnea)."""
    _load(work, WORK_Q, q)
    _load(work, WORK_QD, qd)
    _load(work, WORK_IN, qdd)
    rnea_in_work(rb, work, True, True)
    _store(work, WORK_OUT, tau_out)


@njit
def bias_into(rb, q, qd, h_out, work):
    """``h_out = C(q, qd) qd + G(q)`` (RNEA with qdd = 0; Pinocchio's nonLinearEffects)."""
    _load(work, WORK_Q, q)
    _load(work, WORK_QD, qd)
    rnea_in_work(rb, work, True, False)
    _store(work, WORK_OUT, h_out)


@njit
def gravity_into(rb, q, g_out, work):
    """``g_out = G(q)`` (RNEA with qd = qdd = 0; Pinocchio's computeGeneralizedGravity)."""
    _load(work, WORK_Q, q)
    rnea_in_work(rb, work, False, False)
    _store(work, WORK_OUT, g_out)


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


@njit
def crba_in_work(rb, work, M_out):
    """CRBA: ``M_out[0:n, 0:n] = M(q)`` (both triangles) at ``q`` = the ``WORK_Q`` column."""
    n = rb.shape[0]
    _joint_transforms(rb, work)
    # the walks below write the diagonal and every (body, ancestor) pair; the others are zero
    for i in range(n):
        for j in range(n):
            M_out[i, j] = 0.0
    for i in range(n):
        work[i, _IA] = rb[i, MASS_COL]
        for a in range(3):
            work[i, _IA + 1 + a] = rb[i, LEVER_COL + a]
        for a in range(6):
            work[i, _IA + 4 + a] = rb[i, INERTIA_COL + a]
    for i in range(n - 1, -1, -1):
        ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
        revolute = rb[i, KIND_COL] != _PR
        m = work[i, _IA]
        hx, hy, hz = work[i, _IA + 1], work[i, _IA + 2], work[i, _IA + 3]
        i00, i01, i02 = work[i, _IA + 4], work[i, _IA + 5], work[i, _IA + 6]
        i11, i12, i22 = work[i, _IA + 7], work[i, _IA + 8], work[i, _IA + 9]
        # F = Ic S into work[i, _F:_F+6]
        if revolute:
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
        k = _F if revolute else _F + 3
        M_out[i, i] = (
            ax * work[i, k] + ay * work[i, k + 1] + az * work[i, k + 2] + rb[i, ARMATURE_COL]
        )
        # walk up the chain carrying F = (n, f), expressed in each ancestor's frame in turn
        n0, n1, n2 = work[i, _F], work[i, _F + 1], work[i, _F + 2]
        g0, g1, g2 = work[i, _F + 3], work[i, _F + 4], work[i, _F + 5]
        j = i
        while rb[j, PARENT_COL] >= 0.0:
            p = int(rb[j, PARENT_COL])
            n0, n1, n2, g0, g1, g2 = _force_to_parent(work, j, n0, n1, n2, g0, g1, g2)
            j = p
            bx, by, bz = rb[j, AXIS_COL], rb[j, AXIS_COL + 1], rb[j, AXIS_COL + 2]
            if rb[j, KIND_COL] != _PR:
                v = bx * n0 + by * n1 + bz * n2
            else:
                v = bx * g0 + by * g1 + bz * g2
            M_out[i, j] = v
            M_out[j, i] = v
        if rb[i, PARENT_COL] >= 0.0:
            _composite_to_parent_add(work, i, int(rb[i, PARENT_COL]))


@njit
def crba_into(rb, q, M_out, work):
    """``M_out = M(q)`` (composite rigid body algorithm, Pinocchio's crba, both triangles)."""
    _load(work, WORK_Q, q)
    crba_in_work(rb, work, M_out)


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
def aba_in_work(rb, work):
    """Articulated body algorithm on the joint vectors in the work buffer: column ``WORK_OUT``
    <- ``qdd = M^-1 (tau - C qd - G)`` at ``q = WORK_Q``, ``qd = WORK_QD``, ``tau = WORK_IN``.

    The hot path of the simulated plant (:func:`tdsmc.plant.rk4_substeps_tree` writes its RK4
    stage into the columns and calls this): two arrays cross the call, nothing is allocated.
    Written in world axes about the world origin (as Pinocchio's own aba): each body's rigid
    inertia is rotated and shifted once, articulated inertias then add up without transforms,
    and the joint subspaces ``S = (s, p x s)`` (revolute) or ``(0, s)`` (prismatic) are
    6-vectors; for a joint about a frame axis ``s`` is a column of the body's rotation.
    """
    n = rb.shape[0]
    o = _IA
    # pass 1: placements, subspaces, velocities, c = v x S qd, rigid inertias, bias forces
    for i in range(n):
        p = int(rb[i, PARENT_COL])
        kind = rb[i, KIND_COL]
        t0, t1, t2, t3, t4, t5, t6, t7, t8, lx, ly, lz = _local_transform(rb, i, work[i, WORK_Q])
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
        else:
            T = (t0, t1, t2, t3, t4, t5, t6, t7, t8)
            px, py, pz = lx, ly, lz
        for a in range(9):
            work[i, _T + a] = T[a]
        work[i, _P], work[i, _P + 1], work[i, _P + 2] = px, py, pz
        # s = T a in world axes: for a = +-e_k, +-(column k of T)
        if kind == _RZ:
            sg = rb[i, SIGN_COL]
            sx, sy, sz = sg * T[2], sg * T[5], sg * T[8]
        elif kind == _RY:
            sg = rb[i, SIGN_COL]
            sx, sy, sz = sg * T[1], sg * T[4], sg * T[7]
        elif kind == _RX:
            sg = rb[i, SIGN_COL]
            sx, sy, sz = sg * T[0], sg * T[3], sg * T[6]
        else:
            ax, ay, az = rb[i, AXIS_COL], rb[i, AXIS_COL + 1], rb[i, AXIS_COL + 2]
            sx = T[0] * ax + T[1] * ay + T[2] * az
            sy = T[3] * ax + T[4] * ay + T[5] * az
            sz = T[6] * ax + T[7] * ay + T[8] * az
        if kind != _PR:
            s0, s1, s2 = sx, sy, sz
            s3, s4, s5 = _cross(px, py, pz, sx, sy, sz)
        else:
            s0, s1, s2 = 0.0, 0.0, 0.0
            s3, s4, s5 = sx, sy, sz
        work[i, _S], work[i, _S + 1], work[i, _S + 2] = s0, s1, s2
        work[i, _S + 3], work[i, _S + 4], work[i, _S + 5] = s3, s4, s5
        vd = work[i, WORK_QD]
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
        m = rb[i, MASS_COL]
        b = INERTIA_COL
        hx, hy, hz, i00, i01, i02, i11, i12, i22 = _rigid_world(
            T, px, py, pz, m, rb[i, LEVER_COL], rb[i, LEVER_COL + 1], rb[i, LEVER_COL + 2],
            rb[i, b], rb[i, b + 1], rb[i, b + 2], rb[i, b + 3], rb[i, b + 4], rb[i, b + 5],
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
        D = s0 * u0 + s1 * u1 + s2 * u2 + s3 * u3 + s4 * u4 + s5 * u5 + rb[i, ARMATURE_COL]
        u = work[i, WORK_IN] - (
            s0 * work[i, _F] + s1 * work[i, _F + 1] + s2 * work[i, _F + 2]
            + s3 * work[i, _F + 3] + s4 * work[i, _F + 4] + s5 * work[i, _F + 5]
        )  # fmt: skip
        work[i, _U], work[i, _U + 1], work[i, _U + 2] = u0, u1, u2
        work[i, _U + 3], work[i, _U + 4], work[i, _U + 5] = u3, u4, u5
        work[i, _D] = D
        work[i, _UU] = u
        p = int(rb[i, PARENT_COL])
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
        p = int(rb[i, PARENT_COL])
        if p < 0:
            a0, a1, a2 = 0.0, 0.0, 0.0
            a3, a4, a5 = -rb[i, GRAVITY_COL], -rb[i, GRAVITY_COL + 1], -rb[i, GRAVITY_COL + 2]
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
        work[i, WORK_OUT] = qdd
        work[i, _A] = a0 + work[i, _S] * qdd
        work[i, _A + 1] = a1 + work[i, _S + 1] * qdd
        work[i, _A + 2] = a2 + work[i, _S + 2] * qdd
        work[i, _A + 3] = a3 + work[i, _S + 3] * qdd
        work[i, _A + 4] = a4 + work[i, _S + 4] * qdd
        work[i, _A + 5] = a5 + work[i, _S + 5] * qdd


@njit
def aba_into(rb, q, qd, tau, qdd_out, work):
    """``qdd_out = M(q)^-1 (tau - C(q, qd) qd - G(q))`` (articulated body algorithm,
    Pinocchio's aba): :func:`aba_in_work` on copies of the vectors."""
    _load(work, WORK_Q, q)
    _load(work, WORK_QD, qd)
    _load(work, WORK_IN, tau)
    aba_in_work(rb, work)
    _store(work, WORK_OUT, qdd_out)


# ------------------------------------------------------------------ CRBA + Cholesky alternative


@njit
def fd_crba_into(rb, q, qd, tau, qdd_out, work):
    """Forward dynamics by ``M = crba``, ``h = bias``, ``qdd = M^-1 (tau - h)`` (Cholesky).

    Same result as :func:`aba_into` (to rounding); M (and its Cholesky factor) lives in the
    work buffer's columns ``WORK_COLS .. WORK_COLS + n``.
    """
    n = q.shape[0]
    M = work[:, WORK_COLS : WORK_COLS + n]  # noqa: E203
    _load(work, WORK_Q, q)
    _load(work, WORK_QD, qd)
    crba_in_work(rb, work, M)
    rnea_in_work(rb, work, True, False)
    for i in range(n):
        qdd_out[i] = tau[i] - work[i, WORK_OUT]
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
