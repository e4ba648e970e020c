"""One implementation for compiled and plain-Python code, and reproducible runs.

* ``NUMBA_DISABLE_JIT=1`` runs the very same functions as plain Python; a short paper scenario
  must give the compiled trajectory to 1e-12 (relative to each signal's size: the two differ
  only where libm is reached through different entry points, e.g. LLVM fuses ``sin`` and
  ``cos`` of one angle into one ``sincos`` call).
* :func:`tdsmc.sim.simulate_many` must return, bit for bit, what :func:`tdsmc.simulate` returns
  job by job, and two runs of ``simulate`` must be bit-identical.
* The allocation-free variants the hot loop uses (:func:`tdsmc.plant.rk4_substeps`, the tuple
  kernels of :mod:`tdsmc.robots.fara_at2`, ``control_sample_into``) agree bit for bit with
  the public array functions they share their code with.

No timing here: speed is measured by ``benchmarks/`` (docs/performance.md).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tdsmc import plant, sim
from tdsmc.controllers import REGISTRY, resolve
from tdsmc.resolve import controller_for
from tdsmc.robots import fara_at2 as fa
from tdsmc.scenario import Scenario
from tdsmc.sim import simulate, simulate_many

CONTROLLERS = tuple(REGISTRY)  # proposed, ntsmc, nftsmc, gntsmc, ctc
ARRAYS = ("t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_cmd", "tau_applied")


def short(duration: float = 1.0, **overrides) -> Scenario:
    """The paper scenario cut to ``duration`` seconds (RMSE window shortened to fit)."""
    return Scenario().with_overrides(
        {"time.duration_s": duration, "metrics.rmse_window_s": [0.0, duration], **overrides}
    )


def signals(r) -> dict[str, np.ndarray]:
    out = {k: getattr(r, k) for k in ARRAYS}
    out.update({f"internal_{k}": v for k, v in r.internals.items()})
    return out


def assert_identical(a, b) -> None:
    """Two results with the same arrays to the last bit and the same metadata."""
    sa, sb = signals(a), signals(b)
    assert sa.keys() == sb.keys()
    for k in sa:
        assert sa[k].shape == sb[k].shape, k
        assert np.array_equal(sa[k], sb[k]), k
    for k in ("status", "message", "t_stop", "controller", "controller_params", "plant",
              "scenario_toml", "meta"):  # fmt: skip
        assert getattr(a, k) == getattr(b, k), k


# ------------------------------------------------------------------ compiled vs plain Python

_NO_JIT_SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    from numba import config
    assert config.DISABLE_JIT, "NUMBA_DISABLE_JIT was not honoured"
    from tdsmc.scenario import Scenario
    from tdsmc.sim import simulate
    sc = Scenario().with_overrides({"time.duration_s": 0.3, "metrics.rmse_window_s": [0.0, 0.3]})
    out = {}
    for c in sys.argv[2:]:
        r = simulate(sc, c)
        assert r.ok, (c, r.message)
        for k in ("q", "qd", "tau_cmd", "tau_applied"):
            out[f"{c}/{k}"] = getattr(r, k)
        for k, v in r.internals.items():
            out[f"{c}/internal_{k}"] = v
    np.savez(sys.argv[1], **out)
    """
)


def test_plain_python_run_matches_compiled(tmp_path):
    """Every controller, 0.3 s of the paper scenario, with NUMBA_DISABLE_JIT=1 in a subprocess."""
    path = tmp_path / "nojit.npz"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run(
        [sys.executable, "-c", _NO_JIT_SCRIPT, str(path), *CONTROLLERS],
        env=env,
        check=True,
        timeout=600,
    )
    sc = short(0.3)
    with np.load(path) as z:
        plain = {k: z[k] for k in z.files}
    for c in CONTROLLERS:
        r = simulate(sc, c)
        compiled = {k: getattr(r, k) for k in ("q", "qd", "tau_cmd", "tau_applied")}
        compiled.update({f"internal_{k}": v for k, v in r.internals.items()})
        for k, v in compiled.items():
            p = plain[f"{c}/{k}"]
            assert p.shape == v.shape, (c, k)
            scale = max(1.0, float(np.abs(v).max()))
            np.testing.assert_allclose(p, v, rtol=0.0, atol=1e-12 * scale, err_msg=f"{c}/{k}")


# --------------------------------------------------------------------- batch and determinism


def test_two_runs_are_bit_identical():
    sc = short(1.0)
    for c in CONTROLLERS:
        assert_identical(simulate(sc, c), simulate(sc, c))


