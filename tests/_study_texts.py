"""Study texts and folder snapshots shared by tests/test_pinned_studies.py and
tests/test_pinned_study_store.py."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from tdsmc.studies import StudyError, parse_study

TINY = """\
[study]
controllers = {controllers}
samples = {samples}
seed = {seed}

[overrides]
"time.duration_s" = 0.2
"metrics.rmse_window_s" = [0.0, 0.2]
"time.substeps" = 2
{extra}"""

FACTORS4 = """
[[factor]]
path = "disturbance.terms.0.amplitude"
distribution = "loguniform"
low = 0.1
high = 5.0

[[factor]]
path = "uncertainty.inertia_scale"
distribution = "uniform"
low = 0.7
high = 1.0

[[factor]]
path = "uncertainty.gravity_scale"
distribution = "normal"
mean = 1.0
std = 0.05

[[factor]]
path = "uncertainty.coriolis_scale"
distribution = "choice"
values = [0.8, 0.9, 1.0]
"""


def tiny(samples=2, seed=1, extra="", controllers=("proposed", "ntsmc")) -> str:
    return TINY.format(samples=samples, seed=seed, extra=extra,
                       controllers="[" + ", ".join(f'"{c}"' for c in controllers) + "]")  # fmt: skip


def factor(path, **kw) -> str:
    lines = [f'\n[[factor]]\npath = "{path}"']
    for k, v in kw.items():
        lines.append(f"{k} = " + (f'"{v}"' if isinstance(v, str) else repr(v)))
    return "\n".join(lines) + "\n"


#: a factor every condition of which fails the pre-flight (the sample time does not divide 0.2 s)
BAD_DT = factor("time.sample_time_s", distribution="uniform", low=5e-4, high=1e-3)


def problems_of(text: str) -> list[str]:
    with pytest.raises(StudyError) as ei:
        parse_study(text)
    return ei.value.problems


def tree(d: Path) -> dict[str, str]:
    """Every path under ``d`` with its content's hash ('dir' for folders)."""
    out = {}
    for root, dirs, files in os.walk(d):
        for x in dirs:
            out[os.path.relpath(os.path.join(root, x), d)] = "dir"
        for x in files:
            p = os.path.join(root, x)
            out[os.path.relpath(p, d)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return out
