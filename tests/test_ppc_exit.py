"""ppc when the error leaves its funnel: the condition that went non-finite before the funnel's
transformation kept the error's scale (the Panda, heavier links, a payload, sensors on, the
first default funnel rho_inf = 2e-3) now completes with a finite torque, the exit reported;
with the default funnel it stays inside."""

from __future__ import annotations

import numpy as np

import tdsmc
from tdsmc.gains import default_controller


def _panda():
    return tdsmc.Scenario.for_robot("panda").with_overrides({
        "metrics.rmse_window_s": [2.0, 20.0],
        "uncertainty.payload_kg": 1.0, "uncertainty.link_mass_scale": 1.1,
        "sensors.encoder_counts_per_rev": 1 << 20, "sensors.position_noise_std_rad": 1e-6,
        "sensors.velocity_source": "finite_difference",
    })  # fmt: skip


def test_leaving_the_funnel_is_reported_and_finite():
    sc = _panda()
    tight = default_controller("ppc", sc).model_copy(update={"rho_inf": 0.002})
    r = tdsmc.simulate(sc, tight)
    assert r.status == "ok"
    assert np.isfinite(r.tau_cmd).all()
    m = r.metrics()
    assert m["funnel_left"] is True
    t_exit = min(v for v in m["funnel_exit_time_s"] if v is not None)
    assert 1.5 < t_exit < 3.0  # (the first default funnel is left on the wrist at 2.06 s)
    assert np.abs(r.q - r.q_ref)[2000:].max() < 0.1  # handed to the proposed law: still tracking


def test_default_funnel_kept():
    r = tdsmc.simulate(_panda(), "ppc")
    assert r.status == "ok" and r.metrics()["funnel_left"] is False
