"""Every verdict of the report flips when the run's numbers say it must (hand-made numbers)."""

from __future__ import annotations

import math

import pytest

from tdsmc import verdicts as V
from tdsmc.scenario import Scenario

PAPER_RMSE = {
    "ntsmc": (3.817e-5, 5.737e-5, 2.907e-4),
    "nftsmc": (3.725e-5, 5.221e-5, 2.435e-4),
    "gntsmc": (3.306e-5, 2.812e-5, 4.827e-5),
    "proposed": (3.822e-8, 1.065e-7, 9.174e-8),
}
PAPER_BOUNDS = {"MT1": 2.67, "MT2": 1.73, "MT3": 1.21, "T_s": 0.97, "T_r": 1.28, "T_c": 2.96, "T_max": 5.21}


def per(a, b, c, d):
    return {"ntsmc": a, "nftsmc": b, "gntsmc": c, "proposed": d}


def test_verdict_record_and_unknown_verdict():
    r = V.verdict("x", "T", "claim", "ev.", "agrees", "concl.")
    assert r == {
        "id": "x",
        "topic": "T",
        "claim": "claim",
        "evidence": "ev.",
        "verdict": "agrees",
        "text": "ev. concl.",
    }
    assert V.verdict("x", "T", "c", "ev.", "partly")["text"] == "ev."
    with pytest.raises(ValueError, match="maybe"):
        V.verdict("x", "T", "c", "e", "maybe")


def test_helpers():
    assert V.printed_match(2.6667, 2.67) == (True, True)
    assert V.printed_match(1.2048, 1.21) == (True, False)
    assert V.printed_match(1.19, 1.21) == (False, False)
    assert V.printed_match(1.22, 1.21) == (True, False)  # exactly one unit away still agrees
    assert V.printed_match(1.2201, 1.21) == (False, False)
    assert V.printed_match(1.2209, 1.22, digits=3) == (True, False)
    assert V.ordering_violations({"a": 3.0, "b": 2.0, "c": 1.0}, ("a", "b", "c")) == []
    assert V.ordering_violations({"a": 2.0, "b": 2.0, "c": 1.0}, ("a", "b", "c")) == [
        ("a", "b", 2.0, 2.0)
    ]
    assert V.ordering_violations({"a": math.nan, "b": 2.0}, ("a", "b"))[0][0] == "a"
    assert V.finite(1.0) and not V.finite(math.inf) and not V.finite(True) and not V.finite(None)
    assert V.fmt(math.nan) == "n/a" and V.sci(1234.5) == "1.234e+03" and V.sci(None) == "n/a"
    assert V.joints([0, 2]) == "1, 3"


# ------------------------------------------------------------------------------ scenario


def test_scenario_paper_agrees_and_our_fields_do_not_count():
    paper = Scenario().to_dict()
    assert V.scenario_verdict(V.scenario_differences(paper, paper))["verdict"] == "agrees"
    ours = Scenario().with_overrides(
        {"time.substeps": 4, "metrics.convergence_tol_rad": 1e-4, "seed": 3}
    ).to_dict()
    ours["description"] = "anything"
    assert V.scenario_differences(ours, paper) == []


def test_scenario_at_2ms_and_0p7_differs_and_says_so():
    sc = Scenario().with_overrides({"time.sample_time_s": 0.002, "uncertainty.inertia_scale": 0.7})
    diffs = V.scenario_differences(sc.to_dict(), Scenario().to_dict())
    assert [d[0] for d in diffs] == ["time.sample_time_s", "uncertainty.inertia_scale"]
    r = V.scenario_verdict(diffs)
    assert r["verdict"] == "differs"
    assert "time.sample_time_s = 0.002 (paper 0.001)" in r["text"]
    assert "uncertainty.inertia_scale = 0.7 (paper 0.85)" in r["text"]
    d = V.describe_scenario(sc)
    assert "at a 2 ms sampling time" in d and "1 ms" not in d
    assert "0.7 (inertia), 0.85 (Coriolis), 0.85 (gravity)" in d and "0.85-scaled" not in d
    d0 = V.describe_scenario(Scenario())
    assert "for 20 s at a 1 ms sampling time (2 RK4 substeps" in d0
    assert "0.85-scaled nominal model" in d0 and "±[35, 55, 30] N·m" in d0
    assert "RMSE window 2-20 s" in d0 and "6 sinusoidal disturbance terms" in d0
    terms = V.scenario_differences(
        Scenario().with_overrides({"disturbance.terms": []}).to_dict(), Scenario().to_dict()
    )
    assert "disturbance.terms = [] (paper 6 terms)" in V.scenario_verdict(terms)["text"]


