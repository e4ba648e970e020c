"""The simulator: the compiled closed loop (:mod:`~tdsmc.sim.loop`), its inputs
(:mod:`~tdsmc.sim.inputs`), the MuJoCo plants (:mod:`~tdsmc.sim.mujoco`) and running
(:mod:`~tdsmc.sim.run`: :func:`run` a resolved problem, :func:`simulate`, :func:`simulate_many`).

Nothing here checks a scenario or reads a file: :func:`simulate` and :func:`simulate_many`
resolve first (:func:`tdsmc.resolve.resolve`, every problem at once), then run what resolve
built. docs/architecture.md draws the path; docs/performance.md explains the loop.
"""

from ..resolve import PLANTS, controller_for
from .inputs import (
    LoopInputs,
    _cached_disturbance_table,
    _run_closed_form,
    prepare,
    stage_disturbances,
)
from .loop import (
    _LOOPS,
    ROBOT_KINDS,
    STATUS,
    _closed_loop,
    _closed_loop_sensed,
    closed_loop,
    closed_loop_sensed,
    control_sample,
    control_sample_into_for,
    nominal_model,
    nominal_model_tree,
)
from .mujoco import mujoco_robot_model
from .run import _job_args, default_workers, run, simulate, simulate_many

__all__ = [
    "PLANTS",
    "ROBOT_KINDS",
    "STATUS",
    "LoopInputs",
    "closed_loop",
    "closed_loop_sensed",
    "control_sample",
    "control_sample_into_for",
    "controller_for",
    "default_workers",
    "mujoco_robot_model",
    "nominal_model",
    "nominal_model_tree",
    "prepare",
    "run",
    "simulate",
    "simulate_many",
    "stage_disturbances",
    "_LOOPS",
    "_cached_disturbance_table",
    "_closed_loop",
    "_closed_loop_sensed",
    "_job_args",
    "_run_closed_form",
]
