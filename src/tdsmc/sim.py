"""The discrete-time closed loop: controller at the sampling period with zero-order hold,
saturation between controller and plant, plant by fixed-step RK4 substeps.

At each sample ``t_k = k K`` (``k = 0 .. n-1``):

1. the state ``(q_k, qd_k)`` is checked (finite, inside the divergence bounds);
2. the controller computes ``tau_cmd_k`` from ``(t_k, q_k, qd_k)`` and the reference;
3. ``tau_applied_k = sat(tau_cmd_k)`` (eq. 33) is held over ``[t_k, t_k+1)``;
4. the plant (eq. 25 with friction and disturbance) advances by ``substeps`` RK4 steps.

The loop is written once (:func:`_closed_loop`) and compiled per controller kernel and robot
kind (:func:`closed_loop`); with sensor or actuator models on (``[sensors]``, ``[actuator]``;
docs/sensors.md) its variant :func:`_closed_loop_sensed` runs instead, so that the paper's run
keeps its code and its bits; the MuJoCo plant runs the same compiled controller sample
(:func:`control_sample_into_for`) from a Python loop around ``mj_step``. :func:`simulate_many` runs many closed loops on all cores.
See docs/performance.md for what the compiled loop costs and why it is written as it is.
"""

from __future__ import annotations

import functools
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ._jit import njit, njit_inline
from ._specialise import source_tag, specialise
from .controllers import ControllerParams, ProposedParams, resolve
from .controllers.common import saturate
from .plant import (
    disturbance_table,
    rk4_substeps_tabulated,
    rk4_substeps_tree,
    tree_plant_data,
    true_plant,
)
from .reference import initial_state, make_reference
from .result import Result
from .robots import fara_at2 as _fara
from .robots import rbd as _rbd
from .sensors import (
    actuator_input_into,
    delayed_into,
    lag_stages_into,
    lag_step_means_into,
    measure_into,
    random_disturbance_table,
    sensing_for,
)

STATUS = {0: "ok", 1: "nonfinite", 2: "diverged", 3: "nonfinite"}
PLANTS = ("closed-form", "mujoco")


# ----------------------------------------------------------------- one loop, specialised
#
# The closed loop is written once, as the plain-Python template :func:`_closed_loop` below. It
# calls three functions by global name: ``KERNEL`` (the controller's compiled law,
# ``ControllerParams.kernel``), ``NOMINAL_MODEL`` (the nominal M0, h0 of the model-based laws)
# and ``PLANT_SUBSTEPS`` (the plant's RK4 substeps over one sample). :func:`closed_loop` binds
# them and compiles one copy of the template per (controller kernel, robot kind): numba inlines
# the three functions into that copy, so there is no branch on the controller at run time and
# nothing to edit here when a controller or a robot kind is added (docs/extending.md).
#
# Why not pass the kernel as an argument? Numba accepts a compiled function as an argument
# (and as a closure variable), but then its on-disk cache never hits: the cache key holds the
# function's type, whose identity differs in every process, so every process would recompile
# the loop (10-30 s). Binding by global name under a distinct ``__qualname__`` per
# specialisation gives each copy its own cache entry, which loads in milliseconds.


_source_tag = source_tag
_specialise = specialise


@njit_inline
def nominal_model(scales, rp, q, qd, M0, h0):
    """Fill ``M0 = s_M M(q)`` and ``h0 = s_C C(q, qd) qd + s_G G(q)`` (the nominal J0 and
    V0 qd + G0 of the model-based laws) in place, ``scales = (s_M, s_C, s_G)``; the FARA AT2's
    closed form (``rp`` its parameter vector)."""
    m00, m11, m12, m22, c0, c1, c2, g1, g2 = _fara.dynamics_scalars(
        _fara.as3(q), _fara.as3(qd), _fara.rp_tuple(rp)
    )
    s_m, s_c, s_g = scales[0], scales[1], scales[2]
    M0[0, 0] = s_m * m00
    M0[0, 1] = s_m * 0.0
    M0[0, 2] = s_m * 0.0
    M0[1, 0] = s_m * 0.0
    M0[1, 1] = s_m * m11
    M0[1, 2] = s_m * m12
    M0[2, 0] = s_m * 0.0
    M0[2, 1] = s_m * m12
    M0[2, 2] = s_m * m22
    h0[0] = s_c * c0 + s_g * 0.0
    h0[1] = s_c * c1 + s_g * g1
    h0[2] = s_c * c2 + s_g * g2


@njit_inline
def nominal_model_tree(scales, data, q, qd, M0, h0):
    """:func:`nominal_model` for any arm: ``M0 = s_M M(q)`` (CRBA), ``h0 = s_C C(q, qd) qd +
    s_G G(q)`` (two RNEA passes: the bias and the gravity) from the compiled tree of
    :mod:`tdsmc.robots.rbd`; ``data = (rb, work, scratch)`` (:func:`tdsmc.plant.tree_plant_data`
    of the nominal model). A zero scale skips its term (``model_terms = "gravity"``)."""
    rb = data[0]
    work = data[1]
    sc = data[2]
    n = q.shape[0]
    s_m, s_c, s_g = scales[0], scales[1], scales[2]
    if s_m != 0.0:
        _rbd.crba_into(rb, q, M0, work)
        for i in range(n):
            for j in range(n):
                M0[i, j] = s_m * M0[i, j]
    else:
        for i in range(n):
            for j in range(n):
                M0[i, j] = 0.0
    g = sc[0]
    _rbd.gravity_into(rb, q, g, work)
    if s_c != 0.0:
        b = sc[1]
        _rbd.bias_into(rb, q, qd, b, work)
        for i in range(n):
            h0[i] = s_c * (b[i] - g[i]) + s_g * g[i]
    else:
        for i in range(n):
            h0[i] = s_g * g[i]


