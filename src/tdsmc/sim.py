"""The discrete-time closed loop: controller at the sampling period with zero-order hold,
saturation between controller and plant, plant by fixed-step RK4 substeps.

At each sample ``t_k = k K`` (``k = 0 .. n-1``):

1. the state ``(q_k, qd_k)`` is checked (finite, inside the divergence bounds);
2. the controller computes ``tau_cmd_k`` from ``(t_k, q_k, qd_k)`` and the reference;
3. ``tau_applied_k = sat(tau_cmd_k)`` (eq. 33) is held over ``[t_k, t_k+1)``;
4. the plant (eq. 25 with friction and disturbance) advances by ``substeps`` RK4 steps.

The loop for the closed-form plant is one compiled function; the MuJoCo plant runs the same
compiled controller sample (:func:`control_sample`) from a Python loop around ``mj_step``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .controllers import ControllerParams, resolve
from .controllers.common import saturate
from .controllers.ctc import ctc_kernel
from .controllers.gntsmc import gntsmc_kernel
from .controllers.nftsmc import nftsmc_kernel
from .controllers.ntsmc import ntsmc_kernel
from .controllers.proposed import proposed_kernel
from .plant import rk4_step
from .reference import make_reference
from .result import Result
from .robots import fara_at2 as _fara

STATUS = {0: "ok", 1: "nonfinite", 2: "diverged", 3: "nonfinite"}
PLANTS = ("closed-form", "mujoco")


@njit
def _dispatch(kid, p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io):
    if kid == 0:
        ctc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)
    elif kid == 1:
        proposed_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)
    elif kid == 2:
        ntsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)
    elif kid == 3:
        nftsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)
    elif kid == 4:
        gntsmc_kernel(p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io)


@njit
def control_sample(kid, p, state, uses_model, scales, rp, t, q, qd, q_ref, qd_ref, qdd_ref,
                   tau_max, tau_cmd, tau_app, io):  # fmt: skip
    """One controller sample with the nominal model (J0 = s_M M, V0 qd + G0 = s_C C qd + s_G G)
    evaluated when the law needs it, followed by saturation (eq. 33). Returns False when the
    commanded torque is not finite."""
    n = q.shape[0]
    if uses_model:
        M0 = scales[0] * _fara.mass_matrix(q, rp)
        h0 = scales[1] * _fara.coriolis_times_qd(q, qd, rp) + scales[2] * _fara.gravity(q, rp)
    else:
        M0 = np.zeros((n, n))
        h0 = np.zeros(n)
    _dispatch(kid, p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_cmd, io)
    for i in range(n):
        if not np.isfinite(tau_cmd[i]):
            return False
    saturate(tau_cmd, tau_max, tau_app)
    return True


@njit
def _state_status(q, qd, max_q, max_qd):
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(qd[i])):
            return 1
        if abs(q[i]) > max_q or abs(qd[i]) > max_qd:
            return 2
    return 0


@njit
def run_closed_form(kid, p, state, uses_model, scales, rp, q0, qd0, q_ref, qd_ref, qdd_ref, K,
                    substeps, tau_max, viscous, coulomb, d_joint, d_amp, d_omega, d_phase, max_q,
                    max_qd, out_q, out_qd, out_tau_cmd, out_tau_app, out_int):  # fmt: skip
    """The whole closed loop on the closed-form plant; returns ``(status_code, n_valid)``.

    Writes samples ``0 .. n_valid-1`` of the output arrays; status 0 ok, 1 non-finite state,
    2 diverged state, 3 non-finite controller output (at sample ``n_valid``).
    """
    n_steps = q_ref.shape[0]
    n = q0.shape[0]
    q = q0.copy()
    qd = qd0.copy()
    h = K / substeps
    tau_cmd = np.empty(n)
    tau_app = np.empty(n)
    io = np.zeros((out_int.shape[1], n))
    for k in range(n_steps):
        t = k * K
        st = _state_status(q, qd, max_q, max_qd)
        if st != 0:
            return st, k
        ok = control_sample(kid, p, state, uses_model, scales, rp, t, q, qd, q_ref[k], qd_ref[k],
                            qdd_ref[k], tau_max, tau_cmd, tau_app, io)  # fmt: skip
        if not ok:
            return 3, k
        out_q[k] = q
        out_qd[k] = qd
        out_tau_cmd[k] = tau_cmd
        out_tau_app[k] = tau_app
        out_int[k] = io
        if k == n_steps - 1:
            break
        for j in range(substeps):
            q, qd = rk4_step(t + j * h, q, qd, tau_app, h, rp, viscous, coulomb, d_joint, d_amp,
                             d_omega, d_phase)  # fmt: skip
    return 0, n_steps


@dataclass(frozen=True)
class LoopInputs:
    """Everything the compiled loop needs, prepared from a scenario and a controller."""

    kid: int
    p: np.ndarray
    state: np.ndarray
    uses_model: bool
    scales: np.ndarray
    rp: np.ndarray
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


def prepare(scenario, controller: ControllerParams, ref=None, substeps=None) -> LoopInputs:
    """Pack a scenario and a controller into the compiled loop's arguments."""
    robot = scenario.robot_model()
    n = robot.n_dof
    if ref is None:
        ref = make_reference(scenario)
    K = float(scenario.time.sample_time_s)
    tau_max = scenario.tau_max_array()
    if controller.name == "ctc":
        scales = np.ones(3)  # the reference controller has the exact rigid-body model
    else:
        u = scenario.uncertainty
        scales = np.array([u.inertia_scale, u.coriolis_scale, u.gravity_scale], dtype=np.float64)
    viscous, coulomb = scenario.friction_arrays()
    d_joint, d_amp, d_omega, d_phase = scenario.disturbance_arrays()
    return LoopInputs(
        kid=controller.kernel_id,
        p=controller.pack(n, K, tau_max),
        state=controller.init(n),
        uses_model=bool(controller.uses_model),
        scales=scales,
        rp=robot.rp,
        q0=ref.q[0] + np.asarray(scenario.initial.q_offset_rad, dtype=np.float64),
        qd0=np.asarray(scenario.initial.qd_rad_s, dtype=np.float64),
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
    )


