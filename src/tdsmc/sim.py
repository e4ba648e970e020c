"""The discrete-time closed loop: controller at the sampling period with zero-order hold,
saturation between controller and plant, plant by fixed-step RK4 substeps.

At each sample ``t_k = k K`` (``k = 0 .. n-1``):

1. the state ``(q_k, qd_k)`` is checked (finite, inside the divergence bounds);
2. the controller computes ``tau_cmd_k`` from ``(t_k, q_k, qd_k)`` and the reference;
3. ``tau_applied_k = sat(tau_cmd_k)`` (eq. 33) is held over ``[t_k, t_k+1)``;
4. the plant (eq. 25 with friction and disturbance) advances by ``substeps`` RK4 steps.

The loop for the closed-form plant is one compiled function (:func:`run_closed_form`); the
MuJoCo plant runs the same compiled controller sample (:func:`control_sample_into`) from a
Python loop around ``mj_step``. :func:`simulate_many` runs many closed loops on all cores.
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
from .controllers import ControllerParams
from .controllers.common import saturate
from .controllers.ctc import ctc_kernel
from .controllers.gntsmc import gntsmc_kernel
from .controllers.nftsmc import nftsmc_kernel
from .controllers.ntsmc import ntsmc_kernel
from .controllers.proposed import proposed_kernel
from .plant import disturbance_table, rk4_substeps_tabulated
from .reference import initial_state, make_reference
from .result import Result
from .robots import fara_at2 as _fara

STATUS = {0: "ok", 1: "nonfinite", 2: "diverged", 3: "nonfinite"}
PLANTS = ("closed-form", "mujoco")


@njit_inline
def _dispatch(kid, p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau, io):
    """Run the kernel of controller ``kid`` (its ``kernel_id``). :func:`run_closed_form` has
    its own copy of this branch (tests/test_jit_equivalence.py checks that they agree)."""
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


@njit_inline
def nominal_model(scales, rp, q, qd, M0, h0):
    """Fill ``M0 = s_M M(q)`` and ``h0 = s_C C(q, qd) qd + s_G G(q)`` (the nominal J0 and
    V0 qd + G0 of the model-based laws) in place, ``scales = (s_M, s_C, s_G)``."""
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
def control_sample_into(kid, p, state, uses_model, scales, rp, t, q, qd, q_ref, qd_ref, qdd_ref,
                        tau_max, M0, h0, tau_cmd, tau_app, io):  # fmt: skip
    """:func:`control_sample` with caller-provided ``M0`` (n, n) and ``h0`` (n) work arrays.

    For a law that uses the nominal model they are overwritten with it; otherwise they are
    passed to the kernel as they are (the simulator keeps them at zero). Allocates nothing.
    """
    n = q.shape[0]
    if uses_model:
        nominal_model(scales, rp, q, qd, M0, h0)
    _dispatch(kid, p, state, t, q, qd, q_ref, qd_ref, qdd_ref, M0, h0, tau_cmd, io)
    for i in range(n):
        if not np.isfinite(tau_cmd[i]):
            return False
    saturate(tau_cmd, tau_max, tau_app)
    return True


@njit
def control_sample(kid, p, state, uses_model, scales, rp, t, q, qd, q_ref, qd_ref, qdd_ref,
                   tau_max, tau_cmd, tau_app, io):  # fmt: skip
    """One controller sample with the nominal model (J0 = s_M M, V0 qd + G0 = s_C C qd + s_G G)
    evaluated when the law needs it, followed by saturation (eq. 33). Returns False when the
    commanded torque is not finite."""
    n = q.shape[0]
    M0 = np.zeros((n, n))
    h0 = np.zeros(n)
    return control_sample_into(kid, p, state, uses_model, scales, rp, t, q, qd, q_ref, qd_ref,
                               qdd_ref, tau_max, M0, h0, tau_cmd, tau_app, io)  # fmt: skip


@njit_inline
def _state_status(q, qd, max_q, max_qd):
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(qd[i])):
            return 1
        if abs(q[i]) > max_q or abs(qd[i]) > max_qd:
            return 2
    return 0


@njit
def run_closed_form(kid, p, state, uses_model, scales, rp, q0, qd0, q_ref, qd_ref, qdd_ref, K,
                    substeps, tau_max, viscous, coulomb, dist, max_q, max_qd, out_q, out_qd,
                    out_tau_cmd, out_tau_app, out_int):  # fmt: skip
    """The whole closed loop on the closed-form plant; returns ``(status_code, n_valid)``.

    ``dist`` is the disturbance at the RK4 stage times, :func:`tdsmc.plant.disturbance_table`.

    Writes samples ``0 .. n_valid-1`` of the output arrays (``out_int`` has shape
    ``(n_internals, n_steps, n)``, one contiguous block per internal signal); status 0 ok,
    1 non-finite state, 2 diverged state, 3 non-finite controller output (at sample ``n_valid``).
    Allocates only a few work vectors: the plant and the nominal model run on tuples in
    registers (:mod:`tdsmc.plant`), and the glue functions are inlined.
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
            nominal_model(scales, rp, q, qd, M0, h0)
        # the dispatch of _dispatch, written out: numba inlines each kernel here directly, without
        # the extra reference counting of inlining _dispatch's own array parameters (~7 %)
        if kid == 0:
            ctc_kernel(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)
        elif kid == 1:
            proposed_kernel(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)
        elif kid == 2:
            ntsmc_kernel(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)
        elif kid == 3:
            nftsmc_kernel(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)
        elif kid == 4:
            gntsmc_kernel(p, state, t, q, qd, qr, qdr, qddr, M0, h0, tau_cmd, io)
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
        rk4_substeps_tabulated(k, q, qd, tau_app, h, substeps, rp, viscous, coulomb, dist)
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
    q0, qd0 = initial_state(scenario, ref)
    return LoopInputs(
        kid=controller.kernel_id,
        p=controller.pack(n, K, tau_max),
        state=controller.init(n),
        uses_model=bool(controller.uses_model),
        scales=scales,
        rp=robot.rp,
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
    )