def test_simulate_many_matches_one_by_one():
    sc = short(1.0)
    other = short(0.5, **{"initial.q_offset_rad": [0.05, -0.05, 0.05]})
    jobs = [(sc, c) for c in CONTROLLERS]
    jobs += [
        {"scenario": sc, "controller": "proposed", "substeps": 3},
        (other, "ntsmc"),
        {"scenario": other, "controller": resolve("gntsmc")},
        (sc, "proposed", "closed-form", 1),
    ]
    expected = [simulate(*sim._job_args(j, i)) for i, j in enumerate(jobs)]
    for n_workers in (None, 1, 2, 3):
        got = simulate_many(jobs, n_workers=n_workers)
        assert len(got) == len(jobs)
        for a, b in zip(got, expected):
            assert_identical(a, b)


def test_simulate_many_reports_bad_jobs():
    with pytest.raises(ValueError, match=r"jobs\[1\]: unknown key"):
        simulate_many([(short(0.1), "ctc"), {"scenario": short(0.1), "ctrl": "ctc"}])
    with pytest.raises(ValueError, match=r"jobs\[0\]"):
        simulate_many(["proposed"])
    assert simulate_many([]) == []


def test_simulate_many_keeps_failed_runs():
    """A diverging job ends with its status, like simulate; the other jobs are unaffected."""
    sc = short(2.0, **{"divergence.max_abs_q_rad": 0.2})  # |q1| passes 0.2 rad near t = 1.1 s
    jobs = [(sc, "ctc"), (short(2.0), "ctc"), (sc, "proposed")]
    got = simulate_many(jobs, n_workers=2)
    for a, j in zip(got, jobs):
        assert_identical(a, simulate(*j))
    assert [r.status for r in got] == ["diverged", "ok", "diverged"]
    assert 1.0 < got[0].t_stop < 2.0


# --------------------------------------------------- hot-path variants vs the public functions


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3), rng.uniform(-40, 40, 3)


RP = fa.FaraAT2Params().packed()


def test_coriolis_times_qd_is_the_christoffel_sum_bit_for_bit():
    """The expanded C(q, qd) qd adds the non-zero terms of the full double sum in its order."""
    for q, qd, _ in random_states(300, 1):
        dM = fa.mass_matrix_partials(q, RP)
        ref = np.zeros(3)
        for k in range(3):
            acc = 0.0
            for i in range(3):
                for j in range(3):
                    acc += (dM[i, k, j] - 0.5 * dM[k, i, j]) * qd[i] * qd[j]
            ref[k] = acc
        assert np.array_equal(fa.coriolis_times_qd(q, qd, RP), ref)
        bias = fa.bias(q, qd, RP)
        assert np.array_equal(bias, ref + fa.gravity(q, RP))


def test_forward_dynamics_is_solve_of_mass_matrix_bit_for_bit():
    for q, qd, tau in random_states(300, 2):
        M = fa.mass_matrix(q, RP)
        expected = fa.solve_mass(M, tau - fa.bias(q, qd, RP))
        assert np.array_equal(fa.forward_dynamics(q, qd, tau, RP), expected)


DIST = (
    np.array([0, 0, 1, 2], dtype=np.int64),
    np.array([-2.0, 1.0, 0.5, -0.8]),
    np.array([0.5, 1.0, 0.75, 0.25]),
    np.array([0.0, 0.3, 0.0, 1.0]),
)
FRICTION = (np.array([0.5, 0.7, 0.3]), np.array([0.1, 0.2, 0.05]))


def test_plant_accel_is_forward_dynamics_with_friction_and_disturbance():
    for q, qd, tau in random_states(200, 3):
        t = float(np.sum(np.abs(q)))
        u = tau - plant.disturbance(t, 3, *DIST) - plant.friction(qd, *FRICTION)
        expected = fa.forward_dynamics(q, qd, u, RP)
        assert np.array_equal(plant.plant_accel(t, q, qd, tau, RP, *FRICTION, *DIST), expected)


@pytest.mark.parametrize("substeps", [1, 2, 3, 8])
def test_rk4_substeps_equals_repeated_rk4_step(substeps):
    h = 1e-3 / substeps
    for q, qd, tau in random_states(50, 4):
        t = 0.0123
        q_ref, qd_ref = q.copy(), qd.copy()
        for j in range(substeps):
            q_ref, qd_ref = plant.rk4_step(t + j * h, q_ref, qd_ref, tau, h, RP, *FRICTION, *DIST)
        q_in, qd_in = q.copy(), qd.copy()
        plant.rk4_substeps(t, q_in, qd_in, tau, h, substeps, RP, *FRICTION, *DIST)
        assert np.array_equal(q_in, q_ref) and np.array_equal(qd_in, qd_ref)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_control_sample_into_equals_control_sample(name):
    sc = Scenario()
    ctrl = resolve(name)
    li = sim.prepare(sc, ctrl)
    s1, s2 = li.state.copy(), li.state.copy()
    io1, io2 = np.zeros((li.n_int, 3)), np.zeros((li.n_int, 3))
    M0, h0 = np.zeros((3, 3)), np.zeros(3)
    into = sim.control_sample_into_for(li.kernel, li.robot_kind)
    for k, (q, qd, _) in enumerate(random_states(20, 5)):
        q = li.q_ref[k] + 0.01 * q
        args = (k * li.K, q, 0.1 * qd, li.q_ref[k], li.qd_ref[k], li.qdd_ref[k])
        tc1, ta1, tc2, ta2 = (np.empty(3) for _ in range(4))
        ok1 = sim.control_sample(li, s1, *args, tc1, ta1, io1)
        ok2 = into(li.p, s2, li.uses_model, li.scales, li.nominal_data, *args, li.tau_max, M0, h0,
                   tc2, ta2, io2)  # fmt: skip
        assert ok1 == ok2
        for a, b in ((s1, s2), (io1, io2), (tc1, tc2), (ta1, ta2)):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ("proposed", "ntsmc", "nftsmc", "gntsmc"))
