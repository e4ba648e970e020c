"""Target 2: one checked controller step called from plain Python, per controller.

    python benchmarks/bench_step.py [--calls N]

For each of proposed, ntsmc, nftsmc, gntsmc, ctc: the function of ``params.make_step(3, ...)``
and ``params.step(...)`` (which looks that function up in a per-object cache), each called
with numpy inputs taken from the paper's reference at t = 1 s; the model-based laws get the
nominal ``M0, h0`` as a user computes them (``fara_at2.mass_matrix``, ``fara_at2.bias``,
outside the timing). Both are the checked step (every length and value checked, the law run on
a copy of the state, the applied torque returned). Every call is timed on its own
(``perf_counter`` around it, so the figure includes ~0.1 us of timer overhead) after a
warm-up; the median and the 10 % / 90 % quantiles are printed. Also, for comparison, the
compiled kernel alone called directly with ready arrays (unchecked, writing into the state it
is given: not an API), and the step given Python lists (the slow path that converts them).
Target: median <= 3 us for ``make_step``'s function and ``params.step``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import add_json_argument, print_header, verdict, write_json

TARGET_S = 3e-6


def per_call(fn, n: int, warmup: int = 500) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(n)
    pc = time.perf_counter
    for i in range(n):
        t0 = pc()
        fn()
        out[i] = pc() - t0
    return out


def fmt(ts: np.ndarray) -> str:
    q10, q50, q90 = np.quantile(ts, [0.1, 0.5, 0.9]) * 1e6
    return f"{q50:6.2f} us ({q10:5.2f}-{q90:5.2f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000, help="timed calls per figure")
    add_json_argument(ap, "bench_step")
    args = ap.parse_args()

    from tdsmc.controllers import resolve
    from tdsmc.reference import make_reference
    from tdsmc.robots import fara_at2
    from tdsmc.scenario import Scenario

    print_header("bench_step: one controller step from plain Python")
    sc = Scenario()
    ref = make_reference(sc)
    rp = sc.robot_model().rp
    K = sc.time.sample_time_s
    tau_max = sc.tau_max_array()
    k = 1000
    q = ref.q[k] + np.array([1e-3, -2e-3, 1e-3])
    qd = ref.qd[k] + np.array([1e-2, 0.0, -1e-2])
    r = (ref.q[k].copy(), ref.qd[k].copy(), ref.qdd[k].copy())
    M0, h0 = fara_at2.mass_matrix(q, rp), fara_at2.bias(q, qd, rp)
    print(f"median (10 %-90 % quantiles) of {args.calls} calls; target: median <= "
          f"{TARGET_S * 1e6:.0f} us")  # fmt: skip
    print(f"{'controller':10s} {'make_step function':>27s} {'params.step':>27s} "
          f"{'kernel alone':>27s} {'lists (slow path)':>27s}")  # fmt: skip
    medians = {}
    for name in ("proposed", "ntsmc", "nftsmc", "gntsmc", "ctc"):
        medians[name] = bench_one(resolve(name), args.calls, K, tau_max, q, qd, r, M0, h0)
    write_json(args, "bench_step", {"median_s": medians})


def bench_one(ctrl, calls, K, tau_max, q, qd, r, M0, h0) -> dict:
    kw = {"M0": M0, "h0": h0} if ctrl.uses_model else {}
    fast = ctrl.make_step(3, sample_time=K, tau_max=tau_max)
    state = ctrl.init(3)
    for _ in range(5):  # a state past the start-up branches (TDE history filled, ...)
        _, state = fast(state, 1.0, q, qd, r, **kw)
    t_fast = per_call(lambda: fast(state, 1.0, q, qd, r, **kw), calls)
    t_step = per_call(
        lambda: ctrl.step(state, 1.0, q, qd, r, sample_time=K, tau_max=tau_max, **kw), calls
    )
    kern = type(ctrl).kernel
    p = np.array(fast.packed_params)  # a writable copy, as the simulator passes it
    st = state.copy()
    tau = np.empty(3)
    io = np.empty((max(len(ctrl.internals), 1), 3))
    M, h = (M0, h0) if ctrl.uses_model else (np.zeros((3, 3)), np.zeros(3))
    t_kern = per_call(lambda: kern(p, st, 1.0, q, qd, *r, M, h, tau, io), calls)
    ql, qdl, rl = q.tolist(), qd.tolist(), tuple(x.tolist() for x in r)
    kwl = {k: v.tolist() for k, v in kw.items()}
    t_list = per_call(lambda: fast(state, 1.0, ql, qdl, rl, **kwl), max(calls // 10, 100))
    ok = np.median(t_fast) <= TARGET_S and np.median(t_step) <= TARGET_S
    print(f"{ctrl.name:10s} {fmt(t_fast):>27s} {fmt(t_step):>27s} {fmt(t_kern):>27s} "
          f"{fmt(t_list):>27s}  {verdict(ok)}")  # fmt: skip
    return {
        "make_step": float(np.median(t_fast)),
        "params_step": float(np.median(t_step)),
        "kernel": float(np.median(t_kern)),
        "lists": float(np.median(t_list)),
    }


if __name__ == "__main__":
    main()
