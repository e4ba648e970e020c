"""Tests common to every controller: parameter validation (the paper's conditions), Table 1
defaults, the plain-Python step API against the compiled loop, reaching on an exactly modelled
1-DOF plant, and the paper's 20 s scenario on the FARA AT2 with the paper's qualitative claims.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _helpers import rk4_hold
from tdsmc import sim
from tdsmc.controllers import (
    PAPER_CONTROLLERS,
    REGISTRY,
    ControllerError,
    CTCParams,
    GNTSMCParams,
    NFTSMCParams,
    NTSMCParams,
    ProposedParams,
    resolve,
)
from tdsmc.robots import fara_at2 as F
from tdsmc.scenario import Scenario
from tdsmc.sim import simulate

ALL = (*PAPER_CONTROLLERS, "ctc")

# ------------------------------------------------------------------------------------------
# 7. parameter validation: every condition the paper states, with the field and value named
# ------------------------------------------------------------------------------------------

NAN = float("nan")
#: (class, keyword arguments, field named in the message, value shown in the message)
INVALID = [
    # Theorem 1 / eqs. (31), (47), (52): 0 < a < 1, r > 0, h even positive integer
    (ProposedParams, {"a1": 0.0}, "a1", "0.0"),
    (ProposedParams, {"a1": 1.0}, "a1", "1.0"),
    (ProposedParams, {"a2": 1.5}, "a2", "1.5"),
    (ProposedParams, {"a3": -0.1}, "a3", "-0.1"),
    (ProposedParams, {"r1": 0.0}, "r1", "0.0"),
    (ProposedParams, {"r2": -5.0}, "r2", "-5.0"),
    (ProposedParams, {"r3": 0.0}, "r3", "0.0"),
    (ProposedParams, {"h1": 3}, "h1", "3"),
    (ProposedParams, {"h2": 0}, "h2", "0"),
    (ProposedParams, {"h3": -2}, "h3", "-2"),
    (ProposedParams, {"h1": 2.5}, "h1", "2.5"),
    # l3, l5, l7 > 1 and 0.5 < l4, l6, l8 < 1
    (ProposedParams, {"l3": 1.0}, "l3", "1.0"),
    (ProposedParams, {"l5": 0.9}, "l5", "0.9"),
    (ProposedParams, {"l7": 1.0}, "l7", "1.0"),
    (ProposedParams, {"l4": 0.5}, "l4", "0.5"),
    (ProposedParams, {"l6": 1.0}, "l6", "1.0"),
    (ProposedParams, {"l8": 0.3}, "l8", "0.3"),
    # positive gains (scalars or per joint), chi > 0 (and small), J_bar positive diagonal
    (ProposedParams, {"m3": 0.0}, "m3", "0.0"),
    (ProposedParams, {"m4": -2.0}, "m4", "-2.0"),
    (ProposedParams, {"m5": 0.0}, "m5", "0.0"),
    (ProposedParams, {"m6": -1.0}, "m6", "-1.0"),
    (ProposedParams, {"m7": (3.0, -1.0, 3.0)}, "m7", "-1.0"),
    (ProposedParams, {"m8": -3.0}, "m8", "-3.0"),
    (ProposedParams, {"zeta_bar": 0.0}, "zeta_bar", "0.0"),
    (ProposedParams, {"xi_bar": -0.001}, "xi_bar", "-0.001"),
    (ProposedParams, {"dW_bar": 0.0}, "dW_bar", "0.0"),
    (ProposedParams, {"chi": 0.0}, "chi", "0.0"),
    (ProposedParams, {"chi": -1e-5}, "chi", "-1e-05"),
    (ProposedParams, {"chi": 1.0}, "chi", "1.0"),
    (ProposedParams, {"chi": NAN}, "chi", "nan"),
    (ProposedParams, {"J_bar": (0.4, 0.0, 0.2)}, "J_bar", "0.0"),
    (ProposedParams, {"J_bar": (0.4, -0.4, 0.2)}, "J_bar", "-0.4"),
    (ProposedParams, {"psi_form": "literal"}, "psi_form", "literal"),
    (ProposedParams, {"tde_torque": "delayed"}, "tde_torque", "delayed"),
    # NTSMC: zeta1, zeta2 positive odd, 1 < zeta1/zeta2 < 2; positive gains
    (NTSMCParams, {"zeta1": 6}, "zeta1", "6"),
    (NTSMCParams, {"zeta2": 4, "zeta1": 7}, "zeta2", "4"),
    (NTSMCParams, {"zeta1": 11}, "zeta1/zeta2", "11/5"),
    (NTSMCParams, {"zeta1": 5}, "zeta1/zeta2", "5/5"),
    (NTSMCParams, {"zeta1": 3}, "zeta1/zeta2", "3/5"),
    (NTSMCParams, {"H": 0.0}, "H", "0.0"),
    (NTSMCParams, {"kappa1": -14.0}, "kappa1", "-14.0"),
    (NTSMCParams, {"kappa2": 0.0}, "kappa2", "0.0"),
    # NFTSMC: 1 < h2 < 2, h1 > h2; positive gains
    (NFTSMCParams, {"h2": 1.0}, "h2", "1.0"),
    (NFTSMCParams, {"h2": 2.0, "h1": 2.5}, "h2", "2.0"),
    (NFTSMCParams, {"h1": 1.3}, "h1", "1.3"),
    (NFTSMCParams, {"K": 0.0}, "K", "0.0"),
    (NFTSMCParams, {"T": -0.3}, "T", "-0.3"),
    (NFTSMCParams, {"kappa1": 0.0}, "kappa1", "0.0"),
    # GNTSMC: z1 >= 2, t_bar > 0, 0 < Xi < 1; positive gains
    (GNTSMCParams, {"z1": 1.5}, "z1", "1.5"),
    (GNTSMCParams, {"z1": (2.0, 1.9, 2.0)}, "z1", "1.9"),
    (GNTSMCParams, {"Xi": 1.0}, "Xi", "1.0"),
    (GNTSMCParams, {"Xi": 0.0}, "Xi", "0.0"),
    (GNTSMCParams, {"t_bar": 0.0}, "t_bar", "0.0"),
    (GNTSMCParams, {"rho1": 0.0}, "rho1", "0.0"),
    (GNTSMCParams, {"rho2": -0.1}, "rho2", "-0.1"),
    (GNTSMCParams, {"kappa3_bar": 0.0}, "kappa3_bar", "0.0"),
    (GNTSMCParams, {"L": 0.0}, "L", "0.0"),
    (CTCParams, {"Kp": 0.0}, "Kp", "0.0"),
]


@pytest.mark.parametrize(
    ("cls", "kwargs", "field", "shown"),
    INVALID,
    ids=[f"{c.__name__}-{'-'.join(f'{k}={v}' for k, v in kw.items())}" for c, kw, _, _ in INVALID],
)
def test_invalid_parameters_rejected(cls, kwargs, field, shown):
    with pytest.raises(ControllerError) as info:
        cls(**kwargs)
    msg = str(info.value)
    assert f"{cls.__name__}.{field}" in msg
    assert shown in msg
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("cls", list(REGISTRY.values()), ids=list(REGISTRY))
def test_unknown_keys_rejected(cls):
    with pytest.raises(ControllerError, match=rf"{cls.__name__}\.gamma_bar: unknown parameter"):
        cls(gamma_bar=1.0)


def test_ntsmc_zero_zeta2_rejected():
    with pytest.raises(ControllerError, match=r"NTSMCParams\.zeta2: got 0"):
        NTSMCParams(zeta2=0)


def test_model_condition_message_is_clean():
    with pytest.raises(ControllerError) as info:
        ProposedParams(a1=1.5)
    assert str(info.value) == "ProposedParams.a1: got 1.5; expected 0 < a1 < 1 (Theorem 1)"


@pytest.mark.parametrize(
    "make",
    [
        lambda: ProposedParams(J_bar=()),
        lambda: ProposedParams(m3=()),
        lambda: GNTSMCParams(z1=()),
    ],
)
def test_empty_per_joint_tuples_rejected(make):
    with pytest.raises(ControllerError, match="at least 1"):
        make()


def test_wrong_length_per_joint_rejected_at_pack():
    with pytest.raises(
        ControllerError, match=r"NTSMCParams\.kappa1: got 2 values; expected 1 or n_dof = 3"
    ):
        NTSMCParams(kappa1=(14.0, 14.0)).pack(3, 1e-3, np.full(3, 35.0))


def test_boundary_values_accepted():
    """The non-strict conditions are accepted at their boundary; per-joint gains are allowed."""
    GNTSMCParams(z1=2.0)
    GNTSMCParams(z1=(2.0, 3.0, 2.5))
    NTSMCParams(zeta1=9, zeta2=5)
    NFTSMCParams(h1=1.9, h2=1.8)
    ProposedParams(h1=4, h2=6, h3=8, m7=(3.0, 2.0, 1.0), J_bar=(1.0, 2.0))


def test_parameters_are_frozen():
    p = ProposedParams()
    with pytest.raises(Exception):  # pydantic: frozen instance
        p.chi = 0.5
    assert p.chi == 1e-5


def test_resolve_and_registry():
    assert set(PAPER_CONTROLLERS) <= set(REGISTRY)
    for name, cls in REGISTRY.items():
        assert isinstance(resolve(name), cls) and cls.name == name
    p = ProposedParams(chi=0.01)
    assert resolve(p) is p
    with pytest.raises(ControllerError, match="nosuch"):
        resolve("nosuch")


def test_defaults_are_table1():
    """The paper's Table 1, literally."""
    p = ProposedParams()
    assert p.J_bar == (0.4, 0.4, 0.2) and (p.zeta_bar, p.xi_bar) == (50.0, 0.001)
    assert (p.m3, p.m4, p.l3, p.l4, p.a1, p.r1, p.h1) == (2.0, 2.0, 1.5, 0.7, 0.4, 5.0, 2)
    assert (p.m5, p.m6, p.l5, p.l6, p.a2, p.r2, p.h2, p.chi) == (5, 5, 1.25, 0.8, 0.4, 5, 2, 1e-5)
    assert (p.m7, p.m8, p.l7, p.l8, p.a3, p.r3, p.h3, p.dW_bar) == (
        3,
        3,
        1.25,
        0.8,
        0.3,
        100,
        4,
        0.008,
    )
    assert (p.tde_torque, p.psi_form) == ("applied", "exact")
    n = NTSMCParams()
    assert (n.H, n.kappa1, n.kappa2, n.zeta1, n.zeta2) == (0.3, 14.0, 5.0, 7, 5)
    f = NFTSMCParams()
    assert (f.K, f.T, f.kappa1, f.kappa2, f.h1, f.h2) == (5.0, 0.3, 14.0, 5.0, 1.61, 7 / 5)
    g = GNTSMCParams()
    assert (g.rho1, g.rho2, g.z1, g.t_bar, g.Xi, g.kappa3_bar, g.L) == (
        5,
        0.1,
        2,
        0.05,
        0.5,
        20,
        5000,
    )


