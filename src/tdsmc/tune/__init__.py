"""Tuning a controller's gains with Optuna (``tdsmc tune``) and the fair equal-budget comparison.

What is tuned: the controller's declared search space (:mod:`tdsmc.controllers.search`; every
point meets the paper's conditions). The proposed law's ``J_bar`` is not tuned: it is the one
:func:`tdsmc.sim.controller_for` gives (Table 1 on the paper's robot, :mod:`tdsmc.gains`
elsewhere). On a robot other than the paper's, torque-unit gains are the space's values scaled
per joint by :func:`tdsmc.gains.gain_scale`, as the robot's default gains are.

The objective (docs/tuning.md), over a fixed list of conditions ``c = 1..C`` (scenarios)::

    J = (1/C) sum_c [ RMSE_c + w_u U_c + w_x X_c ]
    RMSE_c = mean_i RMSE_i                         (rad; the scenario's RMSE window)
    U_c    = mean_i RMS(tau_applied_i) / tau_max_i (control effort, over the same window)
    X_c    = mean_i chattering_i / tau_max_i       (RMS of tau_applied above the cutoff, 50 Hz)

with ``w_u = 1e-6 rad`` and ``w_x = 1e-5 rad`` by default (:class:`Objective`). A trial in which
any condition's run does not complete (status other than ``ok``) is a FAILED trial, not a
large number. Each trial's conditions run together through :func:`tdsmc.simulate_many` (all
cores); trials run one after another.

Storage and resumption: ``DIR/optuna.db`` (SQLite, ``load_if_exists``). Trial ``k`` (``k`` =
0, 1, ... counts the trials of the budget) is sampled by a fresh ``TPESampler`` seeded from
``(seed, k)``, and TPE reads only the completed trials, so the k-th trial's parameters depend
only on the seed and the trials before it. A tuning killed at any moment loses at most the trial
in flight (left ``RUNNING`` in the store): the rerun marks it FAILED (``interrupted``, not part
of the budget), samples its index again, and ends with exactly ``trials`` finished trials of
the budget, the same trials and the same best as an uninterrupted run.

The package: :mod:`~tdsmc.tune.objective` (the objective, the conditions, the parameters of a
point, the ``[tune]`` table), :mod:`~tdsmc.tune.runner` (one tuning, resumable) and :mod:`~tdsmc.tune.command` (the
command and the fair comparison).
"""

from .command import (  # noqa: F401  (the package face; private names for the tests)
    _cpu_model,
    _resolve_source,
    compare,
    fair_comparison,
    plan,
    tune,
)
from .objective import (  # noqa: F401  (the package face; private names for the tests)
    _TUNE_FLOATS,
    _TUNE_INTS,
    DB_NAME,
    DEFAULT_CHATTERING_WEIGHT_RAD,
    DEFAULT_EFFORT_WEIGHT_RAD,
    FORMULA,
    N_STARTUP_TRIALS,
    STUDY_NAME,
    TUNE_FILES,
    Objective,
    TuneCondition,
    TuneError,
    TuneSection,
    _is_paper_robot,
    _with_seed,
    default_conditions,
    evaluate,
    params_builder,
    study_conditions,
    torque_scale,
    tunable_controllers,
    tune_section,
)
from .runner import (  # noqa: F401  (the package face; private names for the tests)
    TuneJob,
    TuneSummary,
    _best,
    _budget,
    _command_line,
    _distributions,
    _finish,
    _foreign,
    _open_study,
    _optuna,
    _outcome,
    _progress,
    _remove_tuning,
    _source_text,
    _trial_seed,
    _trials_csv,
    _write_json,
    make_job,
    run_job,
    tune_dir_problems,
)

__all__ = [
    "DEFAULT_CHATTERING_WEIGHT_RAD",
    "DEFAULT_EFFORT_WEIGHT_RAD",
    "Objective",
    "TuneCondition",
    "TuneError",
    "TuneSummary",
    "default_conditions",
    "evaluate",
    "fair_comparison",
    "params_builder",
    "tunable_controllers",
    "tune",
]