def _alloc(li: LoopInputs):
    n_steps, n = li.q_ref.shape
    return (np.zeros((n_steps, n)), np.zeros((n_steps, n)), np.zeros((n_steps, n)),
            np.zeros((n_steps, n)), np.zeros((li.n_int, n_steps, n)))  # fmt: skip


@functools.lru_cache(maxsize=8)
def _cached_disturbance_table(K, n_steps, substeps, d_joint, d_amp, d_omega, d_phase):
    table = disturbance_table(K, n_steps, substeps, np.frombuffer(d_joint, dtype=np.int64),
                              *(np.frombuffer(a) for a in (d_amp, d_omega, d_phase)))  # fmt: skip
    table.flags.writeable = False
    return table


def stage_disturbances(li: LoopInputs) -> np.ndarray:
    """The disturbance table of ``li`` (:func:`tdsmc.plant.disturbance_table`), cached: every run
    with the same time grid, substeps and disturbance terms shares one read-only table."""
    return _cached_disturbance_table(
        float(li.K), int(li.q_ref.shape[0]), int(li.substeps),
        *(np.ascontiguousarray(a).tobytes() for a in (li.d_joint.astype(np.int64), li.d_amp,
                                                       li.d_omega, li.d_phase)),
    )  # fmt: skip


def _run_closed_form(li: LoopInputs, dist: np.ndarray | None = None):
    if dist is None:
        dist = stage_disturbances(li)
    out = _alloc(li)
    code, n_valid = run_closed_form(
        li.kid, li.p, li.state.copy(), li.uses_model, li.scales, li.rp, li.q0, li.qd0, li.q_ref,
        li.qd_ref, li.qdd_ref, li.K, li.substeps, li.tau_max, li.viscous, li.coulomb, dist,
        li.max_q, li.max_qd, *out,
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
    M0, h0 = np.zeros((n, n)), np.zeros(n)
    io = np.zeros((li.n_int, n))
    for k in range(n_steps):
        t = k * li.K
        st = _state_status(q, qd, li.max_q, li.max_qd)
        if st != 0:
            return st, k, (out_q, out_qd, out_tc, out_ta, out_int)
        ok = control_sample_into(li.kid, li.p, state, li.uses_model, li.scales, li.rp, t, q, qd,
                                 li.q_ref[k], li.qd_ref[k], li.qdd_ref[k], li.tau_max, M0, h0,
                                 tau_cmd, tau_app, io)  # fmt: skip
        if not ok:
            return 3, k, (out_q, out_qd, out_tc, out_ta, out_int)
        out_q[k], out_qd[k], out_tc[k], out_ta[k], out_int[:, k] = q, qd, tau_cmd, tau_app, io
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
    ``substeps`` overrides the scenario's RK4 substeps per sample (an integer in 1..1000, like
    ``[time] substeps``). For many runs at once, see :func:`simulate_many`.

    Everything is checked first by :func:`tdsmc.scenario.preflight` (the same checks as
    ``tdsmc check``): any problem raises one :class:`~tdsmc.scenario.ScenarioError` listing
    them all, before any work.
    """
    job, ref = _resolve_job(scenario, controller, plant, substeps)
    return _run_job(job, ref)


def _resolve_job(scenario, controller, plant, substeps):
    """Pre-flight one job: ``((scenario, controller, plant, substeps), reference)``."""
    from .scenario import preflight

    # one plant per job: a sequence here is reported as a wrong value, not taken as several
    pf = preflight(scenario, controller, plant if isinstance(plant, str) else [plant], substeps)
    return (pf.scenario, pf.controller, plant, pf.substeps), pf.reference


def _run_job(job, ref, scenario_toml=None, dist=None) -> Result:
    scenario, ctrl, plant, substeps = job
    li = prepare(scenario, ctrl, ref=ref, substeps=substeps)
    t0 = time.perf_counter()
    if plant == "closed-form":
        code, n_valid, out = _run_closed_form(li, dist)
    else:
        code, n_valid, out = _run_mujoco(li, scenario.robot_model().params)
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
        meta={"substeps": li.substeps, "seed": scenario.seed},
    )  # fmt: skip
