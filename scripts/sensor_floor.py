"""The accuracy floor of the proposed controller under encoder quantisation (docs/sensors.md).

    python scripts/sensor_floor.py

Runs the paper's scenario (closed-form plant, proposed controller, the paper's gains) with an
ideal sensor and with 2^12, 2^16, 2^20, 2^24 counts/rev encoders and finite-difference velocity,
and prints the markdown table of docs/sensors.md: RMSE per joint over the paper's window and
the share of samples in saturation.
"""

from __future__ import annotations

from tdsmc import Scenario, simulate


def _fmt(xs, pct=False):
    if pct:
        return ", ".join(f"{100 * x:.2g} %" if x < 0.99 else f"{100 * x:.3g} %" for x in xs)
    return ", ".join(f"{x:.2g}" if x >= 0.01 else f"{x:.1e}" for x in xs)


def main() -> None:
    print("| encoder counts/rev | velocity | RMSE joints 1, 2, 3 (rad) | time in saturation |")
    print("|---|---|---|---|")
    rows = [("ideal", "exact", Scenario())]
    for bits in (12, 16, 20, 24):
        sc = Scenario().with_overrides(sensors__encoder_counts_per_rev=2**bits,
                                       sensors__velocity_source="finite_difference")  # fmt: skip
        rows.append((f"2^{bits}", "finite difference", sc))
    for name, vel, sc in rows:
        r = simulate(sc, "proposed")
        m = r.metrics()
        print(f"| {name} | {vel} | {_fmt(m['rmse'])} | {_fmt(m['saturation_share'], True)} |")


if __name__ == "__main__":
    main()
