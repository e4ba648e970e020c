"""Validated description of one simulation experiment (the paper's section 4 by default).

A :class:`Scenario` is an immutable pydantic model whose defaults *are* the paper's scenario
(``Scenario() == load_scenario("paper")``): the FARA AT2 of ``docs/model.md`` tracking
the Cartesian path of section 4 for 20 s at a 1 ms sampling time, with the paper's friction,
disturbance, 15 % nominal-model error for the model-based baselines and torque limits.

Scenarios are written as TOML (one table per section; see ``scenarios/paper.toml``, which spells
out every field with its source). Every field is checked when a scenario is built:

* unknown keys are rejected (the message lists the allowed ones);
* types are strict: a string or a boolean is never taken for a number, a float never for an
  integer; an integer is accepted where a float goes;
* every float must be finite (no ``nan``/``inf``) and lie in its documented range;
* cross-field rules: joint vectors have one entry per joint of the robot, the RMSE window lies
  inside the run, the sample time divides the duration, disturbance joints exist, the
  chattering cutoff is below the Nyquist frequency.

Every problem found is reported at once in a :class:`ScenarioError` (a ``ValueError``), one line
per problem, as ``<dotted.path>: got <value>; expected <what>``, prefixed by the file name when
the scenario was loaded from a file. What needs more than the fields and the robot's description
(the reference path, the initial state, the memory of a run, the controller and the plant) is
checked by :func:`tdsmc.resolve.resolve` / :func:`tdsmc.preflight` (``tdsmc check``).

The package, one job a module (docs/architecture.md): :mod:`~tdsmc.scenario.errors` (the
rendering of validation errors), :mod:`~tdsmc.scenario.fields` (limits, field types, the model
base), :mod:`~tdsmc.scenario.sections`, :mod:`~tdsmc.scenario.schema` (:class:`Scenario`),
:mod:`~tdsmc.scenario.cross` (the cross-field rules, on valid and on raw data), :mod:`~tdsmc.scenario.robot` (the robot's defaults), :mod:`~tdsmc.scenario.toml`
and :mod:`~tdsmc.scenario.files` (TOML text and files).

Conventions: SI units, angles in radians, time in seconds; joint indices are 0-based; the
torque limits are symmetric, ``tau_min = -tau_max`` (section 4: ``tau_min = [-35, -55, -30]``,
``tau_max = [35, 55, 30]`` N·m). The plant is eq. (25) with friction and disturbance,
``M qdd + C qd + G + tau_F = tau - tau_d`` (see :mod:`tdsmc.plant`).
"""

from .errors import ScenarioError, _did_you_mean, _Expect, _show  # noqa: F401  (the helpers of every error message)
from .fields import (
    DEFAULT_SUBSTEPS,
    MAX_FILE_BYTES,
    MAX_NESTING,
    MAX_RUN_BYTES,
    MAX_SAMPLES,
    PER_JOINT_FIELDS,
    ROBOT_N_DOF,
    SUBSTEPS_RANGE,
)
from .files import available_scenarios, load_scenario, scenario_dir
from .robot import load_robot_cached
from .schema import Scenario, describe_changes
from .sections import (
    ActuatorSection,
    DisturbanceSection,
    DisturbanceTerm,
    DivergenceSection,
    FrictionSection,
    InitialSection,
    JointReferenceSection,
    LimitsSection,
    MetricsSection,
    ReferenceSection,
    RobotSection,
    SensorsSection,
    TimeSection,
    UncertaintySection,
)

__all__ = [
    "DEFAULT_SUBSTEPS",
    "MAX_FILE_BYTES",
    "MAX_NESTING",
    "MAX_RUN_BYTES",
    "MAX_SAMPLES",
    "PER_JOINT_FIELDS",
    "ROBOT_N_DOF",
    "SUBSTEPS_RANGE",
    "ActuatorSection",
    "DisturbanceSection",
    "DisturbanceTerm",
    "DivergenceSection",
    "FrictionSection",
    "InitialSection",
    "JointReferenceSection",
    "LimitsSection",
    "MetricsSection",
    "ReferenceSection",
    "RobotSection",
    "Scenario",
    "ScenarioError",
    "SensorsSection",
    "TimeSection",
    "UncertaintySection",
    "available_scenarios",
    "describe_changes",
    "load_robot_cached",
    "load_scenario",
    "scenario_dir",
]
