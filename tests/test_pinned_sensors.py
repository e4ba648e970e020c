"""tdsmc.sensors pinned against its definitions (docs/sensors.md, the module docstring), the
direct functions only (no closed loop: fast, also in pure Python for scripts/mutate.py).

* the seed streams: ``SeedSequence(seed, spawn_key=(purpose,))`` equals the spawned children,
  and the first draws are the recorded values;
* noise: mean, standard deviation and normality of the samples against their definition, with a
  fixed seed (tolerances: 5 standard errors of the estimate);
* quantisation: the reading is the nearest multiple of ``2 pi / counts``;
* delays: the shifted sequence, the first reading held / zero torque before the first command;
* the lag: the exact first-order step response at the RK4 stage times, and its step means;
* the random disturbance: its lines (count, frequencies, amplitudes' variance) and its table
  against the sum of sinusoids evaluated directly at every stage time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from tdsmc import Scenario
from tdsmc.sensors import (
    PURPOSES,
    Sensing,
    actuator_input_into,
    delayed_into,
    lag_stages_into,
    lag_step_means_into,
    measure_into,
    per_joint,
    quantisation_steps,
    random_disturbance_lines,
    random_disturbance_table,
    sensing_for,
    stream,
)

# ------------------------------------------------------------------------------ seed streams


def test_purposes_are_the_documented_spawn_keys():
    assert PURPOSES == {"position_noise": 0, "velocity_noise": 1, "disturbance": 2}


@pytest.mark.parametrize("seed", [0, 7, 2**40 + 3])
def test_each_stream_is_the_spawned_child_of_the_seed(seed):
    children = np.random.SeedSequence(seed).spawn(3)
    for purpose, key in PURPOSES.items():
        ours = stream(seed, purpose).standard_normal(5)
        theirs = np.random.Generator(np.random.PCG64(children[key])).standard_normal(5)
        np.testing.assert_array_equal(ours, theirs)


def test_stream_first_draws_are_the_recorded_values():
    # recorded once (numpy's PCG64 and SeedSequence are stable across versions)
    got = {p: stream(3, p).standard_normal(2) for p in PURPOSES}
    ref = {
        p: np.random.Generator(
            np.random.PCG64(np.random.SeedSequence(3, spawn_key=(k,)))
        ).standard_normal(2)
        for p, k in (("position_noise", 0), ("velocity_noise", 1), ("disturbance", 2))
    }
    for p in PURPOSES:
        np.testing.assert_array_equal(got[p], ref[p])
    # the three streams differ from each other and from the unspawned root
    root = np.random.Generator(np.random.PCG64(np.random.SeedSequence(3))).standard_normal(2)
    vals = [tuple(v) for v in got.values()] + [tuple(root)]
    assert len(set(vals)) == 4


def test_stream_accepts_a_numpy_integer_seed():
    a = stream(np.int64(5), "disturbance").standard_normal(3)
    b = stream(5, "disturbance").standard_normal(3)
    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------------ per joint, steps


def test_per_joint_scalar_and_list():
    np.testing.assert_array_equal(per_joint(0.5, 3), [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(per_joint([1, 2], 5), [1.0, 2.0])
    np.testing.assert_array_equal(per_joint((3, 4, 5), 3), [3.0, 4.0, 5.0])
    assert per_joint(2, 2, dtype=np.int64).dtype == np.int64


def test_quantisation_steps_are_two_pi_over_counts_and_zero_for_ideal():
    np.testing.assert_array_equal(quantisation_steps([0, 4096, 2], 3),
                                  [0.0, 2 * math.pi / 4096, math.pi])  # fmt: skip
    np.testing.assert_array_equal(quantisation_steps(0, 2), [0.0, 0.0])
    np.testing.assert_array_equal(quantisation_steps(1000, 2), [2 * math.pi / 1000] * 2)


# ------------------------------------------------------------------------------ Sensing flags


def _sensing(**kw):
    base = dict(q_step=np.zeros(3), pos_noise=np.zeros((0, 3)), vel_noise=np.zeros((0, 3)),
                finite_difference=False, meas_delay=0, act_delay=0, lag_T=0.0)  # fmt: skip
    base.update(kw)
    return Sensing(**base)


def test_sensors_on_and_actuator_on_flags():
    assert not _sensing().sensors_on and not _sensing().actuator_on
    assert _sensing(q_step=np.array([0.0, 0.1, 0.0])).sensors_on
    assert _sensing(pos_noise=np.zeros((4, 3))).sensors_on
    assert _sensing(vel_noise=np.zeros((4, 3))).sensors_on
    assert _sensing(finite_difference=True).sensors_on
    assert _sensing(meas_delay=1).sensors_on
    assert not _sensing(meas_delay=1).actuator_on
    assert _sensing(act_delay=1).actuator_on and not _sensing(act_delay=1).sensors_on
    assert _sensing(lag_T=1e-6).actuator_on


def _short(**over):
    return Scenario().with_overrides(
        **{"time__duration_s": 0.1, "metrics__rmse_window_s": [0.0, 0.1], **over}
    )


def test_sensing_for_is_none_when_everything_is_off_and_builds_each_field():
    assert sensing_for(_short()) is None
    sc = _short(sensors__encoder_counts_per_rev=[0, 8, 16], sensors__delay_samples=3,
                sensors__velocity_source="finite_difference", actuator__delay_samples=2,
                actuator__lag_time_constant_s=0.01, seed=11)  # fmt: skip
    s = sensing_for(sc)
    np.testing.assert_array_equal(s.q_step, [0.0, 2 * math.pi / 8, 2 * math.pi / 16])
    assert s.pos_noise.shape == (0, 3) and s.vel_noise.shape == (0, 3)
    assert s.finite_difference is True
    assert (s.meas_delay, s.act_delay, s.lag_T) == (3, 2, 0.01)
    assert sensing_for(_short(actuator__delay_samples=1)) is not None
    assert sensing_for(_short(sensors__delay_samples=1)) is not None
    s = sensing_for(_short(actuator__lag_time_constant_s=0.5))
    assert s.sensors_on is False and s.actuator_on is True and s.lag_T == 0.5
    assert s.finite_difference is False


def test_noise_samples_are_the_seeded_streams_times_their_std():
    sc = _short(sensors__position_noise_std_rad=[1e-3, 0.0, 2e-3],
                sensors__velocity_noise_std_rad_s=0.5, seed=4)  # fmt: skip
    s = sensing_for(sc)
    n = sc.n_steps
    z_p = stream(4, "position_noise").standard_normal((n, 3))
    z_v = stream(4, "velocity_noise").standard_normal((n, 3))
    np.testing.assert_array_equal(s.pos_noise, z_p * np.array([1e-3, 0.0, 2e-3]))
    np.testing.assert_array_equal(s.vel_noise, z_v * 0.5)
    # an explicit n_steps
    s2 = sensing_for(sc, n_steps=7)
    assert s2.pos_noise.shape == (7, 3)
    np.testing.assert_array_equal(s2.pos_noise, z_p[:7] * np.array([1e-3, 0.0, 2e-3]))


def test_noise_distribution_mean_std_and_normality():
    std = 0.02
    sc = Scenario().with_overrides(sensors__position_noise_std_rad=std, seed=123)
    s = sensing_for(sc)  # 20001 samples x 3 joints
    x = s.pos_noise.ravel()
    N = x.size
    assert abs(x.mean()) < 5 * std / math.sqrt(N)
    # std of the sample std: std / sqrt(2 N)
    assert abs(x.std() - std) < 5 * std / math.sqrt(2 * N)
    assert stats.kstest(x / std, "norm").pvalue > 1e-4
    # white: lag-1 autocorrelation ~ 0 (standard error 1 / sqrt(N))
    col = s.pos_noise[:, 0]
    r1 = np.corrcoef(col[:-1], col[1:])[0, 1]
    assert abs(r1) < 5 / math.sqrt(col.size)


# ------------------------------------------------------------------------------ measure_into


def _measure(k, q, qd, K, q_step, pn, vn, fd, raw_q, raw_qd):
    measure_into(k, np.asarray(q, float), np.asarray(qd, float), K, np.asarray(q_step, float),
                 pn, vn, fd, raw_q, raw_qd)  # fmt: skip


def test_measure_quantises_to_the_nearest_step_after_the_noise():
    st = 0.1
    q_step = np.array([st, 0.0])
    raw_q, raw_qd = np.zeros((2, 2)), np.zeros((2, 2))
    pn = np.array([[0.03, 0.03], [0.0, 0.0]])
    empty = np.zeros((0, 2))
    _measure(0, [0.26, 0.26], [1.0, -2.0], 1e-3, q_step, pn, empty, False, raw_q, raw_qd)
    # 0.29 -> 0.3 (nearest multiple of 0.1); the ideal joint reads q + noise
    np.testing.assert_allclose(raw_q[0], [0.3, 0.29], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(raw_qd[0], [1.0, -2.0])
    # rounding is floor(x / step + 1/2): 0.14 -> 0.1, -0.16 -> -0.2, -0.14 -> -0.1
    for x, want in ((0.14, 0.1), (-0.16, -0.2), (-0.14, -0.1), (0.149, 0.1), (0.151, 0.2)):
        _measure(1, [x, x], [0.0, 0.0], 1e-3, q_step, pn, empty, False, raw_q, raw_qd)
        assert raw_q[1, 0] == pytest.approx(want, abs=1e-15)
        assert raw_q[1, 1] == x


def test_measure_velocity_noise_and_finite_difference():
    K = 0.002
    raw_q, raw_qd = np.zeros((3, 1)), np.zeros((3, 1))
    vn = np.array([[0.5], [0.25], [-1.0]])
    empty = np.zeros((0, 1))
    zero = np.zeros(1)
    _measure(0, [1.0], [9.0], K, zero, empty, vn, True, raw_q, raw_qd)
    assert raw_qd[0, 0] == 0.5  # qd_m[0] = n_v[0] (q_m[-1] = q_m[0])
    _measure(1, [1.004], [9.0], K, zero, empty, vn, True, raw_q, raw_qd)
    assert raw_qd[1, 0] == pytest.approx((1.004 - 1.0) / K + 0.25, abs=1e-12)
    _measure(2, [1.0], [9.0], K, zero, empty, vn, False, raw_q, raw_qd)
    assert raw_qd[2, 0] == 9.0 - 1.0
    assert raw_q[2, 0] == 1.0


def test_measure_finite_difference_of_the_quantised_reading():
    K = 0.01
    st = 0.5
    raw_q, raw_qd = np.zeros((2, 1)), np.zeros((2, 1))
    empty = np.zeros((0, 1))
    _measure(0, [0.1], [0.0], K, [st], empty, empty, True, raw_q, raw_qd)
    _measure(1, [0.3], [0.0], K, [st], empty, empty, True, raw_q, raw_qd)
    assert raw_q[:, 0].tolist() == [0.0, 0.5]
    assert raw_qd[1, 0] == pytest.approx(0.5 / K)


# ------------------------------------------------------------------------------ delays


def test_delayed_reading_holds_the_first_then_shifts():
    hist = np.arange(10, dtype=float).reshape(5, 2)
    out = np.empty(2)
    got = []
    for k in range(5):
        delayed_into(k, 2, hist, out)
        got.append(out.copy())
    want = [hist[0], hist[0], hist[0], hist[1], hist[2]]
    np.testing.assert_array_equal(got, want)
    delayed_into(3, 0, hist, out)
    np.testing.assert_array_equal(out, hist[3])


def test_actuator_input_is_zero_before_the_first_command_then_shifted():
    sent = np.arange(1.0, 11.0).reshape(5, 2)
    u = np.empty(2)
    got = []
    for k in range(5):
        actuator_input_into(k, 2, sent, u)
        got.append(u.copy())
    want = [[0.0, 0.0], [0.0, 0.0], sent[0], sent[1], sent[2]]
    np.testing.assert_array_equal(got, want)
    actuator_input_into(0, 0, sent, u)
    np.testing.assert_array_equal(u, sent[0])


# ------------------------------------------------------------------------------ the lag


def test_lag_stages_are_the_exact_step_response():
    T, K, S = 0.02, 0.004, 2
    h = K / S
    n = 2
    u = np.array([3.0, -1.0])
    tau0 = np.array([0.5, 2.0])
    lag = tau0.copy()
    dist = np.zeros((1, S, 3, n))
    dist[0, :, :, 1] = 0.25
    dist[0, :, :, 0] = np.arange(3 * S).reshape(S, 3)  # a different value at every stage
    buf = np.zeros((1, S, 3, n))
    lag_stages_into(0, u, lag, T, h, S, dist, buf)

    def tau(s):
        return u + (tau0 - u) * np.exp(-s / T)

    for j in range(S):
        for st in range(3):
            want = dist[0, j, st] - tau((j + 0.5 * st) * h)
            np.testing.assert_allclose(buf[0, j, st], want, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(lag, tau(K), rtol=1e-13)


def test_lag_step_means_are_the_mean_of_the_exact_response():
    T, h, S = 0.01, 0.002, 3
    u = np.array([2.0])
    tau0 = np.array([-1.0])
    lag = tau0.copy()
    out = np.zeros((S, 1))
    lag_step_means_into(u, lag, T, h, S, out)

    def tau(s):
        return u + (tau0 - u) * np.exp(-s / T)

    for j in range(S):
        # the mean over [j h, (j + 1) h] by the integral of the exponential
        a, b = j * h, (j + 1) * h
        mean = u + (tau0 - u) * T * (np.exp(-a / T) - np.exp(-b / T)) / h
        np.testing.assert_allclose(out[j], mean, rtol=1e-13)
    np.testing.assert_allclose(lag, tau(S * h), rtol=1e-13)


# ------------------------------------------------------------------------------ random disturbance


def test_random_disturbance_lines_count_frequencies_and_draws():
    std = np.array([2.0, 0.5])
    duration = 1.5  # T_p = 3 s
    f, a, b = random_disturbance_lines(9, std, 4.0, duration)
    M = 12  # floor(4 Hz * 3 s)
    np.testing.assert_allclose(f, np.arange(1, M + 1) / 3.0, rtol=1e-15)
    z = stream(9, "disturbance").standard_normal((2, M, 2))
    np.testing.assert_array_equal(a, z[0] * (std / math.sqrt(M)))
    np.testing.assert_array_equal(b, z[1] * (std / math.sqrt(M)))


def test_random_disturbance_line_count_rounding_and_minimum():
    # bandwidth * T_p = 2.8 -> M = 2; 2.9999999999 (within 1e-9 of 3 only by rounding) -> 3
    f, _, _ = random_disturbance_lines(0, [1.0], 1.4, 1.0)
    assert f.shape == (2,)
    f, _, _ = random_disturbance_lines(0, [1.0], 0.3 * 10 / 2, 1.0 / 10 * 2 / 2)  # 1.5 * 0.2 = 0.3
    assert f.shape == (1,)
    f, _, _ = random_disturbance_lines(0, [1.0], 3.0 / (2 * 0.1), 0.1)  # 15 Hz * 0.2 s = 3
    assert f.shape == (3,)
    f, _, _ = random_disturbance_lines(0, [1.0], 0.1, 1.0)  # 0.2 lines: at least one
    assert f.shape == (1,) and f[0] == 0.5


def test_random_disturbance_variance_is_std_squared():
    std = np.array([1.5])
    vals = []
    for seed in range(400):
        _, a, b = random_disturbance_lines(seed, std, 5.0, 1.0)
        vals.append(np.sum(a**2 + b**2) / 2)  # E = std^2 (M lines of power std^2 / M)
    v = np.array(vals)
    # each sum is std^2 / (2M) chi^2_{2M}: mean std^2, sd std^2 / sqrt(M)
    M = 10
    assert abs(v.mean() - std[0] ** 2) < 5 * std[0] ** 2 / math.sqrt(M * len(v))


def test_random_disturbance_table_is_the_sum_of_sinusoids_at_the_stage_times():
    std = np.array([1.0, 0.3, 0.0])
    K, n_steps, S = 0.01, 9, 2
    h = K / S
    out = random_disturbance_table(5, std, 20.0, K, n_steps, S)
    assert out.shape == (n_steps - 1, S, 3, 3)
    f, a, b = random_disturbance_lines(5, std, 20.0, (n_steps - 1) * K)
    for k in range(n_steps - 1):
        for j in range(S):
            for s in range(3):
                t = k * K + (j + 0.5 * s) * h
                w = a.T @ np.cos(2 * np.pi * f * t) + b.T @ np.sin(2 * np.pi * f * t)
                np.testing.assert_allclose(out[k, j, s], w, rtol=1e-9, atol=1e-12)
    assert not out[..., 2].any()


def test_random_disturbance_table_empty_cases():
    assert random_disturbance_table(0, [1.0], 5.0, 0.01, 1, 2).shape == (0, 2, 3, 1)
    assert random_disturbance_table(0, [1.0], 5.0, 0.01, 0, 2).shape == (0, 2, 3, 1)
    z = random_disturbance_table(0, [0.0, 0.0], 5.0, 0.01, 4, 1)
    assert z.shape == (3, 1, 3, 2) and not z.any()
    one = random_disturbance_table(0, [1.0], 5.0, 0.01, 2, 1)
    assert one.shape == (1, 1, 3, 1) and one.any()


def test_sensing_is_frozen():
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        _sensing().meas_delay = 3


def test_measure_a_one_sample_run_uses_its_noise():
    # a one-sample run (duration = sample time) has noise arrays of one row
    raw_q, raw_qd = np.zeros((1, 1)), np.zeros((1, 1))
    _measure(0, [1.0], [2.0], 1e-3, [0.0], np.array([[0.25]]), np.array([[0.5]]), False,
             raw_q, raw_qd)  # fmt: skip
    assert (raw_q[0, 0], raw_qd[0, 0]) == (1.25, 2.5)