def test_settling_bounds_are_papers():
    """Section 4: T_max = T_s + T_r + T_c = 0.97 + 1.28 + 2.96 = 5.21 s (sum of rounded terms)."""
    b = ProposedParams().settling_bounds(3)
    assert (round(b["T_s"], 2), round(b["T_r"], 2), round(b["T_c"], 2)) == (0.97, 1.28, 2.96)
    assert b["T_max"] == pytest.approx(b["T_s"] + b["T_r"] + b["T_c"])
    assert b["T_max"] == pytest.approx(5.21, abs=0.01)


# ------------------------------------------------------------------------------------------
# the paper scenario, one run per controller (shared by the tests below)
# ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scenario():
    return Scenario()


@pytest.fixture(scope="module")
def paper_runs(scenario):
    return {name: simulate(scenario, name) for name in ALL}


# ------------------------------------------------------------------------------------------
# 10. plain-Python step API == the compiled loop inside simulate, bit for bit
# ------------------------------------------------------------------------------------------


def _nominal_model(scenario, name, q, qd):
    """M0, h0 as the simulator forms them (CTC gets the true model), with the simulator's own
    function when it has one, so that a bit-for-bit comparison is about the controller only."""
    rp = scenario.robot_model().rp
    u = scenario.uncertainty
    scales = np.array(
        [1.0, 1.0, 1.0] if name == "ctc" else [u.inertia_scale, u.coriolis_scale, u.gravity_scale]
    )
    build = getattr(sim, "nominal_model", None)
    if build is not None:
        M0, h0 = np.zeros((3, 3)), np.zeros(3)
        build(scales, rp, q, qd, M0, h0)
        return M0, h0
    M0 = scales[0] * F.mass_matrix(q, rp)
    return M0, scales[1] * F.coriolis_times_qd(q, qd, rp) + scales[2] * F.gravity(q, rp)