def test_step_and_make_step_agree(name):
    ctrl = resolve(name)
    tau_max = np.array([35.0, 55.0, 30.0])
    fast = ctrl.make_step(3, tau_max=tau_max)
    st_a = st_b = ctrl.init(3)
    for k, (q, qd, tau) in enumerate(random_states(10, 6)):
        ref = (0.9 * q, 0.8 * qd, 0.01 * tau)
        kw = {"M0": fa.mass_matrix(q, RP), "h0": fa.bias(q, qd, RP)} if ctrl.uses_model else {}
        tau_a, st_a = fast(st_a, k * 1e-3, q, qd, ref, **kw)
        tau_b, st_b = ctrl.step(st_b, k * 1e-3, q, qd, ref, tau_max=tau_max, **kw)
        assert np.array_equal(tau_a, tau_b) and np.array_equal(st_a, st_b)


def test_disturbance_table_holds_the_stage_values():
    K, n_steps = 1e-3, 7
    for substeps in (1, 2, 3):
        h = K / substeps
        table = plant.disturbance_table(K, n_steps, substeps, *DIST)
        assert table.shape == (n_steps - 1, substeps, 3, 3)
        for k in range(n_steps - 1):
            for j in range(substeps):
                t_j = k * K + j * h
                for s, ts in enumerate((t_j, t_j + 0.5 * h, t_j + h)):
                    assert np.array_equal(table[k, j, s], plant.disturbance(ts, 3, *DIST))


@pytest.mark.parametrize("substeps", [1, 2, 5])
def test_tabulated_substeps_equal_evaluated_ones(substeps):
    K = 1e-3
    h = K / substeps
    table = plant.disturbance_table(K, 40, substeps, *DIST)
    for k, (q, qd, tau) in enumerate(random_states(39, 7)):
        qa, qda, qb, qdb = q.copy(), qd.copy(), q.copy(), qd.copy()
        plant.rk4_substeps(k * K, qa, qda, tau, h, substeps, RP, *FRICTION, *DIST)
        plant.rk4_substeps_tabulated(k, qb, qdb, tau, h, substeps, RP, *FRICTION, table)
        assert np.array_equal(qa, qb) and np.array_equal(qda, qdb)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_compiled_loop_equals_a_python_loop_over_the_public_pieces(name):
    """simulate's compiled loop (the controller's kernel bound into it, the tabulated
    disturbance) against a plain loop of ``control_sample`` and ``plant.rk4_substeps``."""
    sc = short(0.05, **{"time.substeps": 3})
    r = simulate(sc, name)
    ctrl = controller_for(sc, name)  # the run's controller (an adaptive law's box filled in)
    li = sim.prepare(sc, ctrl)
    state, q, qd = li.state.copy(), li.q0.copy(), li.qd0.copy()
    io = np.zeros((li.n_int, 3))
    tau_cmd, tau_app = np.empty(3), np.empty(3)
    h = li.K / li.substeps
    for k in range(li.q_ref.shape[0]):
        t = k * li.K
        assert sim.control_sample(li, state, t, q, qd, li.q_ref[k], li.qd_ref[k], li.qdd_ref[k],
                                  tau_cmd, tau_app, io)
        assert np.array_equal(r.q[k], q) and np.array_equal(r.qd[k], qd)
        assert np.array_equal(r.tau_cmd[k], tau_cmd) and np.array_equal(r.tau_applied[k], tau_app)
        for j, sig in enumerate(ctrl.internals):
            assert np.array_equal(r.internals[sig][k], io[j])
        plant.rk4_substeps(t, q, qd, tau_app, h, li.substeps, li.plant_model, li.viscous, li.coulomb,
                           li.d_joint, li.d_amp, li.d_omega, li.d_phase)  # fmt: skip
