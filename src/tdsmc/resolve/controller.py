"""The controller a run of a scenario uses: a registered name gets the robot's default gains
(:func:`tdsmc.gains.default_controller`; the paper's Table 1 on the paper's robot); a parameter
object is used as given, after its ``J_bar`` (a proposed controller's) is checked against the
TDE condition on the scenario's path (:func:`tdsmc.gains.check_j_bar`). An adaptive law's box
``J_min <= J_bar <= J_max`` (:mod:`tdsmc.controllers.adaptive`) left to the robot is computed
here from the robot's mass matrix along the path (:func:`tdsmc.gains.adaptive_bounds`), and
every box is checked on the true plant. All are cached per scenario: a study's thousand runs
of one condition choose J_bar once."""

from __future__ import annotations

import contextlib
import functools

import numpy as np

from .. import gains
from ..controllers import (
    AdaptiveScheduledParams,
    ControllerError,
    ControllerParams,
    ExtendedParams,
    PPCParams,
    ProposedParams,
    ScheduledTDEParams,
    resolve,
)

__all__ = ["controller_for"]


def controller_for(scenario, controller) -> ControllerParams:
    """The controller a run of ``scenario`` uses: a name gets the robot's default gains
    (:func:`tdsmc.gains.default_controller`; the paper's on the paper's robot); a parameter
    object is used as given, after checking a proposed controller's ``J_bar`` against the TDE
    condition on the scenario's path (:func:`tdsmc.gains.check_j_bar`). An adaptive law's
    ``J_min`` / ``J_max`` left as None are filled in (:func:`adaptive_box`)."""
    if isinstance(controller, ControllerParams):
        ctrl = controller
        _per_joint_lengths(scenario, ctrl)
        if isinstance(ctrl, ProposedParams):
            with _named(ctrl, "ProposedParams.J_bar"):
                _checked_j_bar(scenario, tuple(ctrl.J_bar))
    elif scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints:  # equivalent: the scenario refuses a locked FARA AT2, and default_controller gives it the paper's gains  # pragma: no mutate
        ctrl = resolve(controller)
    else:
        ctrl = _default_controller_cached(scenario, controller, gains.default_controller)
    if isinstance(ctrl, ExtendedParams):
        ctrl = adaptive_box(scenario, ctrl)
    if isinstance(ctrl, PPCParams):
        _check_funnel(scenario, ctrl)
    if isinstance(ctrl, ScheduledTDEParams):
        with _named(ctrl, "ScheduledTDEParams.beta"):
            _checked_scheduled(scenario, float(ctrl.beta))
    if isinstance(ctrl, AdaptiveScheduledParams):
        ctrl = scheduled_interval(scenario, ctrl)
    return ctrl


def _per_joint_lengths(scenario, ctrl) -> None:
    """Every per-joint setting given as a list has one value per joint of the scenario's robot;
    all that do not are named at once (each check further on would stop at the first)."""
    n = scenario.n_dof
    cls = type(ctrl).__name__
    bad = []
    for field in type(ctrl).model_fields:
        v = getattr(ctrl, field)
        if isinstance(v, tuple) and len(v) != n:
            if field == "J_bar":  # the TDE gain: one per joint, never broadcast
                bad.append(f"{cls}.J_bar: got {len(v)} entries; expected n_dof = {n}")
            else:
                bad.append(f"{cls}.{field}: got {len(v)} values; expected 1 or n_dof = {n}")
    if bad:
        raise ControllerError("\n".join(bad))


@contextlib.contextmanager
def _named(ctrl, name: str):
    """A check shared by a family of laws (cached per value, it names the base class) names
    the class the user gave: ``ProposedParams.J_bar`` -> ``AdaptiveTDEParams.J_bar``."""
    try:
        yield
    except ControllerError as exc:
        own = f"{type(ctrl).__name__}.{name.split('.', 1)[1]}"
        raise ControllerError(str(exc).replace(name, own)) from None


def scheduled_interval(scenario, ctrl: AdaptiveScheduledParams) -> AdaptiveScheduledParams:
    """``ctrl`` with its interval: ``beta_max`` left as None from
    :func:`tdsmc.gains.scheduled_bounds` on the robot as described along the scenario's path
    (what the controller knows), then both ends checked on the true plant
    (:func:`tdsmc.gains.check_scheduled`; the condition is convex in beta, so every point of
    the interval meets it), else :class:`~tdsmc.controllers.ControllerError` naming the
    field."""
    if ctrl.beta_max is None:
        beta, ratio = float(ctrl.beta), float(ctrl.beta_max_ratio)
        top = _scheduled_bounds_cached(scenario, 1e-12, ratio)  # the robot's top, beta aside
        if top <= beta and ctrl.beta_rate > 0.0:  # no room above beta: it could never adapt
            raise ControllerError(
                f"AdaptiveScheduledParams.beta_max: got none from the robot above beta = {beta:g} "
                f"(beta_max M0 <= M along the path needs beta_max <= {top:g} with ratio "
                f"{ratio:g}; the nominal model is uncertainty.inertia_scale = "
                f"{float(scenario.uncertainty.inertia_scale):g} times the robot as described), so "
                f"beta_hat could not adapt; expected beta <= {top:g}, beta_max given (>= beta), "
                "or beta_rate = 0"
            )
        hi = _scheduled_bounds_cached(scenario, beta, ratio)
        ctrl = type(ctrl)(**{**ctrl.model_dump(), "beta_max": hi})
    lo, hi = ctrl.bounds()
    for field, b in (("beta_min", lo), ("beta_max", hi)):
        try:
            _checked_scheduled(scenario, b)
        except ControllerError as exc:
            raise ControllerError(
                str(exc).replace("ScheduledTDEParams.beta",
                                 f"AdaptiveScheduledParams.{field} (the adaptive beta's interval)")
            ) from None  # fmt: skip
    return ctrl


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _scheduled_bounds_cached(scenario, beta, ratio):
    _, Ms = gains.mass_along_reference(scenario, true_plant=False)  # equivalent (True): M0 = s_M M for whichever M, so the top is ratio / s_M either way  # pragma: no mutate
    s_m = float(scenario.uncertainty.inertia_scale)  # the nominal model the loop hands the law
    return gains.scheduled_bounds(Ms, s_m * Ms, beta, ratio)[0]


