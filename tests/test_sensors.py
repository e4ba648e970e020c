"""Sensor and actuator models in the loop (tdsmc.sensors, docs/sensors.md), each checked against
an independent computation: quantisation, noise statistics, finite-difference velocity, the
measurement delay as a shifted sequence, the actuator delay by an open-loop replay of the plant,
the lag against the analytic step response and an independent integration, the random
disturbance against its sum of sinusoids and its std / bandwidth statistically; determinism
across processes and workers; the paper's run untouched when everything is off.

Statistical tolerances are 5 standard errors of the estimate for the sample size used (a false
alarm about once in 3.5 million runs), never tuned numbers.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from tdsmc import Scenario, ScenarioError, simulate, simulate_many
from tdsmc import sim as _sim
from tdsmc.plant import rk4_step
from tdsmc.result import Result
from tdsmc.sensors import (
    Sensing,
    lag_stages_into,
    random_disturbance_lines,
    random_disturbance_table,
    sensing_for,
    stream,
)

SHORT = {"time__duration_s": 0.5, "metrics__rmse_window_s": [0.0, 0.5]}


def _short(**over) -> Scenario:
    return Scenario().with_overrides(**{**SHORT, **over})


def _z(seed, purpose, n_steps, n=3):
    return stream(seed, purpose).standard_normal((n_steps, n))


# ------------------------------------------------------------------------------ off = unchanged


def test_everything_off_runs_the_plain_loop_unchanged():
    sc = Scenario()
    assert sensing_for(sc) is None
    li = _sim.prepare(sc, _sim.controller_for(sc, "proposed"))
    assert li.sensing is None and li.random_disturbance is None
    r = simulate(_short(), "proposed")
    assert r.q_measured is None and r.qd_measured is None and r.tau_joint is None


@pytest.mark.parametrize("kind", ["fara_at2", "tree"])
def test_sensed_loop_with_neutral_models_equals_the_plain_loop_bit_for_bit(kind):
    """The sensed loop with every model neutral (no noise, no quantisation, no delay, no lag)
    computes the plain loop's arithmetic exactly, on both robot kinds."""
    over = {} if kind == "fara_at2" else {"uncertainty__damping": [0.1, 0.2, 0.3]}
    sc = _short(**over)
    li = _sim.prepare(sc, _sim.controller_for(sc, "proposed"))
    assert li.robot_kind == kind
    n_steps, n = li.q_ref.shape
    neutral = Sensing(q_step=np.zeros(n), pos_noise=np.zeros((0, n)), vel_noise=np.zeros((0, n)),
                      finite_difference=False, meas_delay=0, act_delay=0, lag_T=0.0)  # fmt: skip
    code0, n0, plain = _sim._run_closed_form(li)
    code1, n1, sensed = _sim._run_closed_form(_replace(li, sensing=neutral))
    assert (code0, n0) == (code1, n1) == (0, n_steps)
    for a, b in zip(plain, sensed[:5], strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(sensed[5], plain[0]) and np.array_equal(sensed[6], plain[1])
    assert np.array_equal(sensed[7], plain[3])  # the joint torque is the applied torque


def _replace(li, **kw):
    import dataclasses

    return dataclasses.replace(li, **kw)


# ------------------------------------------------------------------------------ sensor models


def test_quantisation_is_round_to_the_encoder_step():
    counts = [2**12, 2**14, 2**10]
    r = simulate(_short(sensors__encoder_counts_per_rev=counts), "proposed")
    step = 2 * np.pi / np.array(counts, dtype=float)
    assert np.array_equal(r.q_measured, np.floor(r.q / step + 0.5) * step)
    # every reading is a whole number of counts and within half a step of the truth
    counts_read = r.q_measured / step
    assert np.abs(counts_read - np.round(counts_read)).max() < 1e-6
    assert (np.abs(r.q_measured - r.q) <= step / 2 * (1 + 1e-12)).all()
    assert np.array_equal(r.qd_measured, r.qd)  # velocity_source = "measured", no noise


def test_position_and_velocity_noise_are_the_seeded_white_gaussian_streams():
    sig_q, sig_v = np.array([1e-4, 2e-4, 5e-5]), 1e-3
    sc = _short(sensors__position_noise_std_rad=list(sig_q), sensors__velocity_noise_std_rad_s=sig_v,
                seed=11)  # fmt: skip
    r = simulate(sc, "proposed")
    N = len(r.t)
    nq, nv = r.q_measured - r.q, r.qd_measured - r.qd
    # exactly the documented streams (SeedSequence(seed).spawn children 0 and 1)
    assert np.allclose(nq, _z(11, "position_noise", N) * sig_q, rtol=0, atol=1e-15)
    assert np.allclose(nv, _z(11, "velocity_noise", N) * sig_v, rtol=0, atol=1e-15)
    children = np.random.SeedSequence(11).spawn(3)
    z0 = np.random.Generator(np.random.PCG64(children[0])).standard_normal((N, 3))
    assert np.allclose(nq, z0 * sig_q, rtol=0, atol=1e-15)
    # statistics: mean, std and lag-1 autocorrelation of white Gaussian noise
    for e, s in ((nq, sig_q), (nv, np.full(3, sig_v))):
        assert (np.abs(e.mean(0)) < 5 * s / np.sqrt(N)).all()
        assert (np.abs(e.std(0) / s - 1) < 5 / np.sqrt(2 * N)).all()
        rho = (e[1:] * e[:-1]).mean(0) / e.var(0)
        assert (np.abs(rho) < 5 / np.sqrt(N)).all()


def test_finite_difference_velocity_of_the_quantised_noisy_position():
    K = 1e-3
    r = simulate(_short(sensors__encoder_counts_per_rev=2**16, sensors__position_noise_std_rad=1e-5,
                        sensors__velocity_source="finite_difference"), "proposed")  # fmt: skip
    qm = r.q_measured
    assert np.array_equal(r.qd_measured[0], np.zeros(3))  # q_m[-1] = q_m[0]
    assert np.array_equal(r.qd_measured[1:], (qm[1:] - qm[:-1]) / K)
    # and the position is the quantised noisy one
    step = 2 * np.pi / 2**16
    noisy = r.q + _z(0, "position_noise", len(r.t)) * 1e-5
    assert np.array_equal(qm, np.floor(noisy / step + 0.5) * step)


@pytest.mark.parametrize("controller", ["proposed", "ntsmc"])
def test_measurement_delay_is_the_shifted_sequence_and_the_controller_uses_it(controller):
    """(ntsmc: a model-based law, whose nominal model must be evaluated at what it sees.)"""
    d, sig = 3, 1e-4
    sc = _short(sensors__position_noise_std_rad=sig, sensors__delay_samples=d, seed=5)
    r = simulate(sc, controller)
    N = len(r.t)
    reading = r.q + _z(5, "position_noise", N) * sig  # the sensor's reading of each sample
    assert np.allclose(r.q_measured[d:], reading[:-d], rtol=0, atol=1e-15)
    assert np.allclose(r.q_measured[:d], reading[0], rtol=0, atol=1e-15)  # held before
    assert np.array_equal(r.qd_measured[d:], r.qd[:-d])
    # the controller's torque is its law of what it saw: replay the law on the recorded inputs
    li = _sim.prepare(sc, _sim.controller_for(sc, controller))
    state = li.state.copy()
    n = 3
    tau_cmd, tau_app, io = np.empty(n), np.empty(n), np.zeros((li.n_int, n))
    for k in range(200):
        assert _sim.control_sample(li, state, k * li.K, r.q_measured[k], r.qd_measured[k],
                                   r.q_ref[k], r.qd_ref[k], r.qdd_ref[k], tau_cmd, tau_app, io)
        assert np.allclose(tau_cmd, r.tau_cmd[k], rtol=1e-12, atol=1e-12), k


# ---------------------------------------------------------------------------- actuator models


def test_actuator_delay_by_open_loop_replay_of_the_plant():
    """With a transport delay of d samples the joint receives tau_applied[k - d] (0 before):
    replaying those torques open loop through the (untabulated) RK4 step gives the run's q."""
    d = 4
    sc = _short(actuator__delay_samples=d)
    r = simulate(sc, "proposed")
    expected = np.vstack([np.zeros((d, 3)), r.tau_applied[:-d]])
    assert np.array_equal(r.tau_joint, expected)
    li = _sim.prepare(sc, _sim.controller_for(sc, "proposed"))
    rp = sc.robot_model().rp
    q, qd = li.q0.copy(), li.qd0.copy()
    h = li.K / li.substeps
    for k in range(len(r.t) - 1):
        assert np.allclose(q, r.q[k], rtol=0, atol=1e-12) and np.allclose(qd, r.qd[k], atol=1e-10)
        for j in range(li.substeps):
            q, qd = rk4_step(k * li.K + j * h, q, qd, expected[k], h, rp, li.viscous, li.coulomb,
                             li.d_joint, li.d_amp, li.d_omega, li.d_phase)  # fmt: skip


def test_lag_stage_torques_are_the_analytic_first_order_step_response():
    T, h, S, n = 3e-3, 5e-4, 2, 2
    u = np.array([1.0, -2.0])
    lag = np.zeros(n)
    dist = np.zeros((1, S, 3, n))
    buf = np.zeros((1, S, 3, n))
    t_sample = S * h
    for k in range(40):
        lag_stages_into(0, u, lag, T, h, S, dist, buf)
        for j in range(S):
            for s in range(3):
                t = k * t_sample + j * h + 0.5 * s * h
                exact = u * (1.0 - math.exp(-t / T))
                assert np.allclose(-buf[0, j, s], exact, rtol=1e-13, atol=1e-15), (k, j, s)
    assert np.allclose(lag, u * (1 - math.exp(-40 * t_sample / T)), rtol=1e-13)


def _lag_run_error(substeps: int, T: float = 2e-3, d: int = 1, m: int = 40):
    """Max |q - q_ref| of a 0.2 s run with the lag against an open-loop RK4 integration of
    the augmented state (q, qd, tau_joint), d tau_joint / dt = (u - tau_joint) / T, with
    ``m`` steps per sample, driven by the run's own delayed commands u. No Coulomb friction:
    its sign switch would make both integrations first order near qd = 0."""
    sc = _short(actuator__lag_time_constant_s=T, actuator__delay_samples=d,
                time__duration_s=0.2, metrics__rmse_window_s=[0.0, 0.2],
                time__substeps=substeps, friction__coulomb=[0.0, 0.0, 0.0])  # fmt: skip
    r = simulate(sc, "proposed")
    K = sc.time.sample_time_s
    u = np.vstack([np.zeros((d, 3)), r.tau_applied[:-d]])
    # the joint torque: the exact zero-order-hold recurrence of the lag
    a = math.exp(-K / T)
    tj = np.zeros_like(u)
    for k in range(1, len(u)):
        tj[k] = u[k - 1] + (tj[k - 1] - u[k - 1]) * a
    assert np.allclose(r.tau_joint, tj, rtol=1e-12, atol=1e-12)
    li = _sim.prepare(sc, _sim.controller_for(sc, "proposed"))
    from tdsmc.plant import plant_accel

    args = (sc.robot_model().rp, li.viscous, li.coulomb, li.d_joint, li.d_amp, li.d_omega,
            li.d_phase)  # fmt: skip

    def f(t, x, uk):
        q, qd, tau = x[:3], x[3:6], x[6:]
        return np.concatenate([qd, plant_accel(t, q, qd, tau, *args), (uk - tau) / T])

    x = np.concatenate([li.q0, li.qd0, np.zeros(3)])
    hh = K / m
    err = 0.0
    for k in range(len(r.t) - 1):
        err = max(err, np.abs(x[:3] - r.q[k]).max())
        for j in range(m):
            t = k * K + j * hh
            k1 = f(t, x, u[k])
            k2 = f(t + hh / 2, x + hh / 2 * k1, u[k])
            k3 = f(t + hh / 2, x + hh / 2 * k2, u[k])
            k4 = f(t + hh, x + hh * k3, u[k])
            x = x + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return err


def test_lag_in_the_loop_against_an_independent_integration():
    """The run's joint torque follows the exact recurrence of the lag, and its trajectory
    converges to an independent integration of the lag as a state at RK4's fourth order:
    halving the substep divides the error by about 16 (measured 7.6e-9 -> 4.8e-10 from 2 to 4
    substeps; asserted: at least 8, i.e. better than third order)."""
    e2, e4 = _lag_run_error(2), _lag_run_error(4)
    assert e2 < 1e-7, e2
    assert e4 < e2 / 8, (e2, e4)


# -------------------------------------------------------------------- random band-limited tau_d


def test_random_disturbance_table_is_its_sum_of_sinusoids_at_the_stage_times():
    K, n_steps, S, std, B = 1e-3, 2001, 3, [1.0, 0.0, 2.5], 7.0
    table = random_disturbance_table(9, std, B, K, n_steps, S)
    assert table.shape == (n_steps - 1, S, 3, 3)
    f, a, b = random_disturbance_lines(9, std, B, (n_steps - 1) * K)
    assert f.max() <= B and len(f) == math.floor(B * 2 * (n_steps - 1) * K + 1e-9)
    h = K / S
    rng = np.random.default_rng(0)
    for k, j, s in zip(rng.integers(0, n_steps - 1, 50), rng.integers(0, S, 50),
                       rng.integers(0, 3, 50), strict=True):  # fmt: skip
        t = k * K + j * h + 0.5 * s * h
        w = (a * np.cos(2 * np.pi * f[:, None] * t) + b * np.sin(2 * np.pi * f[:, None] * t)).sum(0)
        assert np.allclose(table[k, j, s], w, rtol=0, atol=1e-12)
    assert np.array_equal(table[1:, 0, 0], table[:-1, -1, 2])  # continuous across samples
    assert not table[..., 1].any()
    # the run's table is the sinusoidal one plus this
    sc = _short(disturbance__random_std_nm=std, disturbance__random_bandwidth_hz=B, seed=9)
    li = _sim.prepare(sc, _sim.controller_for(sc, "proposed"))
    from tdsmc.plant import disturbance_table

    total = _sim.stage_disturbances(li)
    sines = disturbance_table(li.K, li.q_ref.shape[0], li.substeps, li.d_joint, li.d_amp,
                              li.d_omega, li.d_phase, 3)  # fmt: skip
    extra = random_disturbance_table(9, std, B, li.K, li.q_ref.shape[0], li.substeps)
    assert np.allclose(total, sines + extra, rtol=0, atol=1e-15)


def test_random_disturbance_std_over_seeds():
    """At any fixed time the disturbance over independent seeds is N(0, std^2)."""
    R, std, B, T = 4000, np.array([0.7, 2.0]), 5.0, 1.0
    t = np.array([0.0, 0.123, 0.9])
    vals = np.empty((R, len(t), 2))
    for r in range(R):
        f, a, b = random_disturbance_lines(r, std, B, T)
        ph = 2 * np.pi * f[:, None] * t[None, :]
        vals[r] = np.einsum("mt,mi->ti", np.cos(ph), a) + np.einsum("mt,mi->ti", np.sin(ph), b)
    for i in range(len(t)):
        for j in range(2):
            x = vals[:, i, j]
            assert abs(x.mean()) < 5 * std[j] / np.sqrt(R)
            assert abs(x.std() / std[j] - 1) < 5 / np.sqrt(2 * R)


def test_random_disturbance_spectrum_is_flat_up_to_the_bandwidth_and_empty_above():
    """The signal is exactly its M lines (checked above); their power: every line in (0, B],
    spaced 1 / (2 T), and the share of power in the lines below B / 2 is a ratio of two
    chi-square(M) variables, Beta(M / 2, M / 2), sd 1 / (2 sqrt(M + 1)). The run's sampled
    signal (Hann-windowed periodogram) has negligible power above 1.5 B."""
    K, S, B, T = 1e-3, 1, 5.0, 40.0
    n_steps = round(T / K) + 1
    M = math.floor(B * 2 * T + 1e-9)
    f, a, b = random_disturbance_lines(3, [1.0], B, T)
    assert len(f) == M and np.allclose(np.diff(f), 1 / (2 * T)) and f[0] > 0 and f[-1] <= B
    p = a[:, 0] ** 2 + b[:, 0] ** 2
    share = p[f <= B / 2].sum() / p.sum()
    assert abs(share - 0.5) < 5 / (2 * np.sqrt(M + 1))
    w = random_disturbance_table(3, [1.0], B, K, n_steps, S)[:, 0, 0, 0]  # at t = k K
    P = np.abs(np.fft.rfft(w * np.hanning(len(w)))) ** 2
    fr = np.fft.rfftfreq(len(w), K)
    assert P[fr > 1.5 * B].sum() / P.sum() < 1e-4
    # the run's std: the time average of w^2 over the (half-period) run has a relative sd of
    # the order of 1 / sqrt(M)
    assert abs(w.std() - 1.0) < 5 / np.sqrt(M)


def test_random_disturbance_enters_the_plant():
    a = simulate(_short(), "proposed")
    b = simulate(_short(disturbance__random_std_nm=2.0), "proposed")
    assert b.ok and not np.array_equal(a.q, b.q)
    assert b.q_measured is None  # the disturbance is not a sensor model


# ------------------------------------------------------------------------------- randomness


def test_streams_are_independent_across_seeds_and_purposes():
    N = 20000
    x = stream(1, "position_noise").standard_normal(N)
    for other in (stream(2, "position_noise"), stream(1, "velocity_noise"),
                  stream(1, "disturbance")):  # fmt: skip
        y = other.standard_normal(N)
        assert abs(np.corrcoef(x, y)[0, 1]) < 5 / np.sqrt(N)
    assert np.array_equal(x, stream(1, "position_noise").standard_normal(N))


ALL_ON = dict(sensors__encoder_counts_per_rev=2**18, sensors__position_noise_std_rad=1e-5,
              sensors__velocity_noise_std_rad_s=1e-3, sensors__velocity_source="finite_difference",
              sensors__delay_samples=1, actuator__delay_samples=1,
              actuator__lag_time_constant_s=1e-3, disturbance__random_std_nm=0.5)  # fmt: skip


def _digest(r: Result) -> str:
    h = hashlib.sha256()
    for a in (r.q, r.qd, r.tau_cmd, r.tau_applied, r.q_measured, r.qd_measured, r.tau_joint):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def test_same_seed_same_bits_in_another_process():
    sc = _short(seed=123, **ALL_ON)
    here = _digest(simulate(sc, "proposed"))
    code = (
        "import sys, hashlib, numpy as np\n"
        "from tdsmc import Scenario, simulate\n"
        "sc = Scenario.from_toml(sys.stdin.read())\n"
        "r = simulate(sc, 'proposed')\n"
        "h = hashlib.sha256()\n"
        "for a in (r.q, r.qd, r.tau_cmd, r.tau_applied, r.q_measured, r.qd_measured, r.tau_joint):\n"
        "    h.update(np.ascontiguousarray(a).tobytes())\n"
        "print(h.hexdigest())\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], input=sc.to_toml(), capture_output=True,
                         text=True, env=env, timeout=600, check=True)  # fmt: skip
    assert out.stdout.strip() == here


def test_simulate_many_workers_and_order_give_the_same_bits():
    scs = [_short(seed=s, **ALL_ON) for s in (1, 2, 3, 4)]
    alone = [_digest(simulate(sc, "proposed")) for sc in scs]
    many = simulate_many([(sc, "proposed") for sc in scs], n_workers=2)
    assert [_digest(r) for r in many] == alone
    rev = simulate_many([(sc, "proposed") for sc in reversed(scs)], n_workers=2)
    assert [_digest(r) for r in rev] == alone[::-1]
    assert len(set(alone)) == 4  # different seeds, different runs


# ------------------------------------------------------------------------------ both plants


def test_mujoco_plant_applies_the_same_models():
    over = dict(sensors__encoder_counts_per_rev=2**20, sensors__position_noise_std_rad=1e-6,
                sensors__delay_samples=1, actuator__delay_samples=1,
                actuator__lag_time_constant_s=1e-3, disturbance__random_std_nm=0.5, seed=4)  # fmt: skip
    sc = _short(**over)
    cf = simulate(sc, "proposed")
    mj = simulate(sc, "proposed", plant="mujoco")
    assert cf.ok and mj.ok
    # the same sensor reading of its own true state, the same noise stream
    step = 2 * np.pi / 2**20
    reading = np.floor((mj.q + _z(4, "position_noise", len(mj.t)) * 1e-6) / step + 0.5) * step
    assert np.allclose(mj.q_measured[1:], reading[:-1], rtol=0, atol=1e-15)
    expected = np.vstack([np.zeros((1, 3)), mj.tau_applied[:-1]])
    a = math.exp(-1e-3 / 1e-3)
    tj = np.zeros_like(expected)
    for k in range(1, len(tj)):
        tj[k] = expected[k - 1] + (tj[k - 1] - expected[k - 1]) * a
    assert np.allclose(mj.tau_joint, tj, rtol=1e-12, atol=1e-12)
    # the two plants agree (MuJoCo holds each engine step's torque: the lag's mean over it) to
    # the 5 % in closed-loop RMSE asked of the plain MuJoCo plant, and closely in q
    assert (np.abs(mj.rmse / cf.rmse - 1) < 0.05).all(), (mj.rmse, cf.rmse)
    assert np.abs(mj.q - cf.q).max() < 1e-3
    # and the MuJoCo plant sees the models: the run differs from one without them
    plain = simulate(_short(), "proposed", plant="mujoco")
    assert np.abs(mj.q - plain.q).max() > 1e-7


def test_tree_robot_kind_runs_the_sensed_loop():
    sc = _short(uncertainty__damping=[0.1, 0.1, 0.1], sensors__encoder_counts_per_rev=2**14,
                actuator__lag_time_constant_s=1e-3)  # fmt: skip
    r = simulate(sc, "proposed")
    step = 2 * np.pi / 2**14
    assert r.ok and np.array_equal(r.q_measured, np.floor(r.q / step + 0.5) * step)
    mj = simulate(sc, "proposed", plant="mujoco")  # the MuJoCo loop of any robot
    assert mj.ok and np.abs(mj.q - r.q).max() < 1e-2


# ------------------------------------------------------------------- the accuracy floor moves


def test_a_12_bit_encoder_raises_the_proposed_controllers_rmse_floor():
    """With 2^12 counts/rev and finite-difference velocity, the controller cannot tell
    positions within one step = 2 pi / 4096 apart: even a loop that kept the reading on the
    reference leaves a true error of the quantisation error, uniform on +-step/2 for a path
    that crosses many steps, of RMS step / sqrt(12) (4.4e-4 rad). Half of that is a safe lower
    bound on the RMSE (the true error cannot be much smaller than what the controller cannot
    see), far above the noise-free floor of about 1e-7 rad."""
    ideal = simulate(Scenario(), "proposed")
    r = simulate(Scenario().with_overrides(sensors__encoder_counts_per_rev=2**12,
                                           sensors__velocity_source="finite_difference"),
                 "proposed")  # fmt: skip
    step = 2 * np.pi / 2**12
    assert (ideal.rmse < 1e-6).all()
    assert (r.rmse > 0.5 * step / np.sqrt(12)).all(), r.rmse
    assert (r.rmse > 100 * ideal.rmse).all()


# ------------------------------------------------------------------- errors and persistence


def test_bad_sensor_values_are_reported_all_at_once():
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict({
            "sensors": {"encoder_counts_per_rev": 1, "position_noise_std_rad": [1e-3, 2e-3],
                        "velocity_noise_std_rad_s": -1.0, "velocity_source": "fd",
                        "delay_samples": 1.5},
            "actuator": {"delay_samples": -1, "lag_time_constant_s": float("nan")},
            "disturbance": {"random_std_nm": True, "random_bandwidth_hz": 0.0},
        })  # fmt: skip
    lines = str(info.value).splitlines()
    fields = sorted(ln.split(":")[0] for ln in lines)
    assert fields == sorted([
        "sensors.encoder_counts_per_rev", "sensors.position_noise_std_rad",
        "sensors.velocity_noise_std_rad_s", "sensors.velocity_source", "sensors.delay_samples",
        "actuator.delay_samples", "actuator.lag_time_constant_s", "disturbance.random_std_nm",
        "disturbance.random_bandwidth_hz",
    ]), lines  # fmt: skip
    assert ("sensors.position_noise_std_rad: got [0.001, 0.002]; expected a list of 3 numbers "
            "(one per joint of fara_at2)") in lines  # fmt: skip
    assert ("sensors.velocity_source: got 'fd'; expected 'measured' or 'finite_difference'"
            in lines)  # fmt: skip
    for ln in lines:
        assert "; expected " in ln and "Input should" not in ln, ln


def test_cross_checks_against_the_time_grid():
    with pytest.raises(ScenarioError) as info:
        Scenario().with_overrides(
            **SHORT, sensors__delay_samples=501, actuator__delay_samples=600,
            disturbance__random_std_nm=1.0, disturbance__random_bandwidth_hz=600.0)
    msg = str(info.value)
    assert "sensors.delay_samples: got 501; expected fewer than the run's 501 samples" in msg
    assert "actuator.delay_samples: got 600" in msg
    assert "disturbance.random_bandwidth_hz: got 600.0; expected a number >= 1 / (2 " in msg
    # an unused bandwidth is not checked against the grid
    Scenario().with_overrides(disturbance__random_bandwidth_hz=600.0)


def test_cli_check_rejects_bad_sensors_with_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[sensors]\nencoder_counts_per_rev = 2.5\nvelocity_source = "wrong"\n')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-m", "tdsmc", "check", str(p)], capture_output=True,
                         text=True, env=env, timeout=300)  # fmt: skip
    assert out.returncode == 2, out
    text = out.stdout + out.stderr
    assert "sensors.encoder_counts_per_rev: got 2.5" in text and "Traceback" not in text
    assert "sensors.velocity_source: got 'wrong'" in text


def test_fields_are_recorded_and_round_trip(tmp_path):
    sc = _short(seed=7, **ALL_ON)
    r = simulate(sc, "proposed")
    assert r.scenario == sc
    assert "sensors.encoder_counts_per_rev = 262144 (was 0)" in sc.description
    assert "[sensors]" in r.scenario_toml and "[actuator]" in r.scenario_toml
    assert Scenario.from_toml(sc.to_toml()) == sc
    r.save(tmp_path / "r.npz")
    back = Result.load(tmp_path / "r.npz")
    for k in ("q", "q_measured", "qd_measured", "tau_joint"):
        assert np.array_equal(getattr(back, k), getattr(r, k))
    import json

    json.loads(json.dumps(back.metrics(), allow_nan=False))
    plain = simulate(_short(), "proposed")
    plain.save(tmp_path / "p.npz")
    assert Result.load(tmp_path / "p.npz").q_measured is None