def test_runs():
    assert V.runs_verdict(4, ["closed-form"], [])["verdict"] == "agrees"
    r = V.runs_verdict(4, ["closed-form"], [("mujoco", "ntsmc", "diverged at 3 s")])
    assert r["verdict"] == "differs" and "NTSMC on mujoco: diverged at 3 s" in r["text"]


# ------------------------------------------------------------------------------ bounds


def _remark1(mt3=1.2048, order_ok=True, sup_ok=True):
    bounds = {"MT1": 2.6667, "MT2": 1.7329, "MT3": mt3}
    sup = {"MT1": 2.5, "MT2": 1.6, "MT3": 1.1 if sup_ok else 1.3}
    exact = {
        "MT1": {1.0: 1.0, 10.0: 2.0},
        "MT2": {1.0: 0.8, 10.0: 1.5},
        "MT3": {1.0: 0.5, 10.0: 1.0 if order_ok else 1.7},
    }
    return V.remark1_verdict(bounds, sup, exact, PAPER_BOUNDS, (1.0, 10.0))


def test_remark1_flips():
    r = _remark1()
    assert r["verdict"] == "agrees"
    assert "MT3 1.2048 s rounds to 1.20, the paper prints 1.21" in r["text"]
    assert "as Remark 1 claims" in r["text"]
    assert _remark1(mt3=1.25)["verdict"] == "partly"
    r = _remark1(order_ok=False)
    assert r["verdict"] == "partly" and "fails for some tested y0" in r["text"]
    r = _remark1(sup_ok=False)
    assert r["verdict"] == "partly" and "BELOW" in r["text"]


def _tmax(tr=1.2813):
    sb = {"T_s": 0.9712, "T_r": tr, "T_c": 2.9621}
    sb["T_max"] = sb["T_s"] + sb["T_r"] + sb["T_c"]
    lit = {"T_r": 2.0, "T_max": 6.0}
    lam = {"J_bar_max": 0.4, "max": 0.62}
    return V.tmax_verdict(sb, lit, lam, PAPER_BOUNDS)


def test_tmax_flips():
    r = _tmax()
    assert r["verdict"] == "agrees" and "T_max = 5.215 s (paper 5.21)" in r["text"]
    assert "λ_max(J̄) = 0.4" in r["text"] and "T_max = 6.00 s" in r["text"]
    r = _tmax(tr=1.35)
    assert r["verdict"] == "differs"
    # the paper adds the rounded terms: 0.97 + 1.28 + 2.96 = 5.21 while the sum is 5.2196
    r = _tmax(tr=1.2863)
    assert r["verdict"] == "differs"  # 1.2863 rounds to 1.29
    sb = {"T_s": 0.9749, "T_r": 1.2849, "T_c": 2.9649}
    sb["T_max"] = sum(sb.values())
    r = V.tmax_verdict(sb, {"T_r": 2, "T_max": 6}, {"J_bar_max": 0.4, "max": 0.6}, PAPER_BOUNDS)
    assert r["verdict"] == "agrees" and "adds the rounded terms (5.21)" in r["text"]


# ------------------------------------------------------------------------------ convergence


def test_convergence_time_flips():
    f = V.convergence_verdict
    assert f([0.25, 0.3, 0.35], 5.21, 1e-3, "closed-form plant", 0.3)["verdict"] == "agrees"
    # boundaries: exactly +50 % of the paper's time is "near"; exactly T_max is "inside"
    assert f([0.75], 5.0, 1e-3, "p", 0.5)["verdict"] == "agrees"
    assert f([0.25], 5.0, 1e-3, "p", 0.5)["verdict"] == "agrees"
    assert f([0.7501], 5.0, 1e-3, "p", 0.5)["verdict"] == "partly"
    assert f([5.0], 5.0, 1e-3, "p", 5.0)["verdict"] == "agrees"
    r = f([1.0, 0.3, 0.3], 5.21, 1e-3, "p", 0.3)
    assert r["verdict"] == "partly" and "ambiguity 15" in r["text"]
    r = f([6.0, 0.3, 0.3], 5.21, 1e-3, "p", 0.3)
    assert r["verdict"] == "differs" and "NOT inside T_max = 5.21 s" in r["text"]
    assert f([math.nan, 0.3, 0.3], 5.21, 1e-3, "p", 0.3)["verdict"] == "differs"
    assert "below 0.001 rad from t = 0.250, n/a" in f([0.25, math.nan], 5, 1e-3, "p", 0.3)["text"]