#: robot kind -> (nominal-model function, plant-substeps function) bound into the loop. Each
#: pair shares one calling convention: ``NOMINAL_MODEL(scales, model, q, qd, M0, h0)`` and
#: ``PLANT_SUBSTEPS(k, q, qd, tau_applied, h, substeps, model, viscous, coulomb, dist)`` with
#: ``model`` the robot's data as the loop receives it: the FARA AT2's parameter vector for its
#: closed form (the fast path of the paper's scenario), the tuple of arrays of
#: :func:`tdsmc.plant.tree_plant_data` for any arm (``"tree"``).
ROBOT_KINDS: dict[str, tuple] = {
    "fara_at2": (nominal_model, rk4_substeps_tabulated),
    "tree": (nominal_model_tree, rk4_substeps_tree),
}


def _closed_loop(p, state, uses_model, scales, plant_model, nominal_data, q0, qd0, q_ref, qd_ref,
                 qdd_ref, K, substeps, tau_max, viscous, coulomb, dist, max_q, max_qd, out_q,
                 out_qd, out_tau_cmd, out_tau_app, out_int):  # fmt: skip
    """The whole closed loop; returns ``(status_code, n_valid)``.

    ``plant_model`` is the true plant's data, ``nominal_data`` the model-based laws' nominal
    model (``scales`` = (s_M, s_C, s_G) applied to it); ``dist`` the disturbance at the RK4
    stage times, :func:`tdsmc.plant.disturbance_table`.

    Writes samples ``0 .. n_valid-1`` of the output arrays (``out_int`` has shape
    ``(n_internals, n_steps, n)``, one contiguous block per internal signal); status 0 ok,
    1 non-finite state, 2 diverged state, 3 non-finite controller output (at sample ``n_valid``).
    Allocates only a few work vectors; the controller kernel, the nominal model and the plant
    are inlined (see :func:`closed_loop`).
    """
    n_steps = q_ref.shape[0]
    n = q0.shape[0]
    q = q0.copy()
    qd = qd0.copy()
    h = K / substeps
    tau_cmd = np.empty(n)
    tau_app = np.empty(n)
    M0 = np.zeros((n, n))
    h0 = np.zeros(n)
    n_int = out_int.shape[0]
    io = np.zeros((n_int, n))
    qr = np.empty(n)
    qdr = np.empty(n)
    qddr = np.empty(n)
    for k in range(n_steps):
        t = k * K
        st = _state_status(q, qd, max_q, max_qd)
        if st != 0:
            return st, k
        for i in range(n):
            qr[i] = q_ref[k, i]
            qdr[i] = qd_ref[k, i]
            qddr[i] = qdd_ref[k, i]
        if uses_model:
            NOMINAL_MODEL(scales, nominal_data, q, qd, M0, h0)  # noqa: F821 (bound per copy)
        KERNEL(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)  # noqa: F821
        bad = False
        for i in range(n):
            if not np.isfinite(tau_cmd[i]):
                bad = True
        if bad:
            return 3, k
        saturate(tau_cmd, tau_max, tau_app)
        for i in range(n):
            out_q[k, i] = q[i]
            out_qd[k, i] = qd[i]
            out_tau_cmd[k, i] = tau_cmd[i]
            out_tau_app[k, i] = tau_app[i]
            for j in range(n_int):
                out_int[j, k, i] = io[j, i]
        if k == n_steps - 1:
            break
        PLANT_SUBSTEPS(k, q, qd, tau_app, h, substeps, plant_model, viscous, coulomb, dist)  # noqa: F821
    return 0, n_steps


def _closed_loop_sensed(p, state, uses_model, scales, plant_model, nominal_data, q0, qd0, q_ref,
                        qd_ref, qdd_ref, K, substeps, tau_max, viscous, coulomb, dist, max_q,
                        max_qd, q_step, pos_noise, vel_noise, finite_difference, meas_delay,
                        act_delay, lag_T, out_q, out_qd, out_tau_cmd, out_tau_app, out_int,
                        out_q_meas, out_qd_meas, out_tau_joint):  # fmt: skip
    """:func:`_closed_loop` with the sensor and actuator models of :mod:`tdsmc.sensors` (run only
    when ``[sensors]`` or ``[actuator]`` has a field on; the plain loop is left as it is).

    At each sample the true state is checked and read by the sensor (:func:`measure_into`,
    into ``out_q_meas[k], out_qd_meas[k]``); the controller (and the model-based laws' nominal
    model) sees the reading of sample ``max(k - meas_delay, 0)``; ``tau_applied = sat(tau_cmd)``
    is what it sends (and, for the proposed law's TDE, the torque it applied). The drive gets
    ``u_k = tau_applied[k - act_delay]`` (0 before); with ``lag_T > 0`` the joint torque follows
    the first-order lag exactly at every RK4 stage (:func:`lag_stages_into`), else it is
    ``u_k`` held. ``out_tau_joint[k]`` is the joint torque at ``t_k``. The plant, the status
    checks and ``out_q, out_qd`` use the true state.
    """
    n_steps = q_ref.shape[0]
    n = q0.shape[0]
    q = q0.copy()
    qd = qd0.copy()
    h = K / substeps
    tau_cmd = np.empty(n)
    tau_app = np.empty(n)
    M0 = np.zeros((n, n))
    h0 = np.zeros(n)
    n_int = out_int.shape[0]
    io = np.zeros((n_int, n))
    qr = np.empty(n)
    qdr = np.empty(n)
    qddr = np.empty(n)
    q_seen = np.empty(n)
    qd_seen = np.empty(n)
    u = np.empty(n)
    lag = np.zeros(n)  # the joint torque of the lag, from 0
    zero = np.zeros(n)
    buf = np.zeros((1, substeps, 3, n))
    has_lag = lag_T > 0.0
    for k in range(n_steps):
        t = k * K
        st = _state_status(q, qd, max_q, max_qd)
        if st != 0:
            return st, k
        measure_into(k, q, qd, K, q_step, pos_noise, vel_noise, finite_difference, out_q_meas,
                     out_qd_meas)  # fmt: skip
        delayed_into(k, meas_delay, out_q_meas, q_seen)
        delayed_into(k, meas_delay, out_qd_meas, qd_seen)
        for i in range(n):
            qr[i] = q_ref[k, i]
            qdr[i] = qd_ref[k, i]
            qddr[i] = qdd_ref[k, i]
        if uses_model:
            NOMINAL_MODEL(scales, nominal_data, q_seen, qd_seen, M0, h0)  # noqa: F821
        KERNEL(p, state, t, q_seen, qd_seen, qr, qdr, qddr, M0, h0, tau_cmd, io)  # noqa: F821
        bad = False
        for i in range(n):
            if not np.isfinite(tau_cmd[i]):
                bad = True
        if bad:
            return 3, k
        saturate(tau_cmd, tau_max, tau_app)
        for i in range(n):
            out_q[k, i] = q[i]
            out_qd[k, i] = qd[i]
            out_tau_cmd[k, i] = tau_cmd[i]
            out_tau_app[k, i] = tau_app[i]
            for j in range(n_int):
                out_int[j, k, i] = io[j, i]
        actuator_input_into(k, act_delay, out_tau_app, u)
        for i in range(n):
            out_tau_joint[k, i] = lag[i] if has_lag else u[i]
        if k == n_steps - 1:
            break
        if has_lag:
            lag_stages_into(k, u, lag, lag_T, h, substeps, dist, buf)
            PLANT_SUBSTEPS(0, q, qd, zero, h, substeps, plant_model, viscous, coulomb, buf)  # noqa: F821
        else:
            PLANT_SUBSTEPS(k, q, qd, u, h, substeps, plant_model, viscous, coulomb, dist)  # noqa: F821
    return 0, n_steps