@pytest.mark.parametrize("name", ALL)
def test_step_reproduces_simulate_bit_for_bit(paper_runs, scenario, name):
    """Feed ``step`` the recorded states and references of the first 200 samples (the
    saturated start included): every applied torque (the default) and commanded torque
    (``returns="commanded"``) equals the compiled loop's exactly, and ``step`` never modifies
    the state it is given."""
    r = paper_runs[name]
    ctrl = resolve(name)
    K = scenario.time.sample_time_s
    tau_max = scenario.tau_max_array()
    fast = ctrl.make_step(3, sample_time=K, tau_max=tau_max, returns="commanded")
    state = ctrl.init(3)
    state_fast = ctrl.init(3)
    for k in range(200):
        M0, h0 = _nominal_model(scenario, name, r.q[k], r.qd[k])
        ref = (r.q_ref[k], r.qd_ref[k], r.qdd_ref[k])
        before = state.copy()
        tau, new_state = ctrl.step(
            state, k * K, r.q[k], r.qd[k], ref, sample_time=K, tau_max=tau_max, M0=M0, h0=h0
        )
        assert np.array_equal(state, before)  # input not mutated
        assert new_state is not state
        assert np.array_equal(tau, r.tau_applied[k]), k
        tau_f, state_fast = fast(state_fast, r.t[k], r.q[k], r.qd[k], ref, M0=M0, h0=h0)
        assert np.array_equal(tau_f, r.tau_cmd[k]) and np.array_equal(state_fast, new_state)
        state = new_state
    if name == "proposed":  # the saturated start is in the compared window
        assert np.any(np.abs(r.tau_cmd[:200]) > tau_max)


