"""The study's stored metrics (one compiled pass, tdsmc.metrics.run_measures) equal
Result.metrics() bit for bit; the chattering measure by Parseval equals its definition (the
inverse FFT of the high-passed spectrum); no warning on empty windows."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import tdsmc
from tdsmc import metrics as m
from tdsmc.studies.store import PER_JOINT, result_row


def _chattering_by_definition(t, tau, t0, t1, cutoff_hz):
    """The definition, literally: zero the bins below the cutoff, inverse FFT, RMS."""
    w = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    x = tau[w] - tau[w].mean(axis=0)
    X = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(x.shape[0], t[1] - t[0])
    X[f < cutoff_hz] = 0.0
    hp = np.fft.irfft(X, n=x.shape[0], axis=0)
    return np.sqrt(np.mean(hp**2, axis=0))


@pytest.mark.parametrize("n", [18001, 18000, 1001, 64, 5, 4])
@pytest.mark.parametrize("n_dof", [1, 2, 3, 7])
def test_chattering_parseval_equals_the_inverse_transform(n, n_dof):
    rng = np.random.default_rng(n)
    dt = 1e-3
    t = np.arange(n) * dt
    scale = np.logspace(0, 2, n_dof)  # joints of different sizes share one complex FFT
    tau = (np.cumsum(rng.normal(size=(n, n_dof)), axis=0) + 0.1 * rng.normal(size=(n, n_dof)))
    tau *= scale
    for cutoff in (50.0, 1.0, 499.0, 500.0):  # 500 Hz: the Nyquist bin of an even n
        got = m.chattering(t, tau, 0.0, t[-1], cutoff)
        want = _chattering_by_definition(t, tau, 0.0, t[-1], cutoff)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15 * np.abs(tau).max())


def _scenarios():
    paper = tdsmc.load_scenario("paper")
    return [
        paper,
        paper.with_overrides({"divergence.max_abs_qd_rad_s": 1.0}),  # stops before the window
        paper.with_overrides({"divergence.max_abs_qd_rad_s": 1e-9}),  # stops at its 1st sample
        paper.with_overrides({"uncertainty.payload_kg": 2.0, "time.sample_time_s": 0.002,
                              "metrics.rmse_window_s": [1.0, 7.0]}),  # fmt: skip
    ]


def test_stored_row_equals_result_metrics_bit_for_bit():
    for sc in _scenarios():
        for c in ("proposed", "ntsmc", "gntsmc", "ctc"):
            res = tdsmc.simulate(sc, c)
            met = res.metrics()
            with np.errstate(all="ignore"):
                peak = (np.max(np.abs(res.tau_applied), axis=0) if len(res.t)
                        else np.full(3, np.nan))  # fmt: skip
            met["peak_torque"] = [float(x) if math.isfinite(x) else None for x in peak]
            for row in (result_row(res, 3), result_row(res, 3, sc)):
                for name in PER_JOINT:
                    assert [row[f"{name}_{j}"] for j in (1, 2, 3)] == met[name], (sc.name, c, name)
                assert row["status"] == res.status and row["t_stop"] == res.t_stop


def test_no_warning_on_empty_or_short_windows():
    cases = {
        "empty run": (np.zeros(0), np.zeros((0, 3))),
        "one sample": (np.array([0.0]), np.ones((1, 3))),
        "before the window": (np.arange(10) * 1e-3, np.ones((10, 3))),
        "all NaN": (np.arange(3000) * 1e-3, np.full((3000, 3), np.nan)),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, (t, x) in cases.items():
            for f in (m.rmse, m.max_abs_error, m.chattering, m.total_variation_rate):
                out = f(t, x, 2.0, 20.0)
                assert out.shape == (3,), (name, f)
            m.convergence_time(t, x)
            m.energy(t, x, 1e-3)
            m.saturation_share(x, np.ones(3))
            out = m.run_measures(t, x, np.zeros_like(x), x, x, np.ones(3), rmse_window=(2.0, 20.0),
                                 dt=1e-3, tol=1e-3, cutoff_hz=50.0)  # fmt: skip
            if name != "all NaN":
                assert np.isnan(out["rmse"]).all() and np.isnan(out["chattering"]).all(), name
        for sc in _scenarios()[1:3]:  # diverged runs, through the study's row
            row = result_row(tdsmc.simulate(sc, "proposed"), 3)
            assert row["status"] == "diverged" and row["rmse_1"] is None


def test_window_slice_equals_mask_for_a_non_increasing_grid():
    t = np.array([0.0, 3.0, 1.0, 2.5, 4.0])
    e = np.arange(15.0).reshape(5, 3)
    got = m.rmse(t, e, 1.0, 3.0)
    sel = e[[1, 2, 3]]
    assert np.array_equal(got, np.sqrt(np.mean(sel**2, axis=0)))
