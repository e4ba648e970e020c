"""Realistic sensing and actuation in the closed loop: encoder quantisation, sensor noise,
finite-difference velocity, measurement and actuator delays, a first-order actuator lag and a
random band-limited disturbance torque (scenario sections ``[sensors]``, ``[actuator]`` and
``disturbance.random_*``; all off by default). docs/sensors.md gives the equations.

Where each model acts, at sample ``t_k = k K``:

* the plant, the metrics and the tracking errors use the true state ``(q_k, qd_k)``;
* the sensor reading of sample k (:func:`measure_into`) is
  ``q_m[k] = Q(q_k + n_q[k])`` with ``Q(x) = floor(x / step + 1/2) step``,
  ``step = 2 pi / encoder_counts_per_rev`` (no quantisation for 0), and
  ``qd_m[k] = qd_k + n_v[k]`` (``velocity_source = "measured"``) or
  ``qd_m[k] = (q_m[k] - q_m[k-1]) / K + n_v[k]`` (``"finite_difference"``, with
  ``q_m[-1] = q_m[0]``: the drive starts from its first reading, so ``qd_m[0] = n_v[0]``);
* the controller at sample k sees the reading of sample ``max(k - d_m, 0)``
  (``sensors.delay_samples = d_m``; before the first delayed reading arrives it holds the
  initial one) and computes ``tau_cmd_k``; saturation gives ``tau_applied_k = sat(tau_cmd_k)``
  (eq. 33), the torque the controller sends and knows: the proposed law's TDE (eq. 29) uses
  this commanded-saturated torque as its "previous applied torque", never the unknown
  physical torque after the actuator;
* the actuator (:func:`lag_stages_into`): the drive receives ``u_k = tau_applied_{k - d_a}``
  (``actuator.delay_samples = d_a``; zero torque for ``k < d_a``), held over the sample, and
  the joint torque follows ``T dtau_j/dt = u_k - tau_j`` (``lag_time_constant_s = T``; for
  ``T = 0``, ``tau_j = u_k``), from ``tau_j(0) = 0``. Within a sample ``u_k`` is constant, so
  the lag has the exact solution ``tau_j(t_k + s) = u_k + (tau_j(t_k) - u_k) exp(-s / T)``,
  evaluated at every RK4 stage time (start, middle and end of each substep): the mechanical
  RK4 then sees the exact torque at its stages, as it sees the disturbance;
* the random disturbance (:func:`random_disturbance_table`) is added to the sinusoidal
  ``tau_d`` at the same stage times.

Randomness: every stream is a :class:`numpy.random.Generator` (PCG64) seeded by
``SeedSequence(scenario.seed, spawn_key=(purpose,))`` -- the ``purpose``-th child of
``SeedSequence(scenario.seed).spawn`` -- one per purpose (:data:`PURPOSES`), generated in
Python before the loop and passed to it as arrays, and only when its model is on. The compiled
loop itself draws nothing, so the same scenario and seed give the same arrays, bit for bit, in
any process, thread or order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit_inline

#: the random streams and their SeedSequence spawn keys
PURPOSES = {"position_noise": 0, "velocity_noise": 1, "disturbance": 2}


def stream(seed: int, purpose: str) -> np.random.Generator:
    """The random generator of ``purpose`` (:data:`PURPOSES`) for a scenario seed: PCG64 seeded
    by ``SeedSequence(seed, spawn_key=(PURPOSES[purpose],))``, which equals
    ``SeedSequence(seed).spawn(3)[PURPOSES[purpose]]``."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(PURPOSES[purpose],))
    return np.random.Generator(np.random.PCG64(ss))


def per_joint(value, n: int, dtype=np.float64) -> np.ndarray:
    """A scenario value that is one number for every joint or a list of one per joint, as an
    ``(n,)`` array (the list's length is checked by the scenario)."""
    if isinstance(value, (tuple, list)):
        return np.array(value, dtype=dtype)
    return np.full(n, value, dtype=dtype)


def quantisation_steps(counts, n: int) -> np.ndarray:
    """``2 pi / counts`` per joint (rad), 0 where ``counts`` is 0 (ideal)."""
    c = per_joint(counts, n, dtype=np.float64)
    out = np.zeros(n)
    on = c > 0
    out[on] = 2.0 * math.pi / c[on]
    return out


@dataclass(frozen=True)
class Sensing:
    """The arrays of the sensed loop (:func:`tdsmc.sim._closed_loop_sensed`), made by
    :func:`sensing_for`: the quantisation step per joint (0: none), the noise samples
    ``(n_steps, n)`` (``(0, n)`` when that noise is off), the velocity source, the two delays
    (samples) and the lag's time constant (s, 0: none)."""

    q_step: np.ndarray
    pos_noise: np.ndarray
    vel_noise: np.ndarray
    finite_difference: bool
    meas_delay: int
    act_delay: int
    lag_T: float

    @property
    def sensors_on(self) -> bool:
        """True when the controller does not see the true state."""
        return bool(self.q_step.any() or self.pos_noise.shape[0] or self.vel_noise.shape[0]
                    or self.finite_difference or self.meas_delay)  # fmt: skip

    @property
    def actuator_on(self) -> bool:
        """True when the joint does not receive the saturated command as it is."""
        return self.act_delay > 0 or self.lag_T > 0.0