def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def _signed_pow(x, a):
    return math.copysign(abs(x) ** a, x) if x != 0 else 0.0


def _law_from_the_paper(name, p, e, ed, qdd_ref, M0, h0):
    """NTSMC eqs. (58)-(61), NFTSMC eqs. (62)-(64) (with the factor h1 of ambiguity 10) and
    computed torque, written out here from the equations (no tdsmc code), one joint at a time."""
    n = len(e)
    acc = []
    for i in range(n):
        if name == "ntsmc":
            H, k1, k2, rho = p.vec("H", n)[i], p.vec("kappa1", n)[i], p.vec("kappa2", n)[i], p.zeta1 / p.zeta2
            s = (1 + e[i] ** 2) ** rho * math.atan(e[i]) + H * _signed_pow(ed[i], rho)  # (58), (59)
            Mi = (  # (61)
                1 / (H * rho) * (1 + e[i] ** 2) ** (rho - 1) * _signed_pow(ed[i], 2 - rho)
                * (1 + 2 * rho * e[i] * math.atan(e[i]))
            )  # fmt: skip
            acc.append(qdd_ref[i] - Mi - (k1 * _sign(s) + k2 * s))  # (60), before J0, V0, G0
        elif name == "nftsmc":
            K, T = p.vec("K", n)[i], p.vec("T", n)[i]
            k1, k2, h1, h2 = p.vec("kappa1", n)[i], p.vec("kappa2", n)[i], p.h1, p.h2
            s = e[i] + K * _signed_pow(e[i], h1) + T * _signed_pow(ed[i], h2)  # (62)
            Pi = _signed_pow(ed[i], 2 - h2) / (h2 * T) * (1 + K * h1 * abs(e[i]) ** (h1 - 1))  # (64)
            acc.append(qdd_ref[i] - Pi - (k1 * _sign(s) + k2 * s))  # (63)
        else:  # ctc
            acc.append(qdd_ref[i] - p.vec("Kp", n)[i] * e[i] - p.vec("Kd", n)[i] * ed[i])
    return np.asarray(M0) @ np.asarray(acc) + np.asarray(h0)


_PLAIN_PYTHON_STEPS = """
import sys, numpy as np
from tdsmc.controllers import resolve
d = np.load(sys.argv[1])
ctrl = resolve(sys.argv[2])
state = ctrl.init(3)
out = []
for k in range(d["q"].shape[0]):
    kw = {"M0": d["M0"][k], "h0": d["h0"][k]} if ctrl.uses_model else {}
    tau, state = ctrl.step(state, float(d["t"][k]), d["q"][k], d["qd"][k],
                           (d["q_ref"][k], d["qd_ref"][k], d["qdd_ref"][k]),
                           sample_time=float(d["K"]), tau_max=d["tau_max"],
                           returns="commanded", **kw)
    out.append(tau)
np.save(sys.argv[3], np.array(out))
"""