def _control_sample_into(p, state, uses_model, scales, nominal_data, t, q, qd, q_ref, qd_ref,
                         qdd_ref, tau_max, M0, h0, tau_cmd, tau_app, io):  # fmt: skip
    """One controller sample with caller-provided ``M0`` (n, n) and ``h0`` (n) work arrays:
    the nominal model (J0 = s_M M, V0 qd + G0 = s_C C qd + s_G G) when the law uses it, the
    law, saturation (eq. 33). Returns False when the commanded torque is not finite.

    For a law that uses the nominal model ``M0, h0`` are overwritten with it; otherwise they
    are passed to the kernel as they are (the simulator keeps them at zero). Allocates nothing.
    """
    n = q.shape[0]
    if uses_model:
        NOMINAL_MODEL(scales, nominal_data, q, qd, M0, h0)  # noqa: F821 (bound per copy)
    KERNEL(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_cmd, io)  # noqa: F821
    for i in range(n):
        if not np.isfinite(tau_cmd[i]):
            return False
    saturate(tau_cmd, tau_max, tau_app)
    return True


_LOOPS: dict = {}


def _bound(template, kernel, robot_kind: str, compile_with):
    key = (template.__name__, kernel, robot_kind)
    fn = _LOOPS.get(key)
    if fn is None:
        try:
            nominal, substeps_fn = ROBOT_KINDS[robot_kind]
        except KeyError:
            raise ValueError(
                f"robot kind: got {robot_kind!r}; expected one of {', '.join(ROBOT_KINDS)}"
            ) from None
        tag = f"{_source_tag(kernel)}__{robot_kind}"
        fn = _specialise(template, tag, compile_with, KERNEL=kernel, NOMINAL_MODEL=nominal,
                         PLANT_SUBSTEPS=substeps_fn)  # fmt: skip
        _LOOPS[key] = fn
    return fn


def closed_loop(kernel, robot_kind: str = "fara_at2"):
    """The compiled closed loop for controller ``kernel`` on a robot of kind ``robot_kind``
    (:data:`ROBOT_KINDS`): :func:`_closed_loop` with the three functions bound, compiled on
    first use (or loaded from numba's cache) and kept for the process."""
    return _bound(_closed_loop, kernel, robot_kind, njit)


def closed_loop_sensed(kernel, robot_kind: str = "fara_at2"):
    """The compiled :func:`_closed_loop_sensed` for ``kernel`` on a robot of kind
    ``robot_kind`` (the loop with sensor and actuator models)."""
    return _bound(_closed_loop_sensed, kernel, robot_kind, njit)


def control_sample_into_for(kernel, robot_kind: str = "fara_at2"):
    """The compiled :func:`_control_sample_into` for ``kernel`` (used by the MuJoCo loop)."""
    return _bound(_control_sample_into, kernel, robot_kind, njit)


def control_sample(li, state, t, q, qd, q_ref, qd_ref, qdd_ref, tau_cmd, tau_app, io):
    """One controller sample of the loop prepared in ``li`` (:func:`prepare`), from Python:
    the nominal model when the law uses it, the law, saturation (eq. 33). Updates ``state``
    and writes ``tau_cmd``, ``tau_app``, ``io`` in place; returns False when the commanded
    torque is not finite."""
    n = q.shape[0]
    fn = control_sample_into_for(li.kernel, li.robot_kind)
    return fn(li.p, state, li.uses_model, li.scales, li.nominal_data, t, q, qd, q_ref, qd_ref,
              qdd_ref, li.tau_max, np.zeros((n, n)), np.zeros(n), tau_cmd, tau_app, io)  # fmt: skip


@njit_inline
def _state_status(q, qd, max_q, max_qd):
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(qd[i])):
            return 1
        if abs(q[i]) > max_q or abs(qd[i]) > max_qd:
            return 2
    return 0