def test_convergence_ordering_flips():
    good = per([1.0, 1.0, 1.0], [0.8, 0.8, 0.8], [0.5, 0.5, 0.5], [0.3, 0.3, 0.3])
    assert V.convergence_ordering_verdict(good)["verdict"] == "agrees"
    one = per([1.0, 1.0, 1.0], [0.8, 0.8, 0.8], [0.5, 0.5, 0.2], [0.3, 0.3, 0.3])
    r = V.convergence_ordering_verdict(one)
    assert r["verdict"] == "partly"
    assert "joint 3 (GNTSMC 0.200 vs Proposed 0.300)" in r["text"]
    tie = per([1.0, 0.8, 1.0], [0.8, 0.8, 0.8], [0.5, 0.5, 0.5], [0.3, 0.3, 0.3])
    assert V.convergence_ordering_verdict(tie)["verdict"] == "partly"
    allbad = per([0.1] * 3, [0.8] * 3, [0.5] * 3, [0.3] * 3)
    assert V.convergence_ordering_verdict(allbad)["verdict"] == "differs"


# ------------------------------------------------------------------------------ Table 2


def test_rmse_proposed_flips_and_boundaries():
    p = PAPER_RMSE["proposed"]
    assert V.rmse_proposed_verdict(list(p), p)["verdict"] == "agrees"
    assert V.rmse_proposed_verdict([3.0, 1 / 3, 1.0], [1.0, 1.0, 1.0])["verdict"] == "agrees"
    r = V.rmse_proposed_verdict([3.0001, 1.0, 1.0], [1.0, 1.0, 1.0])
    assert r["verdict"] == "partly" and "NOT within a factor 3" in r["text"]
    assert V.rmse_proposed_verdict([0.3333, 1.0, 1.0], [1.0] * 3)["verdict"] == "partly"
    assert V.rmse_proposed_verdict([10.0, 0.1, math.nan], [1.0] * 3)["verdict"] == "differs"
    assert "1.000e+01 vs 1.000e+00 rad (ratio 10" in V.rmse_proposed_verdict([10.0], [1.0])["text"]


def test_rmse_ordering_flips_and_resolution_text():
    paper = {c: list(v) for c, v in PAPER_RMSE.items()}
    assert V.rmse_ordering_verdict(paper, PAPER_RMSE)["verdict"] == "agrees"
    swapped = {c: list(v) for c, v in paper.items()}
    swapped["nftsmc"][2] = swapped["ntsmc"][2] * 1.01  # NFTSMC 1 % above NTSMC on joint 3
    r = V.rmse_ordering_verdict(swapped, PAPER_RMSE)
    assert r["verdict"] == "partly"
    assert "holds on joint(s) 1, 2 but not everywhere" in r["text"]
    assert "NFTSMC 1 % higher; paper NTSMC 19 % higher" in r["text"]
    assert "below 10%" in r["text"]
    assert "docs/substeps.md" in r["text"] and "not measured in this run" in r["text"]
    # measured resolution: 2 % change > 1 % violation -> not resolved
    r = V.rmse_ordering_verdict(swapped, PAPER_RMSE, {"ntsmc": [0.02, 0.005, 0.004]})
    assert "measured in this run" in r["text"] and "0.4-2 %" in r["text"]
    assert "not resolved" in r["text"] and "docs/substeps.md" not in r["text"]
    r = V.rmse_ordering_verdict(swapped, PAPER_RMSE, {"ntsmc": [0.001], "nftsmc": [0.002]})
    assert "the larger violations are resolved" in r["text"]
    big = {c: list(v) for c, v in paper.items()}
    big["nftsmc"][2] = big["ntsmc"][2] * 1.2
    assert "below 10%" not in V.rmse_ordering_verdict(big, PAPER_RMSE)["text"]
    allbad = {c: list(v) for c, v in paper.items()}
    allbad["proposed"] = [1.0, 1.0, 1.0]
    assert V.rmse_ordering_verdict(allbad, PAPER_RMSE)["verdict"] == "differs"


