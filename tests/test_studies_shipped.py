"""The shipped studies of studies/ parse and plan (every condition pre-flighted), at sizes
that suit a 2-core machine."""

from __future__ import annotations

from pathlib import Path

from tdsmc.studies import load_study, make_plan

STUDIES = Path(__file__).resolve().parent.parent / "studies"
PAPER = ["proposed", "ntsmc", "nftsmc", "gntsmc"]


def test_sampling_study():
    study = load_study(STUDIES / "sampling.toml")
    plan = make_plan(study)
    assert study.controllers == PAPER and len(plan.runs) == 300
    ks = {c.values["time.sample_time_s"] for c in plan.conditions}
    assert min(ks) == 0.0005 and max(ks) == 0.01 and len(ks) == 6  # every value is met
    assert study.base.time.substeps == 10


def test_model_error_study():
    study = load_study(STUDIES / "model_error.toml")
    plan = make_plan(study)
    assert study.controllers == PAPER and len(plan.runs) == 400
    assert study.factor_paths == ["uncertainty.payload_kg", "uncertainty.link_mass_scale"]
    assert study.base.robot.model == "fara_at2"


def test_sensors_study():
    study = load_study(STUDIES / "sensors.toml")
    plan = make_plan(study)
    assert study.controllers == PAPER and len(plan.runs) == 7 * 3 * 2 * 4
    counts = {c.values["sensors.encoder_counts_per_rev"] for c in plan.conditions}
    assert counts == {2**k for k in range(12, 25, 2)}
    grid = {(c.values["sensors.encoder_counts_per_rev"], c.values["sensors.delay_samples"],
             c.values["sensors.position_noise_std_rad"]) for c in plan.conditions}  # fmt: skip
    assert len(grid) == 42  # a full grid: each factor read with the others fixed
    assert study.base.sensors.velocity_source == "finite_difference"