@dataclass(frozen=True)
class LoopInputs:
    """Everything the compiled loop needs, prepared from a scenario and a controller."""

    kernel: object
    p: np.ndarray
    state: np.ndarray
    uses_model: bool
    scales: np.ndarray
    robot_kind: str
    plant_model: object
    nominal_data: object
    q0: np.ndarray
    qd0: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    K: float
    substeps: int
    tau_max: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    d_joint: np.ndarray
    d_amp: np.ndarray
    d_omega: np.ndarray
    d_phase: np.ndarray
    max_q: float
    max_qd: float
    n_int: int
    #: the sensor and actuator arrays (:func:`tdsmc.sensors.sensing_for`), None when all off
    sensing: object = None
    #: the random disturbance: ``(seed, std per joint, bandwidth_hz)``, None when off
    random_disturbance: tuple | None = None


def prepare(scenario, controller: ControllerParams, ref=None, substeps=None) -> LoopInputs:
    """Pack a scenario and a controller into the compiled loop's arguments.

    The paper's robot with the plant as described runs on its closed form (robot kind
    ``"fara_at2"``); every other case on the compiled tree (``"tree"``): the true plant is
    :func:`tdsmc.plant.true_plant` (payload, link scales, armature; the damping is added to the
    viscous friction), the model-based laws' nominal model the robot as described (``ctc``:
    the true plant's rigid body, as its exact-model yardstick).
    """
    n = scenario.n_dof
    if ref is None:
        ref = make_reference(scenario)
    K = float(scenario.time.sample_time_s)
    tau_max = scenario.tau_max_array()
    if controller.name == "ctc":
        scales = np.ones(3)  # the reference controller has the exact rigid-body model
    else:
        u = scenario.uncertainty
        scales = np.array([u.inertia_scale, u.coriolis_scale, u.gravity_scale], dtype=np.float64)
    if controller.model_terms == "gravity":  # M0 = 0, h0 = G0 (0 * x is exactly 0 or -0)
        scales = np.array([0.0, 0.0, scales[2]])
    viscous, coulomb = scenario.friction_arrays()
    d_joint, d_amp, d_omega, d_phase = scenario.disturbance_arrays()
    q0, qd0 = initial_state(scenario, ref)
    random_dist = None
    dsec = scenario.disturbance
    if np.any(np.asarray(dsec.random_std_nm, dtype=np.float64)):
        from .sensors import per_joint

        random_dist = (int(scenario.seed), per_joint(dsec.random_std_nm, n),
                       float(dsec.random_bandwidth_hz))  # fmt: skip
    unc = scenario.uncertainty
    if scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints and (
        unc.plant_is_nominal
    ):
        robot_kind = "fara_at2"
        plant_model = nominal_data = scenario.robot_model().rp
    else:
        robot_kind = "tree"
        robot = scenario.robot_info()
        plant_rbd = true_plant(robot, unc)
        plant_model = tree_plant_data(plant_rbd)
        nominal_data = tree_plant_data(plant_rbd if controller.name == "ctc" else robot.rbd)
        viscous = viscous + np.asarray(unc.damping, dtype=np.float64)
    return LoopInputs(
        kernel=type(controller).kernel,
        p=controller.pack(n, K, tau_max),
        state=controller.init(n),
        uses_model=bool(controller.uses_model),
        scales=scales,
        robot_kind=robot_kind,
        plant_model=plant_model,
        nominal_data=nominal_data,
        q0=q0,
        qd0=qd0,
        q_ref=ref.q,
        qd_ref=ref.qd,
        qdd_ref=ref.qdd,
        K=K,
        substeps=int(scenario.time.substeps if substeps is None else substeps),
        tau_max=tau_max,
        viscous=viscous,
        coulomb=coulomb,
        d_joint=d_joint,
        d_amp=d_amp,
        d_omega=d_omega,
        d_phase=d_phase,
        max_q=float(scenario.divergence.max_abs_q_rad),
        max_qd=float(scenario.divergence.max_abs_qd_rad_s),
        n_int=max(len(controller.internals), 1),
        sensing=sensing_for(scenario, n_steps=ref.q.shape[0]),
        random_disturbance=random_dist,
    )


def _alloc(li: LoopInputs):
    n_steps, n = li.q_ref.shape
    return (np.zeros((n_steps, n)), np.zeros((n_steps, n)), np.zeros((n_steps, n)),
            np.zeros((n_steps, n)), np.zeros((li.n_int, n_steps, n)))  # fmt: skip


@functools.lru_cache(maxsize=8)
def _cached_disturbance_table(K, n_steps, substeps, d_joint, d_amp, d_omega, d_phase, n_dof=3,
                              random=None):  # fmt: skip
    table = disturbance_table(K, n_steps, substeps, np.frombuffer(d_joint, dtype=np.int64),
                              *(np.frombuffer(a) for a in (d_amp, d_omega, d_phase)),
                              n_dof)  # fmt: skip
    if random is not None:  # (seed, std bytes, bandwidth): the random band-limited part
        seed, std, bandwidth = random
        table += random_disturbance_table(seed, np.frombuffer(std), bandwidth, K, n_steps,
                                          substeps)  # fmt: skip
    table.flags.writeable = False
    return table


def _random_key(li: LoopInputs):
    rd = li.random_disturbance
    return None if rd is None else (rd[0], np.ascontiguousarray(rd[1]).tobytes(), rd[2])


def _random_stage_table(li: LoopInputs) -> np.ndarray | None:
    """The random disturbance alone at the RK4 stage times (the MuJoCo loops), or None."""
    rd = li.random_disturbance
    if rd is None:
        return None
    return random_disturbance_table(rd[0], rd[1], rd[2], li.K, li.q_ref.shape[0], li.substeps)