@pytest.mark.parametrize("name", ALL)
def test_step_matches_an_independent_implementation(paper_runs, scenario, name, tmp_path):
    """The compiled loop's commanded torques over the first 200 samples (the saturated start
    included) against code that is not the compiled kernel: for NTSMC, NFTSMC and CTC the laws
    written out above from the paper's equations; for the stateful laws (proposed: TDE,
    auxiliary system; GNTSMC: super-twisting integral) the same kernels run as plain Python
    (NUMBA_DISABLE_JIT=1, another process), which catches what compilation changes. Tolerance
    1e-12 of the torque's size: rounding only (pow/atan/sin through different libm paths)."""
    import os
    import subprocess
    import sys

    r = paper_runs[name]
    ctrl = resolve(name)
    n_k = 200
    models = [_nominal_model(scenario, name, r.q[k], r.qd[k]) for k in range(n_k)]
    if name in ("ntsmc", "nftsmc", "ctc"):
        got = np.array(
            [
                _law_from_the_paper(
                    name, ctrl, r.e[k], r.ed[k], r.qdd_ref[k], models[k][0], models[k][1]
                )
                for k in range(n_k)
            ]
        )
    else:
        data = tmp_path / "in.npz"
        np.savez(
            data,
            t=r.t[:n_k], q=r.q[:n_k], qd=r.qd[:n_k], q_ref=r.q_ref[:n_k], qd_ref=r.qd_ref[:n_k],
            qdd_ref=r.qdd_ref[:n_k], M0=np.array([m[0] for m in models]),
            h0=np.array([m[1] for m in models]), K=scenario.time.sample_time_s,
            tau_max=scenario.tau_max_array(),
        )  # fmt: skip
        import tdsmc

        # the same tdsmc tree as this process, however it was put on the path
        src = os.path.dirname(os.path.dirname(os.path.abspath(tdsmc.__file__)))
        path = os.pathsep.join([src] + [p for p in [os.environ.get("PYTHONPATH")] if p])
        env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=path)
        subprocess.run(
            [sys.executable, "-c", _PLAIN_PYTHON_STEPS, str(data), name, str(tmp_path / "out.npy")],
            env=env,
            check=True,
        )
        got = np.load(tmp_path / "out.npy")
    scale = np.abs(r.tau_cmd[:n_k]).max()
    assert np.abs(got - r.tau_cmd[:n_k]).max() <= 1e-12 * scale


def test_model_based_step_needs_model():
    with pytest.raises(ValueError, match="M0 and h0"):
        NTSMCParams().step(NTSMCParams().init(1), 0.0, [0.1], [0.0], ([0.0], [0.0], [0.0]))
    # a model-free law runs without them; the default tau_max is no limit
    tau, _ = ProposedParams(J_bar=(0.4,)).step(
        ProposedParams(J_bar=(0.4,)).init(1), 0.0, [0.1], [0.0], ([0.0], [0.0], [0.0])
    )
    assert np.isfinite(tau).all()


def test_proposed_j_bar_length_must_match_dof():
    with pytest.raises(ControllerError, match="J_bar"):
        ProposedParams().make_step(2)


# ------------------------------------------------------------------------------------------
# 5. reaching on an exactly modelled 1-DOF plant
# ------------------------------------------------------------------------------------------

J_P, MGL_P = 0.5, 2.0  # pendulum J q'' + m g l sin q = tau, no friction, no disturbance


def run_pendulum(ctrl, K, T, q0=0.2):
    """Pendulum tracking q_d = 0.5 sin t from q(0) = 0.2, q'(0) = 0; ZOH, 2 RK4 substeps, no
    torque limit. The controller's compiled kernel (the function ``make_step`` wraps) is called
    with the exact model M0 = J, h0 = m g l sin q, and its sliding variable (internal 0: S or
    s) and the tracking error are returned."""
    p = ctrl.pack(1, K, np.array([np.inf]))
    kernel = type(ctrl).kernel
    state = ctrl.init(1)
    tau = np.empty(1)
    io = np.zeros((max(len(ctrl.internals), 1), 1))
    q, qd = q0, 0.0

    def acc(q, u):
        return (u - MGL_P * math.sin(q)) / J_P

    n = int(round(T / K))
    s_out, e_out = np.empty(n), np.empty(n)
    for k in range(n):
        t = k * K
        kernel(
            p,
            state,
            t,
            np.array([q]),
            np.array([qd]),
            np.array([0.5 * math.sin(t)]),
            np.array([0.5 * math.cos(t)]),
            np.array([-0.5 * math.sin(t)]),
            np.array([[J_P]]),
            np.array([MGL_P * math.sin(q)]),
            tau,
            io,
        )
        s_out[k], e_out[k] = io[0, 0], q - 0.5 * math.sin(t)
        q, qd = rk4_hold(q, qd, tau[0], acc, K)
    return np.arange(n) * K, s_out, e_out