def _noise(seed: int, purpose: str, std: np.ndarray, n_steps: int) -> np.ndarray:
    n = std.shape[0]
    if not std.any():
        return np.zeros((0, n))
    z = stream(seed, purpose).standard_normal((n_steps, n))
    return z * std


def sensing_for(scenario, n_steps: int | None = None) -> Sensing | None:
    """The :class:`Sensing` of a scenario, or ``None`` when ``[sensors]`` and ``[actuator]``
    are all off (the plain loop then runs, unchanged)."""
    sen, act = scenario.sensors, scenario.actuator
    if not (sen.active or act.active):
        return None
    n = scenario.n_dof
    if n_steps is None:
        n_steps = scenario.n_steps
    return Sensing(
        q_step=quantisation_steps(sen.encoder_counts_per_rev, n),
        pos_noise=_noise(scenario.seed, "position_noise", per_joint(sen.position_noise_std_rad, n),
                         n_steps),  # fmt: skip
        vel_noise=_noise(scenario.seed, "velocity_noise",
                         per_joint(sen.velocity_noise_std_rad_s, n), n_steps),  # fmt: skip
        finite_difference=sen.velocity_source == "finite_difference",
        meas_delay=int(sen.delay_samples),
        act_delay=int(act.delay_samples),
        lag_T=float(act.lag_time_constant_s),
    )


# ------------------------------------------------------------------------ compiled helpers


@njit_inline
def measure_into(k, q, qd, K, q_step, pos_noise, vel_noise, finite_difference, raw_q, raw_qd):
    """The sensor reading of sample ``k`` from the true ``q, qd`` into ``raw_q[k], raw_qd[k]``:
    ``q_m = floor((q + n_q) / step + 1/2) step`` (no quantisation where ``step`` is 0), ``qd_m
    = qd + n_v`` or, with ``finite_difference``, ``(q_m[k] - q_m[k-1]) / K + n_v`` (0 + n_v at
    k = 0). An empty noise array (shape (0, n)) means no noise."""
    n = q.shape[0]
    has_pn = pos_noise.shape[0] > 0
    has_vn = vel_noise.shape[0] > 0
    for i in range(n):
        x = q[i]
        if has_pn:
            x = x + pos_noise[k, i]
        st = q_step[i]
        if st > 0.0:
            x = math.floor(x / st + 0.5) * st
        raw_q[k, i] = x
        if finite_difference:
            v = 0.0
            if k > 0:
                v = (x - raw_q[k - 1, i]) / K
        else:
            v = qd[i]
        if has_vn:
            v = v + vel_noise[k, i]
        raw_qd[k, i] = v


@njit_inline
def delayed_into(k, delay, history, out):
    """``out = history[max(k - delay, 0)]``: what arrives at sample ``k`` through a delay of
    ``delay`` samples, holding the first entry before then (the measurement delay)."""
    j = k - delay
    # equivalent mutants: `j <= 0` and `j < 1` also set j = 0 only where it is 0 already
    if j < 0:  # pragma: no mutate
        j = 0
    for i in range(out.shape[0]):
        out[i] = history[j, i]


@njit_inline
def actuator_input_into(k, delay, sent, u):
    """``u = sent[k - delay]``, zero before the first command arrives (``k < delay``): the
    torque the drive receives at sample ``k`` through the actuator's transport delay."""
    j = k - delay
    for i in range(u.shape[0]):
        u[i] = sent[j, i] if j >= 0 else 0.0


@njit_inline
def lag_stages_into(k, u, lag, lag_T, h, substeps, dist, buf):
    """The first-order lag over sample ``k``: ``buf[0, j, s] = dist[k, j, s] - tau_j(t_s)`` at
    the RK4 stage times ``t_s`` (start, middle, end of substep ``j``), with the exact solution
    ``tau_j(t + s) = u + (tau_j(t) - u) exp(-s / T)`` for the held input ``u``; advances the lag
    state ``lag`` (the joint torque) to the end of the sample. ``buf`` (shape
    ``(1, substeps, 3, n)``) then serves as the disturbance table of one sample, with a zero
    applied torque: the plant's ``0 - (tau_d - tau_j)`` is ``tau_j - tau_d``."""
    e_half = math.exp(-0.5 * h / lag_T)
    e_full = math.exp(-h / lag_T)
    n = u.shape[0]
    for j in range(substeps):
        for i in range(n):
            d = lag[i] - u[i]
            buf[0, j, 0, i] = dist[k, j, 0, i] - lag[i]
            buf[0, j, 1, i] = dist[k, j, 1, i] - (u[i] + d * e_half)
            end = u[i] + d * e_full
            buf[0, j, 2, i] = dist[k, j, 2, i] - end
            lag[i] = end