def stage_disturbances(li: LoopInputs) -> np.ndarray:
    """The disturbance table of ``li`` (:func:`tdsmc.plant.disturbance_table`, plus the random
    band-limited disturbance of :func:`tdsmc.sensors.random_disturbance_table` when it is on),
    cached: every run with the same time grid, substeps, disturbance terms (and random
    disturbance and seed) shares one read-only table."""
    random = _random_key(li)
    args = (
        float(li.K), int(li.q_ref.shape[0]), int(li.substeps),
        *(np.ascontiguousarray(a).tobytes() for a in (li.d_joint.astype(np.int64), li.d_amp,
                                                       li.d_omega, li.d_phase)),
        int(li.q0.shape[0]),
    )  # fmt: skip
    if random is None:  # the call of the paper's runs, as it was
        return _cached_disturbance_table(*args)
    return _cached_disturbance_table(*args, random)


def _alloc_sensed(li: LoopInputs):
    """The sensed loop's extra outputs: the sensor readings q, qd and the joint torque."""
    n_steps, n = li.q_ref.shape
    return np.zeros((n_steps, n)), np.zeros((n_steps, n)), np.zeros((n_steps, n))


def _run_closed_form(li: LoopInputs, dist: np.ndarray | None = None):
    if dist is None:
        dist = stage_disturbances(li)
    out = _alloc(li)
    sn = li.sensing
    if sn is not None:
        extra = _alloc_sensed(li)
        loop = closed_loop_sensed(li.kernel, li.robot_kind)
        code, n_valid = loop(
            li.p, li.state.copy(), li.uses_model, li.scales, li.plant_model, li.nominal_data,
            li.q0, li.qd0, li.q_ref, li.qd_ref, li.qdd_ref, li.K, li.substeps, li.tau_max,
            li.viscous, li.coulomb, dist, li.max_q, li.max_qd, sn.q_step, sn.pos_noise,
            sn.vel_noise, sn.finite_difference, sn.meas_delay, sn.act_delay, sn.lag_T, *out,
            *extra,
        )  # fmt: skip
        return code, n_valid, out + extra
    loop = closed_loop(li.kernel, li.robot_kind)
    code, n_valid = loop(
        li.p, li.state.copy(), li.uses_model, li.scales, li.plant_model, li.nominal_data, li.q0,
        li.qd0, li.q_ref, li.qd_ref, li.qdd_ref, li.K, li.substeps, li.tau_max, li.viscous,
        li.coulomb, dist, li.max_q, li.max_qd, *out,
    )  # fmt: skip
    return code, n_valid, out


class _MujocoSensing:
    """The sensor and actuator models in the MuJoCo loops (Python loops around ``mj_step``),
    from the same compiled helpers as the closed-form loop (:mod:`tdsmc.sensors`). MuJoCo holds
    ``qfrc_applied`` over each engine step: the lag's joint torque is its exact mean over the
    engine step (:func:`tdsmc.sensors.lag_step_means_into`), the random disturbance is taken at
    the start of each engine step, as the sinusoidal one is."""

    def __init__(self, li: LoopInputs):
        n_steps, n = li.q_ref.shape
        self.li, self.sn, self.rand = li, li.sensing, _random_stage_table(li)
        self.extra = _alloc_sensed(li) if self.sn is not None else ()
        self.on = self.sn is not None or self.rand is not None
        self.q_seen, self.qd_seen, self.u, self.lag = (np.empty(n), np.empty(n), np.empty(n),
                                                       np.zeros(n))  # fmt: skip
        self.sub = np.empty((li.substeps, n))

    def measure(self, k, q, qd):
        """What the controller sees at sample ``k`` (the true state when the sensors are off)."""
        sn = self.sn
        if sn is None:
            return q, qd
        q_m, qd_m = self.extra[0], self.extra[1]
        measure_into(k, q, qd, self.li.K, sn.q_step, sn.pos_noise, sn.vel_noise,
                     sn.finite_difference, q_m, qd_m)  # fmt: skip
        delayed_into(k, sn.meas_delay, q_m, self.q_seen)
        delayed_into(k, sn.meas_delay, qd_m, self.qd_seen)
        return self.q_seen, self.qd_seen

    def joint_torque(self, k, tau_sent):
        """Record the joint torque at ``t_k``; ``tau_sent`` the saturated torques so far."""
        sn = self.sn
        if sn is None:
            self.u[:] = tau_sent[k]
            return
        actuator_input_into(k, sn.act_delay, tau_sent, self.u)
        self.extra[2][k] = self.lag if sn.lag_T > 0.0 else self.u

    def substep_torques(self, k):
        """``(substeps, n)``: the joint torque minus the random disturbance at the start of each
        engine step of sample ``k`` (after :meth:`joint_torque`); advances the lag."""
        li, sn = self.li, self.sn
        if sn is not None and sn.lag_T > 0.0:
            lag_step_means_into(self.u, self.lag, sn.lag_T, li.K / li.substeps, li.substeps,
                                self.sub)  # fmt: skip
        else:
            self.sub[:] = self.u
        if self.rand is not None:
            self.sub -= self.rand[k, :, 0]
        return self.sub


def _mujoco_loop(li: LoopInputs, advance):
    """The sample loop of both MuJoCo plants: status check, measurement
    (:class:`_MujocoSensing`), the compiled controller sample (:func:`control_sample_into_for`),
    the outputs; ``advance(t, tau_applied, sub)`` integrates one sample period from ``t`` with
    the held ``tau_applied`` (or, with sensor/actuator models on, ``sub``: one torque per engine
    step) and returns the new ``(q, qd)``. Returns ``(status_code, n_valid, outputs)``."""
    out_q, out_qd, out_tc, out_ta, out_int = _alloc(li)
    ms = _MujocoSensing(li)
    outs = (out_q, out_qd, out_tc, out_ta, out_int) + ms.extra
    n_steps, n = li.q_ref.shape
    state = li.state.copy()
    q, qd = li.q0.copy(), li.qd0.copy()
    tau_cmd, tau_app = np.empty(n), np.empty(n)
    M0, h0 = np.zeros((n, n)), np.zeros(n)
    io = np.zeros((li.n_int, n))
    sample = control_sample_into_for(li.kernel, li.robot_kind)
    for k in range(n_steps):
        t = k * li.K
        st = _state_status(q, qd, li.max_q, li.max_qd)
        if st != 0:
            return st, k, outs
        q_c, qd_c = ms.measure(k, q, qd)
        ok = sample(li.p, state, li.uses_model, li.scales, li.nominal_data, t, q_c, qd_c,
                    li.q_ref[k], li.qd_ref[k], li.qdd_ref[k], li.tau_max, M0, h0, tau_cmd,
                    tau_app, io)  # fmt: skip
        if not ok:
            return 3, k, outs
        out_q[k], out_qd[k], out_tc[k], out_ta[k], out_int[:, k] = q, qd, tau_cmd, tau_app, io
        if ms.on:
            ms.joint_torque(k, out_ta)
        if k == n_steps - 1:
            break
        q, qd = advance(t, tau_app, ms.substep_torques(k) if ms.on else None)
    return 0, n_steps, outs