def reach_time(t, x, tol):
    """First time after which |x| < tol for the rest of the run (inf if never)."""
    above = np.nonzero(np.abs(x) >= tol)[0]
    if len(above) == 0:
        return 0.0
    return float(t[above[-1] + 1]) if above[-1] + 1 < len(t) else math.inf


T_MAX_1DOF = ProposedParams(J_bar=(0.4,)).settling_bounds()["T_max"]  # 4.86 s for n = 1

#: (id, controller, K, tolerance on |s|, run length, latest allowed reaching time)
# "Reaches zero" in discrete time: S or s enters |.| < tol and stays there to the end of the
# run (at least 1 s). The tolerances are the sampled loop's own floors: the proposed law's
# dW_bar sign(S) term moves S by ~K dW_bar / J_bar per sample (band 3e-5 at 1 ms); GNTSMC's
# super-twisting gets below 1e-5; NTSMC / NFTSMC switch kappa1 = 14 each sample, a band of
# 3.5e-4 at K = 1 ms that shrinks ~10x at K = 0.1 ms (the second rows). Measured reaching
# times: proposed 0.24 s, GNTSMC 0.41 s, NTSMC 0.72 / 0.59 s, NFTSMC 0.56 / 0.58 s.
REACH_CASES = [
    ("proposed", ProposedParams(J_bar=(0.4,)), 1e-3, 1e-4, 6.0, T_MAX_1DOF),
    ("gntsmc", GNTSMCParams(), 1e-3, 1e-4, 3.0, 2.0),
    ("ntsmc", NTSMCParams(), 1e-3, 1e-3, 3.0, 2.0),
    ("nftsmc", NFTSMCParams(), 1e-3, 1e-3, 3.0, 2.0),
    ("ntsmc-K1e-4", NTSMCParams(), 1e-4, 1e-4, 1.5, 1.0),
    ("nftsmc-K1e-4", NFTSMCParams(), 1e-4, 1e-4, 1.5, 1.0),
]


@pytest.mark.parametrize(
    ("ctrl", "K", "tol", "T", "t_max"),
    [c[1:] for c in REACH_CASES],
    ids=[c[0] for c in REACH_CASES],
)
def test_sliding_variable_reaches_zero_on_exact_1dof_model(ctrl, K, tol, T, t_max):
    t, s, e = run_pendulum(ctrl, K, T)
    t_reach = reach_time(t, s, tol)
    assert t_reach <= t_max, t_reach
    assert T - t_reach >= 0.5
    if ctrl.name != "gntsmc":  # GNTSMC starts on its surface (s(0) = 0, test_baselines.py)
        assert abs(s[0]) > 10 * tol
    # on the surface the error follows it down: |e| small at the end
    assert np.abs(e[t > T - 0.5]).max() < 2e-4


def test_proposed_reaching_time_does_not_depend_much_on_initial_error():
    """Fixed time: from e(0) = 0.02 .. 1.5 rad the proposed S reaches 1e-4 well inside T_max."""
    ctrl = ProposedParams(J_bar=(0.4,))
    for q0 in (0.02, 1.5):
        t, s, _ = run_pendulum(ctrl, 1e-3, 2.5, q0=q0)
        assert reach_time(t, s, 1e-4) < min(T_MAX_1DOF, 2.0)


# ------------------------------------------------------------------------------------------
# 6. the paper scenario (section 4) on the FARA AT2, closed-form plant
# ------------------------------------------------------------------------------------------


