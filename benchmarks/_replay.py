"""A controller's share of a loop sample, measured by replaying a recorded run.

The simulator's compiled loop runs, at every sample, the nominal model when the law uses it
(one CRBA on a tree arm, the FARA AT2's closed form), the law's kernel and the saturation of
eq. (33): :func:`tdsmc.sim.loop.control_sample_into_for`, the function the loops call. Timing
that function from Python (``per_call``) mostly times numba's dispatch of its 17 arguments
(1.5-2 us), which dilutes every ratio towards 1. Here the recorded run's measured states are
fed back, sample after sample, through the same compiled function from a compiled loop: the
controller redoes exactly the work it did in the run (its state depends only on what it was
given), and the replayed commanded torques are compared with the recorded ones, bit for bit,
before any figure is reported (:func:`replay` returns whether they are equal). No plant, no
dispatch: what is left is the controller's cost per sample in the loop.

Ideal sensing only: with sensors on the law sees the measured state, which the Result keeps as
``q_measured``/``qd_measured``; the cost is the same computation, so it is not repeated here.
"""

from __future__ import annotations

import time

import numba
import numpy as np


@numba.njit(cache=False)
def _replay(sample, p, state, uses_model, scales, nominal_data, t, q, qd, q_ref, qd_ref,
            qdd_ref, tau_max, M0, h0, tau_cmd, tau_app, io, tau_out):  # fmt: skip
    n = tau_cmd.shape[0]
    for k in range(t.shape[0]):
        sample(p, state, uses_model, scales, nominal_data, t[k], q[k], qd[k], q_ref[k],
               qd_ref[k], qdd_ref[k], tau_max, M0, h0, tau_cmd, tau_app, io)  # fmt: skip
        for i in range(n):
            tau_out[k, i] = tau_cmd[i]


class Replay:
    """A recorded run of ``controller`` on ``scenario`` (ideal sensing, completed), ready to be
    replayed through the loop's compiled controller sample: :meth:`run` replays it once and
    returns the seconds per sample; :attr:`equal` and :attr:`max_abs_diff` compare the last
    replay's commanded torques with the recorded ones."""

    def __init__(self, scenario, controller, result):
        from tdsmc.sim.inputs import prepare
        from tdsmc.sim.loop import control_sample_into_for

        li = prepare(scenario, controller)
        if li.sensing is not None:
            raise ValueError("replay: ideal sensing only (the law saw the measured state)")
        if not result.ok:
            raise ValueError(f"replay: the run ended {result.status!r}; only a whole run replays")
        self.controller, self.result, self.li = controller, result, li
        self.n = scenario.n_dof
        self.fn = control_sample_into_for(li.kernel, li.robot_kind)
        self.samples = len(result.t)
        self.out = np.empty((self.samples, self.n))

    def run(self) -> float:
        li, r, n = self.li, self.result, self.n
        args = (self.fn, li.p, self.controller.init(n), li.uses_model, li.scales,
                li.nominal_data, r.t, r.q, r.qd, r.q_ref, r.qd_ref, r.qdd_ref, li.tau_max,
                np.zeros((n, n)), np.zeros(n), np.empty(n), np.empty(n),
                np.empty((li.n_int, n)), self.out)  # fmt: skip
        t0 = time.perf_counter()
        _replay(*args)
        return (time.perf_counter() - t0) / self.samples

    @property
    def equal(self) -> bool:
        return bool(np.array_equal(self.out, np.asarray(self.result.tau_cmd), equal_nan=True))

    @property
    def max_abs_diff(self) -> float:
        d = np.abs(self.out - np.asarray(self.result.tau_cmd))
        return float(np.nanmax(d)) if d.size else 0.0


def replay(scenario, controller, result, repeats: int = 7) -> dict:
    """Replay ``result`` (a run of ``controller`` on ``scenario``) ``repeats`` times (after one
    untimed replay, which may compile); returns ``{"best_s", "median_s"}`` (seconds per
    sample), ``"samples"``, ``"equal"`` (the replayed tau_cmd equals the recorded one bit for
    bit) and ``"max_abs_diff"``."""
    rp = Replay(scenario, controller, result)
    rp.run()
    ts = [rp.run() for _ in range(repeats)]
    return {"best_s": float(min(ts)), "median_s": float(np.median(ts)), "samples": rp.samples,
            "equal": rp.equal, "max_abs_diff": rp.max_abs_diff}  # fmt: skip