def _run_mujoco(li: LoopInputs, robot_params):
    """The FARA AT2's MuJoCo plant (:class:`tdsmc.robots.mujoco_plant.MujocoPlant`)."""
    from .robots.mujoco_plant import MujocoPlant

    plant = MujocoPlant(robot_params, dt_engine=li.K / li.substeps)
    plant.reset(li.q0, li.qd0)
    h = li.K / li.substeps

    def advance(t, tau_app, sub):
        if sub is not None:  # one engine step at a time, each with its own torque
            for j in range(li.substeps):
                q, qd = plant.step(t + j * h, sub[j], 1, li.viscous, li.coulomb, li.d_joint,
                                   li.d_amp, li.d_omega, li.d_phase)  # fmt: skip
            return q, qd
        q, qd = plant.step(t, tau_app, li.substeps, li.viscous, li.coulomb, li.d_joint, li.d_amp,
                           li.d_omega, li.d_phase)  # fmt: skip
        return q.copy(), qd.copy()

    return _mujoco_loop(li, advance)


def mujoco_robot_model(scenario, dt_engine: float):
    """The MuJoCo model of the scenario's true plant: :func:`tdsmc.robots.loader.mujoco_model`
    of its robot (RK4 at ``dt_engine``) with, when ``[uncertainty]`` changes the plant, the
    inertial parameters of :func:`tdsmc.plant.true_plant` written into it: body ``i`` (moved by
    joint ``i``) gets that model's mass, centre of mass and rotational inertia (principal axes),
    the bodies welded to it none (they are merged into it, as Pinocchio merges fixed links),
    and the armature. A forward-dynamics check on random states makes sure the two agree (to
    1e-8), so that a robot whose MuJoCo body frames are not its joint frames is refused rather
    than simulated wrong. MuJoCo's auto-reset is disabled (a blown-up run is reported as such,
    :mod:`tdsmc.robots.mujoco_plant`).
    """
    import mujoco

    from .robots.loader import mujoco_model
    from .robots.mujoco_plant import disable_autoreset

    robot = scenario.robot_info()
    unc = scenario.uncertainty
    m = disable_autoreset(mujoco_model(robot, timestep=dt_engine, integrator="RK4"))
    if unc.plant_is_nominal:
        return m
    tp = true_plant(robot, unc)
    bodies = [int(m.jnt_bodyid[j]) for j in range(m.njnt)]
    eye = np.eye(3)
    for i, b in enumerate(bodies):
        for other in range(1, m.nbody):
            if other != b and int(m.body_weldid[other]) == b:
                m.body_mass[other] = 0.0
                m.body_inertia[other] = 0.0
        mass = float(tp.mass[i])
        c = tp.lever[i] / mass
        i_c = tp.inertia[i] - mass * ((c @ c) * eye - np.outer(c, c))
        w, V = np.linalg.eigh(0.5 * (i_c + i_c.T))
        if np.linalg.det(V) < 0:
            V[:, 0] = -V[:, 0]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(V).reshape(-1))
        m.body_mass[b] = mass
        m.body_ipos[b] = c
        m.body_iquat[b] = quat
        m.body_inertia[b] = w
        if hasattr(m, "body_sameframe"):  # MuJoCo skips ipos/iquat when marked "same frame"
            m.body_sameframe[b] = 0
    m.dof_armature[:] = tp.armature
    _check_mujoco_against_tree(m, tp, robot.source)
    return m


def _check_mujoco_against_tree(m, tree, source) -> None:
    import mujoco

    d = mujoco.MjData(m)
    rb, work = tree.arrays(), _rbd.make_work(tree)
    rng = np.random.default_rng(0)
    n = tree.n_dof
    out = np.empty(n)
    for _ in range(5):
        q, qd, tau = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(m, d)
        _rbd.aba_into(rb, q, qd, tau, out, work)
        err = np.abs(out - d.qacc).max() / max(1.0, np.abs(out).max())
        if not err < 1e-8:
            raise ValueError(
                f"plant = 'mujoco': the [uncertainty] plant changes of {source!r} cannot be "
                f"written into its MuJoCo model (forward dynamics differ by {err:.3g} relative); "
                "use the closed-form plant"
            )


def _run_mujoco_tree(li: LoopInputs, scenario):
    """The MuJoCo plant of any robot: as :meth:`MujocoPlant.step` does for the FARA AT2, before
    each engine step ``qfrc_applied = tau_applied - tau_d(t) - tau_F(qd)``."""
    import mujoco

    from .plant import disturbance, friction
    from .robots.mujoco_plant import quiet_data

    m = mujoco_robot_model(scenario, li.K / li.substeps)
    d = quiet_data(m)
    d.qpos[:] = li.q0
    d.qvel[:] = li.qd0
    mujoco.mj_forward(m, d)
    n = li.q0.shape[0]
    h = li.K / li.substeps
    qfrc = d.qfrc_applied
    dj = li.d_joint.astype(np.int64)

    def advance(t, tau_app, sub):
        for j in range(li.substeps):
            tau_F = friction(d.qvel, li.viscous, li.coulomb)
            tau_d = disturbance(t + j * h, n, dj, li.d_amp, li.d_omega, li.d_phase)
            np.subtract(tau_app if sub is None else sub[j], tau_d, out=qfrc)
            np.subtract(qfrc, tau_F, out=qfrc)  # in place: qfrc is MuJoCo's own array
            mujoco.mj_step(m, d)
        return d.qpos.copy(), d.qvel.copy()

    return _mujoco_loop(li, advance)