def test_rmse_gaps_flips():
    ones = per([1.0] * 3, [1.0] * 3, [1.0] * 3, [1.0] * 3)
    r = V.rmse_gaps_verdict(ones, 0.001)
    assert r["verdict"] == "agrees" and "within a factor 3" in r["text"]
    far = per([10.0, 1.0, 1.0], [1.0] * 3, [0.2, 1.0, 1.0], [1.0, 1.0, 3.5])
    r = V.rmse_gaps_verdict(far, 0.002, {"g_form": "cubic"})
    assert r["verdict"] == "partly"
    assert r["text"].startswith(
        "Largest gaps ours/paper: NTSMC joint 1: 10; GNTSMC joint 1: 0.2; Proposed joint 3: 3.5. "
    )
    assert "sampled at 2 ms" in r["text"] and "1 ms" not in r["text"]
    assert "GNTSMC is more accurate than printed (joint 1 5×)" in r["text"]
    assert "g_form=cubic" in r["text"]
    assert "Proposed is less accurate than printed (joint 3 3.5×)" in r["text"]
    assert V.rmse_gaps_verdict({"ntsmc": [math.nan]}, 0.001)["verdict"] == "not tested"
    # exactly a factor 3 either way is not a gap
    edge = per([3.0, 1 / 3, 1.0], [1.0] * 3, [1.0] * 3, [1.0] * 3)
    assert V.rmse_gaps_verdict(edge, 0.001)["verdict"] == "agrees"


# ------------------------------------------------------------------------------ Figure 10


def test_chattering_flips():
    good = per([10.0] * 3, [12.0] * 3, [1.0] * 3, [0.5] * 3)
    r = V.chattering_verdict(good, 50.0)
    assert r["verdict"] == "agrees" and "at least 10× (per joint 10-10×)" in r["text"]
    assert "0.5-0.5× GNTSMC's (smoother on every joint)" in r["text"]
    one = per([10.0, 10.0, 2.0], [12.0] * 3, [1.0] * 3, [0.5] * 3)
    r = V.chattering_verdict(one, 50.0)
    assert r["verdict"] == "partly" and "only on joint(s) 1, 2" in r["text"]
    edge = per([3.0] * 3, [3.0] * 3, [1.0] * 3, [1.0] * 3)  # exactly 3x is not "more than 3x"
    r = V.chattering_verdict(edge, 50.0)
    assert r["verdict"] == "differs" and "joint(s) none" in r["text"]
    assert "(smoother" not in r["text"]
    zero = per([3.0] * 3, [3.0] * 3, [0.0] * 3, [0.0] * 3)
    assert V.chattering_verdict(zero, 50.0)["verdict"] == "agrees"


def test_energy_flips():
    good = per([10.0] * 3, [9.0] * 3, [8.0] * 3, [7.0] * 3)
    assert V.energy_verdict(good)["verdict"] == "agrees"
    tie = per([10.0] * 3, [9.0] * 3, [7.0] * 3, [7.0] * 3)
    assert V.energy_verdict(tie)["verdict"] == "agrees"  # a tie is still the least
    one = per([10.0] * 3, [9.0] * 3, [8.0, 8.0, 6.0], [7.0] * 3)
    r = V.energy_verdict(one)
    assert r["verdict"] == "partly" and "on joint(s) 1, 2." in r["text"]
    none = per([1.0] * 3, [9.0] * 3, [8.0] * 3, [7.0] * 3)
    r = V.energy_verdict(none)
    assert r["verdict"] == "differs" and "joint(s) none" in r["text"]
    assert "NTSMC 1/1/1" in r["text"]


