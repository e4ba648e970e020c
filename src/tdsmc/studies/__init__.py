"""Studies: many runs of one base scenario over sampled conditions, stored crash-safely.

* :mod:`.spec`: the study file (TOML) and its validation;
* :mod:`.plan`: conditions, seeds and run ids (deterministic, paired across controllers);
* :mod:`.store`: the SQLite results store, ``DIR/study.db``;
* :mod:`.runner`: local (threads) and Dask execution, resuming what is missing.

See docs/studies.md.
"""

from .plan import Plan, PlannedRun, make_plan, run_id
from .runner import StudySummary, run_one, run_study
from .spec import Study, StudyError, load_study, parse_study
from .store import Store, metric_columns

__all__ = [
    "Plan",
    "PlannedRun",
    "Store",
    "Study",
    "StudyError",
    "StudySummary",
    "load_study",
    "make_plan",
    "metric_columns",
    "parse_study",
    "run_id",
    "run_one",
    "run_study",
]