def simulate(scenario="paper", controller="proposed", plant: str = "closed-form",
             substeps: int | None = None, *, robot: str | None = None) -> Result:  # fmt: skip
    """Run one closed-loop simulation and return a :class:`~tdsmc.result.Result`.

    ``scenario``: a :class:`~tdsmc.scenario.Scenario`, ``"paper"`` or a path to a TOML file.
    ``robot``: instead of a scenario, a bundled robot name (``"panda"``, ``"ur5"``,
    ``"fara_at2"``) or a URDF / MJCF path: that robot's default scenario
    (:meth:`~tdsmc.scenario.Scenario.for_robot`). ``controller``: a registered name
    (``proposed``, ``ntsmc``, ``nftsmc``, ``gntsmc``, ``ctc``, ``pdg``; with the robot's default
    gains, :func:`tdsmc.gains.default_controller`) or a parameter object (a proposed
    controller's ``J_bar`` must meet the TDE condition, :func:`tdsmc.gains.check_j_bar`).
    ``plant``: ``"closed-form"`` (compiled RK4; the FARA AT2's closed form or any arm's
    compiled rigid-body tree) or ``"mujoco"``. ``substeps`` overrides the scenario's RK4
    substeps per sample (an integer in 1..1000, like ``[time] substeps``). For many runs at
    once, see :func:`simulate_many`.

    Everything is checked first by :func:`tdsmc.scenario.preflight` (the same checks as
    ``tdsmc check``): any problem raises one :class:`~tdsmc.scenario.ScenarioError` listing
    them all, before any work.
    """
    if robot is not None:
        scenario = _robot_scenario(scenario, robot)
    job, ref = _resolve_job(scenario, controller, plant, substeps)
    return _run_job(job, ref)


def _resolve_job(scenario, controller, plant, substeps):
    """Pre-flight one job: ``((scenario, controller, plant, substeps), reference)``."""
    from .scenario import preflight

    # one plant per job: a sequence here is reported as a wrong value, not taken as several
    pf = preflight(scenario, controller, plant if isinstance(plant, str) else [plant], substeps)
    ctrl = controller_for(pf.scenario, controller if isinstance(controller, str) else pf.controller)
    return (pf.scenario, ctrl, plant, pf.substeps), pf.reference


def _robot_scenario(scenario, robot):
    from .scenario import Scenario

    if not (isinstance(scenario, str) and scenario == "paper"):
        raise ValueError("robot: give either a scenario or a robot (its default scenario), not both")
    return Scenario.for_robot(robot)


def controller_for(scenario, controller) -> ControllerParams:
    """The controller a run of ``scenario`` uses: a name gets the robot's default gains
    (:func:`tdsmc.gains.default_controller`; the paper's on the paper's robot); a parameter
    object is used as given, after checking a proposed controller's ``J_bar`` against the TDE
    condition on the scenario's path (:func:`tdsmc.gains.check_j_bar`)."""
    from . import gains

    if isinstance(controller, ControllerParams):
        if isinstance(controller, ProposedParams):
            _checked_j_bar(scenario, tuple(controller.J_bar))
        return controller
    if scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints:
        return resolve(controller)
    return _default_controller_cached(scenario, controller, gains.default_controller)


@functools.lru_cache(maxsize=64)
def _checked_j_bar(scenario, J_bar):
    from . import gains

    return gains.check_j_bar(scenario, J_bar)


@functools.lru_cache(maxsize=64)
def _default_controller_cached(scenario, name, make):
    return make(name, scenario)


def _run_job(job, ref, scenario_toml=None, dist=None) -> Result:
    scenario, ctrl, plant, substeps = job
    li = prepare(scenario, ctrl, ref=ref, substeps=substeps)
    t0 = time.perf_counter()
    if plant == "closed-form":
        code, n_valid, out = _run_closed_form(li, dist)
    else:
        if li.robot_kind == "fara_at2":
            code, n_valid, out = _run_mujoco(li, scenario.robot_model().params)
        else:
            code, n_valid, out = _run_mujoco_tree(li, scenario)
    wall = time.perf_counter() - t0
    return _make_result(scenario, ctrl, plant, li, ref, code, n_valid, out, wall, scenario_toml)


_JOB_KEYS = ("scenario", "controller", "plant", "substeps")


def _job_args(job, index: int) -> tuple:
    """A job of :func:`simulate_many` -> the arguments of :func:`simulate`, in order."""
    from .scenario import ScenarioError, _did_you_mean, _show

    if isinstance(job, dict):
        unknown = [k for k in job if k not in _JOB_KEYS]
        if unknown:
            hints = "".join(_did_you_mean(k, _JOB_KEYS) for k in unknown)
            raise ScenarioError(
                [
                    f"jobs[{index}]: unknown key(s) {', '.join(map(_show, unknown))}{hints}; "
                    f"expected keys among {', '.join(_JOB_KEYS)}"
                ]
            )
        return (job.get("scenario", "paper"), job.get("controller", "proposed"),
                job.get("plant", "closed-form"), job.get("substeps"))  # fmt: skip
    if isinstance(job, (tuple, list)) and 1 <= len(job) <= 4:
        return tuple(job) + ("paper", "proposed", "closed-form", None)[len(job) :]
    raise ScenarioError(
        [
            f"jobs[{index}]: got {_show(job)}; expected a (scenario, controller[, plant"
            f"[, substeps]]) tuple or a dict with keys among {', '.join(_JOB_KEYS)}"
        ]
    )