def test_saturation_flips():
    never = {c: [[], [], []] for c in V.ORDER}
    r = V.saturation_verdict(never, 0.001, 2.0)
    assert r["verdict"] == "not tested" and "NTSMC never" in r["text"]
    early = {c: [[(0.0, 0.099)], [], []] for c in V.ORDER}
    r = V.saturation_verdict(early, 0.001, 2.0)
    assert r["verdict"] == "agrees"
    assert "NTSMC 100/0/0 ms (last at 0.099 s)" in r["text"] and "ends by 2 s" in r["text"]
    edge = {c: [[(1.5, 2.0)], [], []] for c in V.ORDER}  # ends exactly at the window start
    assert V.saturation_verdict(edge, 0.001, 2.0)["verdict"] == "agrees"
    late = {c: [[(0.0, 0.099)], [], []] for c in V.ORDER}
    late["ntsmc"] = [[(0.0, 0.1)], [(14.0, 14.004)], []]  # the 2 ms run: again at 14 s
    late["nftsmc"] = [[(0.0, 0.1), (1.9, 2.1)], [], []]  # straddles the window start
    r = V.saturation_verdict(late, 0.002, 2.0)
    assert r["verdict"] == "differs"
    assert "NTSMC (joint(s) 2, from 14.000 s)" in r["text"]
    assert "NFTSMC (joint(s) 1, from 2.000 s)" in r["text"]  # saturated across 2 s
    assert "NTSMC 102/6/0 ms" in r["text"]  # intervals counted with the 2 ms sample


def test_gamma_flips():
    f = V.gamma_verdict
    r = f(0.0, [], [], [], math.nan, 2.0)
    assert r["verdict"] == "not tested"
    r = f(10.0, [(0.0, 0.4)], [1e-3, 2e-3, 1e-3], [1e-3] * 3, 0.02, 2.0)
    assert r["verdict"] == "agrees" and "0.02 % of its peak" in r["text"]
    assert "from 0.000 to 0.400 s" in r["text"]
    r = f(10.0, [(0.0, 0.4)], [0.5, 0.1, 0.1], [1e-3] * 3, 0.02, 2.0)
    assert r["verdict"] == "partly" and "5 % of its peak" in r["text"]
    assert f(10.0, [(0.0, 0.4)], [0.1], [1e-3], 0.02, 2.0)["verdict"] == "partly"  # exactly 1 %
    r = f(10.0, [(0.0, 0.4), (13.0, 13.1)], [1e-3], [1e-3], 0.02, 2.0)
    assert r["verdict"] == "differs" and "still active after 2 s" in r["text"]
    assert f(10.0, [(0.0, 2.0)], [1e-3], [1e-3], 0.02, 2.0)["verdict"] == "agrees"
    assert "at plot scale" not in " ".join(
        f(10.0, [(0.0, 0.4)], [x], [1e-3], 0.02, 2.0)["text"] for x in (1e-3, 0.5)
    )


def test_error_ranges_flips():
    r = V.error_ranges_verdict([5e-7] * 3, [5e-5] * 3)
    assert r["verdict"] == "agrees" and "Proposed 5.00e-07/5.00e-07/5.00e-07" in r["text"]
    r = V.error_ranges_verdict([1e-6, 5e-7, 5e-7], [5e-5] * 3)  # exactly 1e-6 is above
    assert r["verdict"] == "partly" and "Above the claimed range: Proposed joint 1." in r["text"]
    r = V.error_ranges_verdict([5e-7] * 3, [5e-5, 1e-4, 5e-5])
    assert r["verdict"] == "partly" and "GNTSMC joint 2" in r["text"]
    assert V.error_ranges_verdict([1.0] * 3, [1.0] * 3)["verdict"] == "differs"


def test_mujoco_flips():
    cf = per([4.0] * 3, [3.0] * 3, [2.0] * 3, [1.0] * 3)
    r = V.mujoco_verdict(cf, cf, 1e-9)
    assert r["verdict"] == "agrees" and "RMSE ratios 1.000-1.000" in r["text"]
    assert "the same on both plants" in r["text"]
    off = per([4.4] * 3, [3.0] * 3, [2.0] * 3, [1.0] * 3)
    r = V.mujoco_verdict(cf, off, 1e-9)
    assert r["verdict"] == "partly" and "largest deviation 10 %" in r["text"]
    near = per([4.36] * 3, [3.0] * 3, [2.0] * 3, [1.0] * 3)
    assert V.mujoco_verdict(cf, near, 1e-9)["verdict"] == "agrees"
    swap = per([4.0] * 3, [3.0] * 3, [2.0, 2.0, 3.03], [1.0] * 3)
    r = V.mujoco_verdict(cf, swap, 2e-3)
    assert r["verdict"] == "partly"
    assert "joint 3 (GNTSMC and NFTSMC swap places; they differ by 50 %" in r["text"]
    assert "max |q_cf − q_mj| = 0.002 rad" in r["text"]