def _check_funnel(scenario, ctrl: PPCParams) -> None:
    """The initial error ``e(0) = initial.q_offset_rad`` must lie inside the funnel:
    ``|e_i(0)| < rho0_i`` (the transformation is undefined outside it)."""
    n = scenario.n_dof
    e0 = np.abs(np.asarray(scenario.initial.q_offset_rad, dtype=np.float64))
    rho0 = ctrl.vec("rho0", n)
    problems = []
    bad = [i for i in range(n) if not e0[i] < rho0[i]]
    if bad:
        shown = ", ".join(f"rho0[{i}] = {rho0[i]:g} <= |e_{i}(0)| = {e0[i]:g}" for i in bad)
        problems.append(f"PPCParams.rho0: got {shown}; expected the initial error "
                        "(initial.q_offset_rad) strictly inside the funnel, |e_i(0)| < rho0_i")  # fmt: skip
    # a funnel that shrinks by e or more within one sample cannot be followed by a law that
    # acts once a sample (and its rho'' = l^2 (rho0 - rho_inf) e^(-l t) overflows first)
    lam, K = ctrl.vec("l", n), float(scenario.time.sample_time_s)
    fast = [i for i in range(n) if not lam[i] * K < 1.0]
    if fast:
        shown = ", ".join(f"l[{i}] = {lam[i]:g}" for i in fast)
        problems.append(f"PPCParams.l: got {shown}; expected l < 1 / time.sample_time_s = "
                        f"{1.0 / K:g} 1/s (the funnel's time constant longer than one sample)")  # fmt: skip
    if problems:
        raise ControllerError("\n".join(problems))


def adaptive_box(scenario, ctrl: ExtendedParams) -> ExtendedParams:
    """``ctrl`` with its box: ``J_min`` / ``J_max`` left as None from
    :func:`tdsmc.gains.adaptive_bounds` on the robot as described along the scenario's path
    (the controller knows no more), then the whole box checked on the true plant: every
    ``J`` in it must meet ``||I - M(q)^-1 J|| < 1`` on the whole reference, else
    :class:`~tdsmc.controllers.ControllerError` naming the field."""
    J_min, J_max = ctrl.J_min, ctrl.J_max
    if J_min is None or J_max is None:  # equivalent: with both given the branch changes nothing (J_min <= J_bar is validated)  # pragma: no mutate
        lo, hi = _bounds_cached(scenario, tuple(ctrl.J_bar), ctrl.j_min_ratio, ctrl.j_max_ratio)
        J_min = lo if J_min is None else J_min
        J_max = hi if J_max is None else J_max
        # (strict or not: J_min has one entry per J_bar entry, validated or from the robot)
        J_min = tuple(min(a, b) for a, b in zip(J_min, ctrl.J_bar, strict=True))  # pragma: no mutate
        ctrl = ctrl.model_copy(update={"J_min": J_min, "J_max": J_max})
        ctrl = type(ctrl)(**ctrl.model_dump())  # validated again (J_min <= J_bar <= J_max)
    _checked_box(scenario, tuple(ctrl.J_min), tuple(ctrl.J_max))
    return ctrl


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _bounds_cached(scenario, J_bar, j_min_ratio, j_max_ratio):
    _, Ms = gains.mass_along_reference(scenario, true_plant=False)
    n = Ms.shape[-1]  # equivalent: Ms is (samples, n, n), shape[1] = shape[-2] = n  # pragma: no mutate
    if n != len(J_bar):
        raise ControllerError(
            f"ProposedParams.J_bar: got {len(J_bar)} entries; expected n_dof = {n}"
        )
    J_min, J_max, _ = gains.adaptive_bounds(Ms, J_bar, j_min_ratio, j_max_ratio)
    return J_min, J_max


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _checked_box(scenario, J_min, J_max):
    for field, J in (("J_min", J_min), ("J_max", J_max)):
        try:
            gains.check_j_bar(scenario, J)
        except ControllerError as exc:
            raise ControllerError(
                str(exc).replace("ProposedParams.J_bar", f"{field} (the adaptive J_bar's box)")
            ) from None


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _checked_j_bar(scenario, J_bar):
    return gains.check_j_bar(scenario, J_bar)


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _checked_scheduled(scenario, beta):
    return gains.check_scheduled(scenario, beta)


@functools.lru_cache(maxsize=64)  # equivalent: a cache size  # pragma: no mutate
def _default_controller_cached(scenario, name, make):
    return make(name, scenario)