@njit_inline
def lag_step_means_into(u, lag, lag_T, h, substeps, out):
    """The first-order lag over one sample for a plant that holds its torque over each step of
    length ``h`` (MuJoCo): ``out[j]`` is the lag's mean over step ``j``,
    ``u + (tau_j - u) (T / h) (1 - exp(-h / T))`` (so each step gets the exact impulse of the
    lag), ``tau_j`` its value at the step's start; advances ``lag`` to the end of the sample."""
    e_full = math.exp(-h / lag_T)
    mean = (lag_T / h) * (1.0 - e_full)
    for j in range(substeps):
        for i in range(u.shape[0]):
            d = lag[i] - u[i]
            out[j, i] = u[i] + d * mean
            lag[i] = u[i] + d * e_full


# ------------------------------------------------------------ random band-limited disturbance


def random_disturbance_lines(seed: int, std, bandwidth_hz: float, duration_s: float):
    """The random disturbance as a sum of sinusoids: ``(f, a, b)`` with
    ``w_i(t) = sum_m a[m, i] cos(2 pi f[m] t) + b[m, i] sin(2 pi f[m] t)``.

    The frequencies are every multiple of ``1 / T_p`` in ``(0, bandwidth_hz]``,
    ``f_m = m / T_p``, ``m = 1 .. M``, ``M = floor(bandwidth_hz T_p)``, with the period
    ``T_p = 2 duration_s`` (so that the signal does not repeat within the run); ``a, b`` are
    independent ``N(0, std_i^2 / M)`` draws of the ``"disturbance"`` stream. So ``w_i(t)`` is a
    zero-mean Gaussian process of variance ``std_i^2`` at every t whose (one-sided) spectrum is
    ``M`` lines of equal power ``std_i^2 / M`` spaced ``1 / T_p`` apart from ``1 / T_p`` to
    ``bandwidth_hz``: flat with density ``std_i^2 / bandwidth_hz`` up to the bandwidth, nothing
    above it."""
    std = np.asarray(std, dtype=np.float64)
    n = std.shape[0]
    T_p = 2.0 * float(duration_s)
    M = int(math.floor(float(bandwidth_hz) * T_p + 1e-9))
    M = max(M, 1)
    rng = stream(seed, "disturbance")
    ab = rng.standard_normal((2, M, n)) * (std / math.sqrt(M))
    f = np.arange(1, M + 1, dtype=np.float64) / T_p
    return f, ab[0], ab[1]


def random_disturbance_table(seed: int, std, bandwidth_hz: float, K: float, n_steps: int,
                             substeps: int) -> np.ndarray:  # fmt: skip
    """The random disturbance (:func:`random_disturbance_lines`) at every RK4 stage time of a
    run, shape ``(n_steps - 1, substeps, 3, n)`` like :func:`tdsmc.plant.disturbance_table`:
    ``out[k, j, s] = w(k K + (j + s / 2) h)``, ``h = K / substeps``.

    The stage times are the points ``r delta`` (``delta = h / 2``) of a uniform grid over the
    run, and ``T_p / delta = 4 substeps (n_steps - 1)`` is an integer, so the sum of sinusoids is
    evaluated at all of them at once by one inverse real FFT of that length (the line ``m`` is
    the FFT bin ``m``); the first half of the period is the run."""
    std = np.asarray(std, dtype=np.float64)
    n = std.shape[0]
    n_int = max(int(n_steps) - 1, 0)
    S = int(substeps)
    out = np.zeros((n_int, S, 3, n))
    if n_int == 0 or not std.any():
        return out
    duration = n_int * float(K)
    f, a, b = random_disturbance_lines(seed, std, bandwidth_hz, duration)
    L = 4 * S * n_int  # grid points over the period T_p = 2 duration
    M = f.shape[0]
    # equivalent mutant: `L // 3` also holds the M + 1 <= L // 3 + 1 bins of any bandwidth below
    # the sampling Nyquist frequency (the scenario's bound), and irfft zero-pads the rest
    X = np.zeros((L // 2 + 1, n), dtype=np.complex128)  # pragma: no mutate
    X[1 : M + 1] = (0.5 * L) * (a - 1j * b)
    w = np.fft.irfft(X, n=L, axis=0)
    idx = (2 * S * np.arange(n_int))[:, None, None] + (2 * np.arange(S))[None, :, None] + (
        np.arange(3)[None, None, :])  # fmt: skip
    out[...] = w[idx]
    return out