def test_more_edges():
    """Boundaries and degenerate inputs a verdict must survive (each kills a mutant)."""
    # T_max: terms agree, the sum does not, and the paper's T_max is not the sum of its terms
    sb = {"T_s": 0.9712, "T_r": 1.2813, "T_c": 2.9621, "T_max": 5.3}
    paper = dict(PAPER_BOUNDS, T_max=5.3 + 0.09)
    r = V.tmax_verdict(sb, {"T_r": 2, "T_max": 6}, {"J_bar_max": 0.4, "max": 0.6}, paper)
    assert r["verdict"] == "agrees" and "adds the rounded terms" not in r["text"]
    # chattering: 4x is "far more" (criterion 3x)
    four = per([4.0] * 3, [4.0] * 3, [1.0] * 3, [1.0] * 3)
    assert V.chattering_verdict(four, 50.0)["verdict"] == "agrees"
    # RMSE ordering with a zero RMSE: no division by zero, the percentage is n/a
    z = {c: list(v) for c, v in PAPER_RMSE.items()}
    z["ntsmc"][0] = 0.0
    r = V.rmse_ordering_verdict(z, PAPER_RMSE)
    assert r["verdict"] == "partly" and "NFTSMC n/a % higher" in r["text"]
    # measured resolution exactly equal to the violation: not resolved
    sw = {c: list(v) for c, v in PAPER_RMSE.items()}
    va, vb = sw["ntsmc"][2], sw["ntsmc"][2] * 1.01
    sw["nftsmc"][2] = vb
    rel = abs((vb / va - 1) * 100) / 100
    r = V.rmse_ordering_verdict(sw, PAPER_RMSE, {"ntsmc": [rel]})
    assert "not resolved" in r["text"]
    r = V.rmse_ordering_verdict(sw, PAPER_RMSE, {"ntsmc": [rel * 0.995]})
    assert "the larger violations are resolved" in r["text"]
    r = V.rmse_ordering_verdict(sw, PAPER_RMSE, {"gntsmc": [0.5]})  # not involved: no figure
    assert "Numerical resolution" not in r["text"] and "docs/substeps.md" not in r["text"]
    # gaps: a zero ratio is not a gap (no log of 0)
    zero = per([0.0, 1.0, 1.0], [1.0] * 3, [1.0] * 3, [1.0] * 3)
    assert V.rmse_gaps_verdict(zero, 0.001)["verdict"] == "agrees"
    # saturation: no controller at all
    r = V.saturation_verdict({}, 0.001, 2.0)
    assert r["verdict"] == "not tested" and "joints 1-0" in r["text"]
    # gamma: active intervals but a zero peak is not a test of the claim
    assert V.gamma_verdict(0.0, [(0.0, 0.1)], [0.0], [0.0], 0.0, 2.0)["verdict"] == "not tested"
    assert V.gamma_verdict(math.nan, [(0.0, 0.1)], [0.0], [0.0], 0.0, 2.0)["verdict"] == "not tested"
    # MuJoCo: a zero closed-form RMSE is skipped; a swap with small deviations is still partly
    cf = per([4.0, 0.0, 4.0], [3.0] * 3, [2.0, 2.0, 2.9], [1.0] * 3)
    mj = per([4.0, 0.0, 4.0], [3.0] * 3, [2.0, 2.0, 3.05], [1.0] * 3)
    r = V.mujoco_verdict(cf, mj, 1e-9)
    assert r["verdict"] == "partly" and "largest deviation 5.2 %" in r["text"]
    assert "joint 3 (GNTSMC and NFTSMC swap places; they differ by 3.4 %" in r["text"]