def _alloc(li: LoopInputs):
    n_steps, n = li.q_ref.shape
    return (np.zeros((n_steps, n)), np.zeros((n_steps, n)), np.zeros((n_steps, n)),
            np.zeros((n_steps, n)), np.zeros((n_steps, li.n_int, n)))  # fmt: skip


def _run_closed_form(li: LoopInputs):
    out = _alloc(li)
    code, n_valid = run_closed_form(
        li.kid, li.p, li.state.copy(), li.uses_model, li.scales, li.rp, li.q0, li.qd0, li.q_ref,
        li.qd_ref, li.qdd_ref, li.K, li.substeps, li.tau_max, li.viscous, li.coulomb, li.d_joint,
        li.d_amp, li.d_omega, li.d_phase, li.max_q, li.max_qd, *out,
    )  # fmt: skip
    return code, n_valid, out


def _run_mujoco(li: LoopInputs, robot_params):
    from .robots.mujoco_plant import MujocoPlant

    plant = MujocoPlant(robot_params, dt_engine=li.K / li.substeps)
    plant.reset(li.q0, li.qd0)
    out_q, out_qd, out_tc, out_ta, out_int = _alloc(li)
    n_steps, n = li.q_ref.shape
    state = li.state.copy()
    q, qd = li.q0.copy(), li.qd0.copy()
    tau_cmd, tau_app = np.empty(n), np.empty(n)
    io = np.zeros((li.n_int, n))
    for k in range(n_steps):
        t = k * li.K
        st = _state_status(q, qd, li.max_q, li.max_qd)
        if st != 0:
            return st, k, (out_q, out_qd, out_tc, out_ta, out_int)
        ok = control_sample(li.kid, li.p, state, li.uses_model, li.scales, li.rp, t, q, qd,
                            li.q_ref[k], li.qd_ref[k], li.qdd_ref[k], li.tau_max, tau_cmd,
                            tau_app, io)  # fmt: skip
        if not ok:
            return 3, k, (out_q, out_qd, out_tc, out_ta, out_int)
        out_q[k], out_qd[k], out_tc[k], out_ta[k], out_int[k] = q, qd, tau_cmd, tau_app, io
        if k == n_steps - 1:
            break
        q, qd = plant.step(t, tau_app, li.substeps, li.viscous, li.coulomb, li.d_joint, li.d_amp,
                           li.d_omega, li.d_phase)  # fmt: skip
        q, qd = q.copy(), qd.copy()
    return 0, n_steps, (out_q, out_qd, out_tc, out_ta, out_int)


def simulate(scenario="paper", controller="proposed", plant: str = "closed-form",
             substeps: int | None = None) -> Result:  # fmt: skip
    """Run one closed-loop simulation and return a :class:`~tdsmc.result.Result`.

    ``scenario``: a :class:`~tdsmc.scenario.Scenario`, ``"paper"`` or a path to a TOML file.
    ``controller``: a name (``proposed``, ``ntsmc``, ``nftsmc``, ``gntsmc``, ``ctc``) or a
    parameter object. ``plant``: ``"closed-form"`` (compiled RK4) or ``"mujoco"``.
    ``substeps`` overrides the scenario's RK4 substeps per sample.
    """
    from .scenario import Scenario, load_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if plant not in PLANTS:
        raise ValueError(f"plant: got {plant!r}; expected one of {', '.join(PLANTS)}")
    ctrl = resolve(controller)
    ref = make_reference(scenario)
    li = prepare(scenario, ctrl, ref=ref, substeps=substeps)
    t0 = time.perf_counter()
    if plant == "closed-form":
        code, n_valid, out = _run_closed_form(li)
    else:
        code, n_valid, out = _run_mujoco(li, scenario.robot_model().params)
    wall = time.perf_counter() - t0
    return _make_result(scenario, ctrl, plant, li, ref, code, n_valid, out, wall)


def _make_result(scenario, ctrl, plant, li, ref, code, n_valid, out, wall) -> Result:
    out_q, out_qd, out_tc, out_ta, out_int = out
    sl = slice(0, n_valid)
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
        internals[name] = out_int[sl, j, :].copy()
    return Result(
        t=t_grid[sl].copy(), q=out_q[sl], qd=out_qd[sl], q_ref=ref.q[sl].copy(),
        qd_ref=ref.qd[sl].copy(), qdd_ref=ref.qdd[sl].copy(), tau_cmd=out_tc[sl],
        tau_applied=out_ta[sl], internals=internals, status=status, message=message,
        t_stop=t_stop, controller=ctrl.name, controller_params=ctrl.table(), plant=plant,
        scenario_toml=scenario.to_toml(), wall_time_s=wall,
        meta={"substeps": li.substeps, "seed": scenario.seed},
    )  # fmt: skip