def _preflight_jobs(jobs):
    """Pre-flight every job of :func:`simulate_many`: ``(specs, {scenario: reference})``, or
    one ScenarioError listing the problems of every job (``jobs[i]: ...``)."""
    from .scenario import ScenarioError

    if isinstance(jobs, (str, bytes, dict)) or not hasattr(jobs, "__iter__"):
        raise ScenarioError(
            [f"jobs: got {type(jobs).__name__}; expected a list of jobs (tuples or dicts)"]
        )
    specs, refs, problems = [], {}, []
    for i, job in enumerate(jobs):
        try:
            spec, ref = _resolve_job(*_job_args(job, i))
        except ScenarioError as exc:
            problems.extend(
                line if line.startswith(f"jobs[{i}]") else f"jobs[{i}]: {line}"
                for line in str(exc).splitlines()
            )
            continue
        specs.append(spec)
        refs.setdefault(spec[0], ref)
    if problems:
        raise ScenarioError(problems)
    return specs, refs


def default_workers() -> int:
    """Number of CPUs this process may run on (the default of :func:`simulate_many`)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def simulate_many(jobs, n_workers: int | None = None) -> list[Result]:
    """Run many independent simulations on all cores; one :class:`Result` per job, in order.

    A job is a ``(scenario, controller)`` pair (optionally followed by ``plant`` and
    ``substeps``, as the positional arguments of :func:`simulate`) or a dict with keys among
    ``scenario``, ``controller``, ``plant``, ``substeps``. Each result is identical, bit for bit,
    to ``simulate(*job)`` (only ``wall_time_s`` differs). Every job is checked first
    (:func:`tdsmc.scenario.preflight`): the problems of all jobs are raised together, as one
    :class:`~tdsmc.scenario.ScenarioError` with lines ``jobs[i]: ...``, before any run starts.

    The reference trajectory is computed once per distinct scenario and the disturbance table
    (:func:`stage_disturbances`) once per distinct scenario and substeps, in the calling
    thread. The jobs then run in a pool of ``n_workers`` threads (default: one per CPU this process may
    use, :func:`default_workers`): the compiled closed loop releases the GIL, so on the
    closed-form plant the threads run truly in parallel; only the short Python parts (packing
    the inputs, building the result) take turns. MuJoCo jobs (``plant="mujoco"``) run their
    Python loop under the GIL and gain little. The first exception raised by a job is re-raised.
    """
    specs, refs = _preflight_jobs(jobs)
    tomls: dict = {}
    dists: dict = {}
    keys = []
    for sc, ctrl, plant, substeps in specs:
        if sc not in tomls:
            tomls[sc] = sc.to_toml()
        key = None
        if plant == "closed-form":
            key = (sc, substeps)
            if key not in dists:
                li = prepare(sc, ctrl, ref=refs[sc], substeps=substeps)
                dists[key] = stage_disturbances(li)
        keys.append(key)
    n = len(specs)
    if n_workers is None:
        n_workers = default_workers()
    n_workers = max(1, min(int(n_workers), n))

    def run(i):
        job = specs[i]
        return _run_job(job, refs[job[0]], tomls[job[0]], dists.get(keys[i]))

    if n_workers <= 1:
        return [run(i) for i in range(n)]
    with ThreadPoolExecutor(max_workers=n_workers, thread_name_prefix="tdsmc") as pool:
        return list(pool.map(run, range(n)))


def _make_result(scenario, ctrl, plant, li, ref, code, n_valid, out, wall,
                 scenario_toml=None) -> Result:  # fmt: skip
    out_q, out_qd, out_tc, out_ta, out_int = out[:5]
    sl = slice(0, n_valid)
    sensed = {}
    sn = li.sensing
    if sn is not None and len(out) > 5:
        q_m, qd_m, tau_j = out[5:]
        if sn.sensors_on:  # what the controller saw: the reading of sample max(k - d, 0)
            seen = np.maximum(np.arange(n_valid) - sn.meas_delay, 0)
            sensed["q_measured"] = q_m[seen]
            sensed["qd_measured"] = qd_m[seen]
        if sn.actuator_on:
            sensed["tau_joint"] = tau_j[sl]
    status = STATUS[code]
    t_grid = ref.t
    t_stop = None
    message = "completed"
    if code != 0:
        t_stop = float(t_grid[n_valid])
        what = {1: "the plant state became non-finite", 2: "the plant state left the divergence "
                f"bounds (|q| > {li.max_q} rad or |qd| > {li.max_qd} rad/s)",
                3: "the controller's torque became non-finite"}[code]  # fmt: skip
        message = f"{status} at t = {t_stop:.6g} s: {what}"
    internals = {}
    for j, name in enumerate(ctrl.internals):
        internals[name] = out_int[j, sl]  # each internal is a contiguous block of out_int
    return Result(
        # t and the reference: read-only views of the cached Reference, shared by every run of
        # the scenario (no copy: a batch of 1000 runs would otherwise hold 1000 copies)
        t=t_grid[sl], q=out_q[sl], qd=out_qd[sl], q_ref=ref.q[sl],
        qd_ref=ref.qd[sl], qdd_ref=ref.qdd[sl], tau_cmd=out_tc[sl],
        tau_applied=out_ta[sl], internals=internals, status=status, message=message,
        t_stop=t_stop, controller=ctrl.name, controller_params=ctrl.table(), plant=plant,
        scenario_toml=scenario.to_toml() if scenario_toml is None else scenario_toml,
        wall_time_s=wall,
        meta={"substeps": li.substeps, "seed": scenario.seed}, **sensed,
    )  # fmt: skip