def test_remark1_and_scenario_edges():
    r = _remark1()
    assert "MT1 2.6667 s rounds to" not in r["text"]  # exact roundings are not listed as off
    assert "rounds to" not in _remark1(mt3=1.25)["text"]  # nor bounds that do not agree
    # a bound equal to the supremum still holds
    bounds = {"MT1": 2.6667, "MT2": 1.7329, "MT3": 1.2048}
    sup = dict(bounds)
    exact = {"MT1": {1.0: 1.0}, "MT2": {1.0: 0.8}, "MT3": {1.0: 0.5}}
    assert V.remark1_verdict(bounds, sup, exact, PAPER_BOUNDS, (1.0,))["verdict"] == "agrees"
    # equal settling times break the strict ordering MT3 < MT2 < MT1
    for tie in ({"MT1": {1.0: 1.0}, "MT2": {1.0: 1.0}, "MT3": {1.0: 0.5}},
                {"MT1": {1.0: 1.0}, "MT2": {1.0: 0.5}, "MT3": {1.0: 0.5}}):  # fmt: skip
        assert V.remark1_verdict(bounds, sup, tie, PAPER_BOUNDS, (1.0,))["verdict"] == "partly"
    one = Scenario().with_overrides(
        {"disturbance.terms": [{"joint": 0, "amplitude": 1.0, "omega_rad_s": 1.0, "phase_rad": 0.0}]}
    )
    r = V.scenario_verdict(V.scenario_differences(one.to_dict(), Scenario().to_dict()))
    assert "disturbance.terms = 1 terms (paper 6 terms)" in r["text"]


def test_mismatched_lengths_raise():
    with pytest.raises(ValueError):
        V.rmse_proposed_verdict([1.0, 1.0], [1.0, 1.0, 1.0])


def test_gap_reasons_belong_to_their_controller_and_ratio_arithmetic():
    far = per([10.0, 1.0, 1.0], [1.0] * 3, [1.0] * 3, [1.0, 1.0, 3.5])
    r = V.rmse_gaps_verdict(far, 0.001)
    assert "NTSMC is less accurate than printed (joint 1 10×). Their steady-state error" in r["text"]
    assert "Proposed is less accurate than printed (joint 3 3.5×). Its accuracy rests" in r["text"]
    ch = per([10.0] * 3, [12.0] * 3, [2.0] * 3, [0.5] * 3)
    r = V.chattering_verdict(ch, 50.0)
    assert "at least 5× (per joint 5-5×)" in r["text"]
    assert "chattering is 0.25-0.25× GNTSMC's" in r["text"]
    late = {c: [[], [], []] for c in V.ORDER}
    late["ntsmc"] = [[(1.5, 2.0), (14.0, 14.004)], [], []]
    r = V.saturation_verdict(late, 0.001, 2.0)
    assert "NTSMC (joint(s) 1, from 14.000 s)" in r["text"]
    r = V.gamma_verdict(0.5, [(0.0, 0.4)], [1e-5], [1e-5], 1e-4, 2.0)
    assert r["verdict"] == "agrees"


def test_error_range_digits_and_small_rmse_on_mujoco():
    r = V.error_ranges_verdict([5e-7] * 3, [5e-5] * 3)
    assert "GNTSMC 5.00e-05/5.00e-05/5.00e-05 rad" in r["text"]
    cf = per([4.0] * 3, [3.0] * 3, [2.0] * 3, [0.5] * 3)
    mj = per([4.0] * 3, [3.0] * 3, [2.0] * 3, [0.6] * 3)
    r = V.mujoco_verdict(cf, mj, 1e-9)
    assert r["verdict"] == "partly" and "largest deviation 20 %" in r["text"]


def test_mujoco_swaps_with_small_and_zero_rmse():
    cf = per([0.4] * 3, [0.3] * 3, [0.2, 0.2, 0.29], [0.1] * 3)
    mj = per([0.4] * 3, [0.3] * 3, [0.2, 0.2, 0.305], [0.1] * 3)
    r = V.mujoco_verdict(cf, mj, 1e-9)
    assert "joint 3 (GNTSMC and NFTSMC swap places; they differ by 3.4 %" in r["text"]
    cf = per([0.4] * 3, [0.3] * 3, [0.2, 0.2, 0.0], [0.1] * 3)  # a zero RMSE on joint 3
    mj = per([0.4] * 3, [0.3] * 3, [0.2, 0.2, 0.2], [0.1] * 3)
    r = V.mujoco_verdict(cf, mj, 1e-9)
    assert "joint 3 (GNTSMC and Proposed swap places; they differ by 1e+02 %" in r["text"]
