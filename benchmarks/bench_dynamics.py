"""Per-call cost of the compiled rigid-body dynamics (``tdsmc.robots.rbd``) for each robot.

    python benchmarks/bench_dynamics.py [--calls N]

For fara_at2, ur5 and panda: ``crba_into``, ``bias_into``, ``gravity_into``, ``aba_into``,
``aba_in_work`` (the same ABA on the vectors in the work buffer: the simulated plant's call) and
``fd_crba_into`` (CRBA + Cholesky + RNEA bias), each called N times from a compiled loop that
perturbs q between calls (what the closed loop sees: no Python per call), and for comparison
the same quantities through Pinocchio called from Python (``pin.crba``, ``pin.nonLinearEffects``,
``pin.aba``; interpreter overhead included). Also the FARA AT2's closed-form forward dynamics.
The last column is the forward-dynamics cost of a 20 s run at 1 kHz with 2 RK4 substeps
(8 calls per control step: 160,000 calls). Aim for the Panda: ~1 us per ABA call, <= 100 ms
per 160,000 (at most 350 ms, the bare MuJoCo loop).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
import pinocchio as pin

from _common import print_header
from tdsmc.robots import fara_at2 as fa
from tdsmc.robots import load_robot, rbd

CALLS_PER_RUN = 160_000


@numba.njit(cache=False)
def _loop_crba(rb, q, M, work, n):
    for _k in range(n):
        q[0] += 1e-9
        rbd.crba_into(rb, q, M, work)
    return M[0, 0]


@numba.njit(cache=False)
def _loop_bias(rb, q, qd, h, work, n):
    for _k in range(n):
        q[0] += 1e-9
        rbd.bias_into(rb, q, qd, h, work)
    return h[0]


@numba.njit(cache=False)
def _loop_gravity(rb, q, g, work, n):
    for _k in range(n):
        q[0] += 1e-9
        rbd.gravity_into(rb, q, g, work)
    return g[0]


@numba.njit(cache=False)
def _loop_aba(rb, q, qd, tau, a, work, n):
    for _k in range(n):
        q[0] += 1e-9
        rbd.aba_into(rb, q, qd, tau, a, work)
    return a[0]


@numba.njit(cache=False)
def _loop_aba_in_work(rb, work, n):
    for _k in range(n):
        work[0, rbd.WORK_Q] += 1e-9
        rbd.aba_in_work(rb, work)
    return work[0, rbd.WORK_OUT]


@numba.njit(cache=False)
def _loop_fd_crba(rb, q, qd, tau, a, work, n):
    for _k in range(n):
        q[0] += 1e-9
        rbd.fd_crba_into(rb, q, qd, tau, a, work)
    return a[0]


@numba.njit(cache=False)
def _loop_fara(q, qd, tau, rp, n):
    rpt = fa.rp_tuple(rp)
    acc = 0.0
    for _k in range(n):
        q[0] += 1e-9
        x = fa.forward_dynamics_scalars(
            (q[0], q[1], q[2]), (qd[0], qd[1], qd[2]), tau[0], tau[1], tau[2], rpt
        )
        acc += x[0]
    return acc


def timed(fn, n: int, repeats: int = 5) -> tuple[float, float]:
    """Best wall-clock and best CPU seconds per call over ``repeats`` runs of ``fn(n)``.

    The CPU time (``time.process_time``) leaves out the time the process waits for a core,
    which on a loaded machine is most of the wall-clock difference.
    """
    fn(100)
    best, best_cpu = np.inf, np.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(n)
        best = min(best, (time.perf_counter() - t0) / n)
        best_cpu = min(best_cpu, (time.process_time() - c0) / n)
    return best, best_cpu


def bench_robot(name: str, n: int, rng) -> None:
    robot = load_robot(name)
    model = robot.rbd
    rb, work, nd = model.arrays(), rbd.make_work(model), model.n_dof
    lo = np.maximum(robot.position_lower, -3.0)
    hi = np.minimum(robot.position_upper, 3.0)
    q = rng.uniform(lo, hi)
    qd = rng.uniform(-1.0, 1.0, nd)
    tau = rng.uniform(-1.0, 1.0, nd) * robot.effort_limit
    M, h, a = np.zeros((nd, nd)), np.zeros(nd), np.zeros(nd)

    def aba_in_work(k):
        work[:, rbd.WORK_Q], work[:, rbd.WORK_QD], work[:, rbd.WORK_IN] = q, qd, tau
        return _loop_aba_in_work(rb, work, k)

    rows = [
        ("crba_into (M)", lambda k: _loop_crba(rb, q, M, work, k)),
        ("bias_into (C qd + G)", lambda k: _loop_bias(rb, q, qd, h, work, k)),
        ("gravity_into (G)", lambda k: _loop_gravity(rb, q, h, work, k)),
        ("aba_into (qdd, ABA)", lambda k: _loop_aba(rb, q, qd, tau, a, work, k)),
        ("aba_in_work (the plant's ABA call)", aba_in_work),
        ("fd_crba_into (qdd, CRBA+Cholesky)", lambda k: _loop_fd_crba(rb, q, qd, tau, a, work, k)),
    ]
    if robot.closed_form is not None:
        rp = robot.closed_form.rp
        rows.append(("closed-form forward dynamics", lambda k: _loop_fara(q, qd, tau, rp, k)))
    pm, pd = robot.pin_model, robot.pin_model.createData()
    pq = robot.pin_q(q)

    def py_loop(f):
        def run(k):
            for _ in range(k):
                f()

        return run

    rows += [
        ("Python -> pin.crba", py_loop(lambda: pin.crba(pm, pd, pq))),
        ("Python -> pin.nonLinearEffects", py_loop(lambda: pin.nonLinearEffects(pm, pd, pq, qd))),
        ("Python -> pin.aba", py_loop(lambda: pin.aba(pm, pd, pq, qd, tau))),
    ]
    for what, fn in rows:
        k = n if not what.startswith("Python") else max(n // 10, 1000)
        t, tc = timed(fn, k)
        print(
            f"{name:<9} {nd:>2}  {what:<34} {t * 1e6:>7.3f} us  {tc * 1e6:>7.3f} us  "
            f"{t * CALLS_PER_RUN * 1e3:>7.1f} ms"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200_000, help="calls per timing (default 200000)")
    args = ap.parse_args()
    n = args.calls
    print_header("Compiled rigid-body dynamics: cost per call")
    print(f"pinocchio {pin.__version__}; best of 5 runs of {n} calls each")
    print()
    head = f"{'robot':<9} {'n':>2}  {'what':<34} {'per call':>10}  {'(CPU)':>10}  {'x 160,000':>10}"
    print(head)
    print("-" * len(head))
    rng = np.random.default_rng(0)
    for name in ("fara_at2", "ur5", "panda"):
        bench_robot(name, n, rng)
        print()


if __name__ == "__main__":
    main()