#: RMSE (rad, 2-20 s, closed-form plant, 2 substeps) measured at this commit, joints 1-3
MEASURED_RMSE = {
    "proposed": (3.597e-8, 1.056e-7, 8.385e-8),
    "gntsmc": (1.675e-6, 6.248e-6, 6.808e-5),
    "nftsmc": (4.064e-5, 4.794e-5, 2.674e-4),
    "ntsmc": (4.040e-5, 5.065e-5, 2.750e-4),
    "ctc": (2.246e-3, 4.509e-3, 1.232e-2),
}
RMSE_REL = 0.1


@pytest.mark.parametrize("name", ALL)
def test_paper_scenario_runs_to_a_bounded_result(paper_runs, scenario, name):
    r = paper_runs[name]
    assert r.status == "ok", r.message
    assert len(r.t) == 20001 and r.t[-1] == pytest.approx(20.0)
    for a in (r.q, r.qd, r.tau_cmd, r.tau_applied, *r.internals.values()):
        assert np.isfinite(a).all()
    tau_max = scenario.tau_max_array()
    assert np.all(np.abs(r.tau_applied) <= tau_max)
    assert np.array_equal(r.tau_applied, np.clip(r.tau_cmd, -tau_max, tau_max))
    rmse = r.rmse
    assert np.isfinite(rmse).all()
    # Regression pin of the RMSE (2-20 s) per joint, within RMSE_REL of the values measured at
    # this commit. The margin comes from the measured variability of these numbers under
    # changes that do not change the method: RK4 substeps 2 -> 4 moves them by at most 1.8 %
    # (GNTSMC joint 2; proposed 0.9 %, NTSMC 1.1 %), the MuJoCo plant instead of the closed
    # form by at most 3.3 % (GNTSMC joint 2), plain Python vs compiled by < 1e-12. RMSE_REL is
    # 3x the largest of these. CTC is our own yardstick (exact rigid-body model + PD).
    np.testing.assert_allclose(rmse, MEASURED_RMSE[name], rtol=RMSE_REL)


# The following are the paper's own qualitative claims (section 4, Table 2, Figures 5, 8, 10),
# asserted as regression guards with generous margins. They are properties the paper reports,
# not values tuned here. Measured (joint 1, 2, 3):
#   RMSE   proposed 3.6e-8 1.1e-7 8.4e-8 | GNTSMC 1.7e-6 6.2e-6 6.8e-5
#          NFTSMC   4.1e-5 4.8e-5 2.7e-4 | NTSMC  4.0e-5 5.1e-5 2.8e-4
#   t_conv (|e| < 1e-3 for good) proposed .27 .21 .20 | GNTSMC .35 .32 .32 |
#          NFTSMC .52 .42 .44 | NTSMC .67 .53 .56 s
#   chattering (RMS of tau above 50 Hz) proposed .03 .02 .06 | GNTSMC 1.3 1.1 .29 |
#          NFTSMC 27 31 9.3 | NTSMC 27 31 9.3 N.m
# Not asserted: "NFTSMC slightly more accurate than NTSMC" -- it does not hold on joint 1 here
# (4.06e-5 vs 4.04e-5).


def test_paper_claim_proposed_accuracy(paper_runs):
    """Table 2: the proposed law's RMSE (2..20 s) is 3.822e-8, 1.065e-7, 9.174e-8 rad. Ours is
    within 9 % of it on every joint; asserted within RMSE_REL (10 %, the measured variability
    times 3, see above) of the paper's own numbers, so a 10-30x regression cannot hide."""
    np.testing.assert_allclose(
        paper_runs["proposed"].rmse, (3.822e-8, 1.065e-7, 9.174e-8), rtol=RMSE_REL
    )


@pytest.mark.parametrize("baseline", ["ntsmc", "nftsmc", "gntsmc"])
def test_paper_claim_proposed_more_accurate_than_each_baseline(paper_runs, baseline):
    assert np.all(5 * paper_runs["proposed"].rmse < paper_runs[baseline].rmse)


def test_paper_claim_gntsmc_more_accurate_than_ntsmc_nftsmc(paper_runs):
    g = paper_runs["gntsmc"].rmse
    assert np.all(2 * g < paper_runs["ntsmc"].rmse)
    assert np.all(2 * g < paper_runs["nftsmc"].rmse)
    for name in ("ntsmc", "nftsmc"):  # Table 2: 1e-4 .. 1e-5 rad
        assert np.all((paper_runs[name].rmse > 1e-5) & (paper_runs[name].rmse < 1e-3))


