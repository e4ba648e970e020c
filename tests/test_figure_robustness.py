"""Numbers the loop and the figures can represent, and what a cold first run says (issue 19):
every torque-like field is bounded (1e308 N·m used to pass `check`, then crash the overview
figure); a short scenario draws the paper's figures without matplotlib's warnings; the first run
after an install says "compiling kernels" even when the pre-flight checks have already cached
some kernels."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from tdsmc.cli import app
from tdsmc.scenario import Scenario, ScenarioError

runner = CliRunner()
SHORT = {"time.duration_s": 0.2, "metrics.rmse_window_s": [0.0, 0.2]}


@pytest.mark.parametrize("field, value", [
    ("limits.tau_max", [1e308, 1e308, 1e308]),
    ("limits.tau_max", [1.1e9, 55.0, 30.0]),
    ("disturbance.random_std_nm", 1e308),
    ("sensors.position_noise_std_rad", 1e308),
    ("sensors.velocity_noise_std_rad_s", [1e7, 0.0, 0.0]),
])  # fmt: skip
def test_values_beyond_what_can_be_drawn_are_refused(tmp_path, field, value):
    with pytest.raises(ScenarioError) as ei:
        Scenario().with_overrides({**SHORT, field: value})
    assert any(ln.startswith(field) for ln in ei.value.problems), ei.value.problems
    p = tmp_path / "big.toml"
    p.write_text("[time]\nduration_s = 0.2\n[metrics]\nrmse_window_s = [0.0, 0.2]\n"
                 "[limits]\ntau_max = [1e308, 1e308, 1e308]\n")  # the probe
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2 and "limits.tau_max" in r.output, r.output


def test_largest_allowed_limits_run_and_draw_without_warnings(tmp_path):
    sc = Scenario().with_overrides({**SHORT, "limits.tau_max": [1e9, 1e9, 1e9],
                                    "disturbance.random_std_nm": 1e9,
                                    "divergence.max_abs_qd_rad_s": 1e300})  # fmt: skip
    p = tmp_path / "edge.toml"
    p.write_text(sc.to_toml())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = runner.invoke(app, ["simulate", "-s", str(p), "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code in (0, 1), r.output  # it may diverge; it must be written and drawn
    assert (tmp_path / "o" / "overview.png").is_file(), r.output


def test_limit_lines_off_scale_are_named_not_drawn():
    from tdsmc.report.figures import _limit_on_scale

    tau = np.array([0.0, 3.0, -4.0])
    assert _limit_on_scale(35.0, tau) and _limit_on_scale(200.0, tau)
    assert not _limit_on_scale(1e9, tau) and not _limit_on_scale(1e308, tau)
    assert not _limit_on_scale(float("inf"), tau)
    assert _limit_on_scale(35.0, np.zeros(3)) and not _limit_on_scale(1e9, np.zeros(3))


def test_empty_time_span_draws_without_a_warning():
    import matplotlib.pyplot as plt

    from tdsmc.report.paper_figures import _xlim

    fig, ax = plt.subplots()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _xlim(ax, 0.2, 0.2)
        lo, hi = ax.get_xlim()
        assert lo < 0.2 < hi
        _xlim(ax, 0.0, 0.5)
        assert ax.get_xlim() == (0.0, 0.5)
    plt.close(fig)


def test_cold_first_reproduce_says_compiling_and_draws_short_runs_quietly(tmp_path, monkeypatch):
    import tdsmc.report.progress as progress

    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "reference.kernel-1.py311.nbi").write_bytes(b"")  # what the pre-flight caches
    monkeypatch.setattr(progress, "_kernel_dir", lambda: cache)
    assert not progress.kernels_cached("closed-form")
    p = tmp_path / "short.toml"
    p.write_text(Scenario().with_overrides(SHORT).to_toml())
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # "identical low and high xlims"
        r = runner.invoke(app, ["reproduce", "-s", str(p), "--plant", "closed-form",
                                "--workers", "1", "-o", str(tmp_path / "rep")])  # fmt: skip
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("tdsmc: ")]
    assert "compiling kernels" in lines[0], lines
    assert "UserWarning" not in r.output
    assert progress.kernels_cached("closed-form")  # the next run does not say it
    assert not progress.kernels_cached("mujoco")
