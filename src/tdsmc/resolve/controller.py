"""The controller a run of a scenario uses: a registered name gets the robot's default gains
(:func:`tdsmc.gains.default_controller`; the paper's Table 1 on the paper's robot); a parameter
object is used as given, after its ``J_bar`` (a proposed controller's) is checked against the
TDE condition on the scenario's path (:func:`tdsmc.gains.check_j_bar`). Both are cached per
scenario: a study's thousand runs of one condition choose J_bar once."""

from __future__ import annotations

import functools

from .. import gains
from ..controllers import ControllerParams, ProposedParams, resolve

__all__ = ["controller_for"]


def controller_for(scenario, controller) -> ControllerParams:
    """The controller a run of ``scenario`` uses: a name gets the robot's default gains
    (:func:`tdsmc.gains.default_controller`; the paper's on the paper's robot); a parameter
    object is used as given, after checking a proposed controller's ``J_bar`` against the TDE
    condition on the scenario's path (:func:`tdsmc.gains.check_j_bar`)."""
    if isinstance(controller, ControllerParams):
        if isinstance(controller, ProposedParams):
            _checked_j_bar(scenario, tuple(controller.J_bar))
        return controller
    if scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints:
        return resolve(controller)
    return _default_controller_cached(scenario, controller, gains.default_controller)


@functools.lru_cache(maxsize=64)
def _checked_j_bar(scenario, J_bar):
    return gains.check_j_bar(scenario, J_bar)


@functools.lru_cache(maxsize=64)
def _default_controller_cached(scenario, name, make):
    return make(name, scenario)