def test_paper_claim_convergence_order(paper_runs):
    """Figure 8: NTSMC slowest, then NFTSMC, GNTSMC, and the proposed law fastest (~0.3 s on
    every joint, far inside T_max = 5.21 s)."""
    tc = {n: paper_runs[n].convergence_time for n in PAPER_CONTROLLERS}
    assert np.all(tc["proposed"] < tc["gntsmc"])
    assert np.all(tc["gntsmc"] < tc["nftsmc"])
    assert np.all(tc["nftsmc"] < tc["ntsmc"])
    assert np.all(tc["proposed"] < 0.6)


def test_paper_claim_chattering(paper_runs):
    """Figure 10: NTSMC and NFTSMC chatter; GNTSMC and the proposed law are smooth."""
    ch = {n: np.asarray(paper_runs[n].metrics()["chattering"]) for n in PAPER_CONTROLLERS}
    for rough in ("ntsmc", "nftsmc"):
        for smooth in ("gntsmc", "proposed"):
            assert np.all(ch[rough] > 10 * ch[smooth])


def test_paper_claim_auxiliary_state_vanishes(paper_runs, scenario):
    """Figure 5: gamma returns to zero rapidly once the saturated start is over -- within T_c of
    the last saturated sample it is inside the explicit-Euler band K xi_bar / J_bar
    (measured: 0.13 s after the last saturated sample at t = 0.066 s)."""
    r = paper_runs["proposed"]
    p = ProposedParams()
    T_c = p.settling_bounds(3)["T_c"]
    sat = np.any(np.abs(r.tau_cmd) > scenario.tau_max_array(), axis=1)
    assert sat.any()
    t_last = r.t[np.nonzero(sat)[0][-1]]
    band = scenario.time.sample_time_s * p.xi_bar / np.asarray(p.J_bar)
    after = r.t > t_last + T_c
    assert np.all(np.abs(r.internals["gamma"][after]) <= band)
    assert np.all(np.abs(r.internals["gamma"][r.t > 0.5]) <= band)


def test_switched_exponents_at_the_switch():
    """n = l^sign(|x| - 1) and l^sign(1 - |x|): l^0 = 1 exactly at |x| = 1 (mutation testing)."""
    from tdsmc.controllers.common import switched_exponent_down, switched_exponent_up

    for x in (1.0, -1.0):
        assert switched_exponent_up(x, 1.5) == 1.0
        assert switched_exponent_down(x, 0.7) == 1.0
    assert switched_exponent_up(1.5, 1.5) == 1.5 and switched_exponent_up(-0.5, 1.5) == 1 / 1.5
    assert switched_exponent_down(1.5, 0.7) == 1 / 0.7 and switched_exponent_down(0.5, 0.7) == 0.7


def test_state_sizes_are_the_documented_layouts():
    """The state a user carries between steps has exactly the entries the kernels use: one
    sample counter for the stateless laws, 3 per joint + 1 for GNTSMC (mutation testing)."""
    from tdsmc.controllers import resolve

    assert resolve("gntsmc").init(3).shape == (10,)
    assert resolve("gntsmc").init(1).shape == (4,)
    for name in ("ntsmc", "nftsmc", "ctc"):
        assert resolve(name).init(3).shape == (1,)


def test_ctc_defaults_are_critically_damped_at_20_rad_s():
    """CTCParams' documented default: the error dynamics e'' + Kd e' + Kp e = 0 critically damped
    with natural frequency 20 rad/s (Kp = w^2, Kd = 2 w). A mutation-testing survivor."""
    p = resolve("ctc")
    w = 20.0
    assert p.Kp == w * w and p.Kd == 2.0 * w


@pytest.mark.parametrize("name", ["ctc", "ntsmc", "nftsmc"])
def test_sample_counter_counts_samples(name):
    """The stateless laws keep one number of state, the sample count k (a mutation-testing
    survivor: nothing read it)."""
    ctrl = resolve(name)
    step = ctrl.make_step(3, sample_time=1e-3)
    state = ctrl.init(3)
    q = np.array([0.1, 0.2, -0.1])
    ref = (np.zeros(3), np.zeros(3), np.zeros(3))
    kw = {"M0": np.eye(3), "h0": np.zeros(3)} if ctrl.uses_model else {}
    for k in range(1, 6):
        _, state = step(state, (k - 1) * 1e-3, q, np.zeros(3), ref, **kw)
        assert state[-1] == k
