"""The sections of a scenario (``[time]``, ``[robot]``, ``[reference]``, ...): frozen, strict
models whose defaults are the paper's section 4 (:mod:`tdsmc.section4`), each checking what it
can check on its own."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, model_validator

from .. import section4 as s4
from .errors import _Expect, _Problems
from .fields import (
    DEFAULT_SUBSTEPS,
    MAX_SAMPLES,
    SUBSTEPS_RANGE,
    Finite,
    NonNeg,
    Pos,
    _as_tuple,
    _int,
    _Model,
    _num,
    _one_or_per_joint,
    _vec,
)


class TimeSection(_Model):
    """``[time]``: run length, sampling time (section 4: 1 ms) and plant RK4 substeps."""

    duration_s: Pos = s4.DURATION_S
    sample_time_s: Pos = s4.SAMPLE_TIME_S
    substeps: _int(ge=SUBSTEPS_RANGE[0], le=SUBSTEPS_RANGE[1]) = DEFAULT_SUBSTEPS

    @model_validator(mode="after")
    def _check(self) -> TimeSection:
        expected = sample_time_problem(self.duration_s, self.sample_time_s)
        if expected:
            raise _Problems([(("sample_time_s",), self.sample_time_s, expected)])
        return self


# The rules between fields of one section, shared by the section's own validator and the
# scenario's cross-field pass (tdsmc.scenario.cross._cross_problems), which also applies them
# when another field of the section is invalid (pydantic then skips the section's validator):
# each returns what was expected, or None.


def sample_time_problem(duration_s: float, sample_time_s: float) -> str | None:
    """``time.sample_time_s <= time.duration_s``."""
    if sample_time_s > duration_s:
        return f"a number <= time.duration_s ({duration_s!r})"
    return None


def rmse_window_problem(window) -> str | None:
    """``metrics.rmse_window_s = [start, end]`` with ``start < end``."""
    if not window[0] < window[1]:
        return "[start, end] with 0 <= start < end"
    return None


def payload_time_problem(payload_kg: float, payload_added_at_s: float) -> str | None:
    """``uncertainty.payload_added_at_s`` > 0 only with a payload to add."""
    if payload_added_at_s > 0.0 and not payload_kg > 0.0:
        return ("0 when there is no payload (uncertainty.payload_kg = 0): nothing would be "
                "added")  # fmt: skip
    return None


def robot_source_problems(model, urdf, mjcf) -> list:
    """``[robot]``'s rules between its fields (the section's validator and the scenario's
    cross-field pass): exactly one of ``model``, ``urdf``, ``mjcf``, and a ``model`` that names a
    robot. At most one problem, as ``(path in the section, value, expected)``."""
    given = {k: v for k, v in (("model", model), ("urdf", urdf), ("mjcf", mjcf)) if v is not None}
    if len(given) != 1:
        return [((), given, "exactly one of robot.model, robot.urdf, robot.mjcf")]
    names = _bundled_names()
    if model is not None and model not in names:
        from ..robots.loader import BUNDLED

        close = difflib.get_close_matches(model, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        more = len(names) - len(BUNDLED)
        extra = (f" or one of the {more} URDFs of example-robot-data" if more
                 else " (pip install 'tdsmc[robots]' adds example-robot-data's)")  # fmt: skip
        return [(("model",), model, f"one of {', '.join(map(repr, BUNDLED))}{extra}{hint}")]
    return []


def _bundled_names() -> tuple[str, ...]:
    """Every robot name (the bundled ones and an installed example-robot-data's):
    :func:`tdsmc.robots.loader.robot_names`, the lookup of every entry point."""
    from ..robots.loader import robot_names

    return tuple(robot_names())


class RobotSection(_Model):
    """``[robot]``: which manipulator (one of ``model``, ``urdf``, ``mjcf``), joints to lock and
    the FARA AT2's inverse-kinematics branch.

    ``model`` names a bundled robot (``fara_at2``, ``panda``, ``ur5``) or a URDF of an installed
    example-robot-data (``ur10_robot``, ``kinova``, ...); ``urdf`` / ``mjcf`` is a path to a file (relative paths in a scenario file are relative to that file).
    ``locked_joints`` removes joints from the model, each locked at 0 (clipped into its limits),
    in addition to a bundled robot's own locks (the Panda's fingers).
    ``end_effector`` names the frame whose origin follows a Cartesian ``[reference]`` (and
    carries the ``[uncertainty]`` payload): default the bundled robot's tool frame
    (``panda_hand_tcp``, ``tool0``, the FARA AT2's ``tool``), else the file's last frame.
    """

    model: Annotated[str | None, _Expect("a bundled robot name")] = "fara_at2"
    urdf: Annotated[str | None, Field(min_length=1), _Expect("a path to a .urdf file")] = None
    mjcf: Annotated[str | None, Field(min_length=1), _Expect("a path to an MJCF .xml file")] = None
    locked_joints: Annotated[
        tuple[Annotated[str, Field(min_length=1)], ...],
        BeforeValidator(_as_tuple),
        _Expect("a list of joint names"),
    ] = ()
    elbow: Annotated[Literal[-1, 1], _Expect("-1 or 1")] = s4.ELBOW
    end_effector: Annotated[str | None, Field(min_length=1), _Expect("a frame name")] = None

    @model_validator(mode="before")
    @classmethod
    def _file_replaces_model(cls, data: Any) -> Any:
        # a file given without a model: the model's default ("fara_at2") does not apply
        if isinstance(data, Mapping) and "model" not in data and (
            data.get("urdf") is not None or data.get("mjcf") is not None
        ):
            data = {**data, "model": None}
        return data

    @model_validator(mode="after")
    def _check(self) -> RobotSection:
        problems = robot_source_problems(self.model, self.urdf, self.mjcf)
        if problems:
            raise _Problems(problems)
        return self

    @property
    def source(self) -> str:
        """The bundled name or the file path."""
        return self.model or self.urdf or self.mjcf or ""

    @property
    def display_name(self) -> str:
        """``model``, or the file's stem."""
        return self.model or Path(self.urdf or self.mjcf or "robot").stem


class JointReferenceSection(_Model):
    """``[joint_reference]``: a joint-space task, ``q_i(t) = center_i + amplitude_i sin(omega_i t
    + phase_i)`` (rad), one entry per joint. The default task of every robot but the FARA AT2
    (see :func:`tdsmc.reference.default_joint_task`)."""

    center_rad: _vec(Finite, what="one per joint")
    amplitude_rad: _vec(NonNeg, what="one per joint")
    omega_rad_s: _vec(NonNeg, what="one per joint")
    phase_rad: _vec(Finite, what="one per joint")


class ReferenceSection(_Model):
    """``[reference]``: ``x_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i)``, i = X, Y, Z.

    Section 4: ``X_d = 0.43 + 0.02 sin t``, ``Y_d = 0.1 sin t``, ``Z_d = 0.26 + 0.1 cos 0.5t``
    (the cosine is written as a sine with phase pi/2).
    """

    offset_m: _vec(Finite, length=3, what="X, Y, Z") = s4.PATH_OFFSET_M
    amplitude_m: _vec(Finite, length=3, what="X, Y, Z") = s4.PATH_AMPLITUDE_M
    omega_rad_s: _vec(NonNeg, length=3, what="X, Y, Z") = s4.PATH_OMEGA_RAD_S
    phase_rad: _vec(Finite, length=3, what="X, Y, Z") = s4.PATH_PHASE_RAD


class FrictionSection(_Model):
    """``[friction]``: ``tau_F = viscous * qd + coulomb * sign(qd)`` per joint (section 4)."""

    viscous: _vec(NonNeg, what="one per joint") = s4.FRICTION_VISCOUS
    coulomb: _vec(NonNeg, what="one per joint") = s4.FRICTION_COULOMB


class DisturbanceTerm(_Model):
    """One sinusoid ``amplitude * sin(omega_rad_s * t + phase_rad)`` of tau_d on ``joint``."""

    joint: _int(ge=0)
    amplitude: Finite
    omega_rad_s: NonNeg
    phase_rad: Finite = 0.0


def _paper_disturbance() -> tuple[DisturbanceTerm, ...]:
    # Section 4: tau_d = [-2 sin 0.5t - 2 sin t, 2 sin 0.5t + 1.5 sin 0.75t,
    #                     -1.5 sin 0.5t - 0.8 sin 0.25t] (tdsmc.section4.DISTURBANCE_TERMS)
    return tuple(DisturbanceTerm(joint=j, amplitude=a, omega_rad_s=w)
                 for j, a, w in s4.DISTURBANCE_TERMS)  # fmt: skip


_TERM_KEYS = ", ".join(DisturbanceTerm.model_fields)


class DisturbanceSection(_Model):
    """``[disturbance]``: tau_d(t) as a sum of sinusoids (``terms``) plus, when
    ``random_std_nm`` is not 0, a seeded random band-limited torque of that standard deviation
    per joint whose spectrum is flat up to ``random_bandwidth_hz`` (:mod:`tdsmc.sensors`,
    docs/sensors.md); enters eq. (25) as ``tau - tau_d``."""

    terms: Annotated[
        tuple[Annotated[DisturbanceTerm, _Expect(f"a table with keys {_TERM_KEYS}")], ...],
        BeforeValidator(_as_tuple),
        _Expect(f"a list of tables with keys {_TERM_KEYS}"),
    ] = Field(default_factory=_paper_disturbance)
    random_std_nm: _one_or_per_joint(
        text="a number in 0..1e9 (N·m) or a list of one per joint", le=1e9) = 0.0  # fmt: skip
    random_bandwidth_hz: Pos = 5.0


def _any_on(v: Any) -> bool:
    return any(v) if isinstance(v, tuple) else bool(v)


class SensorsSection(_Model):
    """``[sensors]``: what the controller measures instead of the true ``(q, qd)`` (all off by
    default; docs/sensors.md gives the equations).

    * ``encoder_counts_per_rev``: 0 (ideal) or the counts per revolution N of each joint's
      encoder, ``q_m = round(q / step) step`` with ``step = 2 pi / N`` (one number or one per
      joint);
    * ``position_noise_std_rad``, ``velocity_noise_std_rad_s``: white Gaussian noise on the
      measured position (before the quantisation) and velocity (one number or one per joint);
    * ``velocity_source``: ``"measured"`` (``qd + noise``) or ``"finite_difference"``
      (``(q_m[k] - q_m[k-1]) / K + noise``, of the quantised, noisy position);
    * ``delay_samples``: the controller at sample k sees the measurement of sample
      ``max(k - d, 0)``.
    """

    encoder_counts_per_rev: _one_or_per_joint(
        integer=True, text="0 (ideal) or an integer >= 2 and < 2**53 (counts per revolution), "
        "or a list of one per joint") = 0  # fmt: skip
    position_noise_std_rad: _one_or_per_joint(
        text="a number in 0..1e3 (rad) or a list of one per joint", le=1e3) = 0.0  # fmt: skip
    velocity_noise_std_rad_s: _one_or_per_joint(
        text="a number in 0..1e6 (rad/s) or a list of one per joint", le=1e6) = 0.0  # fmt: skip
    velocity_source: Annotated[
        Literal["measured", "finite_difference"], _Expect("'measured' or 'finite_difference'")
    ] = "measured"
    delay_samples: _int(ge=0, le=MAX_SAMPLES) = 0

    @property
    def active(self) -> bool:
        """True when the controller does not see the true state."""
        return (_any_on(self.encoder_counts_per_rev) or _any_on(self.position_noise_std_rad)
                or _any_on(self.velocity_noise_std_rad_s) or self.delay_samples > 0
                or self.velocity_source != "measured")  # fmt: skip


class ActuatorSection(_Model):
    """``[actuator]``: between the saturated command and the joint (off by default;
    docs/sensors.md): a transport delay of ``delay_samples`` samples (zero torque before the
    first command arrives), then a first-order lag ``T dtau/dt = u - tau`` with
    ``T = lag_time_constant_s`` (0: none), integrated exactly over each RK4 stage."""

    delay_samples: _int(ge=0, le=MAX_SAMPLES) = 0
    lag_time_constant_s: NonNeg = 0.0

    @property
    def active(self) -> bool:
        """True when the joint does not receive the saturated command as it is."""
        return self.delay_samples > 0 or self.lag_time_constant_s > 0.0


class UncertaintySection(_Model):
    """``[uncertainty]``: how the model-based laws' nominal model and the true plant differ from
    the robot as described.

    * Nominal model of the model-based baselines: ``J0 = s_M M``, ``V0 = s_C C``, ``G0 = s_G G``
      (``inertia_scale``, ``coriolis_scale``, ``gravity_scale``; section 4: 0.85).
    * True plant (what is simulated; no controller knows it, the proposed law uses only its
      constant J_bar): a payload at the end-effector frame (``payload_kg`` at ``payload_com_m``
      in that frame, with the principal rotational inertia ``payload_inertia_kgm2`` about its
      centre of mass, axes of that frame), every link's mass (centres of mass kept) and
      rotational inertia about its centre of mass scaled by ``link_mass_scale`` and
      ``link_inertia_scale``, and per-joint viscous ``damping`` (N·m·s/rad, added to the
      friction) and rotor ``armature`` (kg·m^2, added to M's diagonal).
    * ``payload_added_at_s``: when the payload is attached (a payload picked up mid-run): 0,
      on from the start; ``t > 0``, the plant is without it before the first sample time
      ``t_k >= t`` and with it from that sample on (the compiled plants only; the time must
      be inside the run, checked before it).

    With the defaults the plant is the robot as described (the paper's case).
    """

    inertia_scale: _num(gt=0, le=10) = 0.85
    coriolis_scale: _num(gt=0, le=10) = 0.85
    gravity_scale: _num(gt=0, le=10) = 0.85
    payload_kg: _num(ge=0, le=1e4) = 0.0
    payload_com_m: _vec(Finite, length=3, what="x, y, z in the end-effector frame") = (0.0, 0.0, 0.0)
    payload_inertia_kgm2: _vec(NonNeg, length=3, what="Ixx, Iyy, Izz about the payload's centre") = (
        0.0, 0.0, 0.0)  # fmt: skip
    link_mass_scale: _num(gt=0, le=10) = 1.0
    link_inertia_scale: _num(gt=0, le=10) = 1.0
    damping: _vec(NonNeg, what="one per joint") = (0.0, 0.0, 0.0)
    armature: _vec(NonNeg, what="one per joint") = (0.0, 0.0, 0.0)
    payload_added_at_s: _num(ge=0, le=1e9) = 0.0

    @model_validator(mode="after")
    def _check_payload_change(self) -> UncertaintySection:
        expected = payload_time_problem(self.payload_kg, self.payload_added_at_s)
        if expected:
            raise _Problems([(("payload_added_at_s",), self.payload_added_at_s, expected)])
        return self

    @property
    def has_payload(self) -> bool:
        """True when a payload is carried (``payload_kg > 0``; the plant ignores a payload's
        inertia without its mass)."""
        return self.payload_kg > 0.0

    @property
    def payload_changes(self) -> bool:
        """True when the payload is attached during the run (``payload_added_at_s > 0``)."""
        return self.payload_added_at_s > 0.0

    def without_payload(self) -> UncertaintySection:
        """This section without its payload: the plant before ``payload_added_at_s``."""
        return self.model_copy(update={"payload_kg": 0.0, "payload_com_m": (0.0, 0.0, 0.0),
                                       "payload_inertia_kgm2": (0.0, 0.0, 0.0),
                                       "payload_added_at_s": 0.0})  # fmt: skip

    @property
    def plant_is_nominal(self) -> bool:
        """True when the true plant is the robot as described (no payload, scales 1, no damping
        or armature)."""
        return (self.payload_kg == 0.0 and self.link_mass_scale == 1.0
                and self.link_inertia_scale == 1.0 and not any(self.damping)
                and not any(self.armature))  # fmt: skip


class LimitsSection(_Model):
    """``[limits]``: symmetric actuator saturation, ``-tau_max <= tau <= tau_max`` (N·m)."""

    tau_max: _vec(_num(gt=0, le=1e9), what="one per joint") = s4.TAU_MAX  # 1e9: drawable


class InitialSection(_Model):
    """``[initial]``: ``q(0) = q_d(0) + q_offset_rad``; ``qd(0) = qd_rad_s`` (absolute)."""

    q_offset_rad: _vec(Finite, what="one per joint") = s4.Q_OFFSET_RAD
    qd_rad_s: _vec(Finite, what="one per joint") = (0.0, 0.0, 0.0)


class MetricsSection(_Model):
    """``[metrics]``: RMSE window (section 4: 2 to 20 s), convergence tolerance, chattering."""

    rmse_window_s: _vec(NonNeg, length=2, what="start, end") = (2.0, 20.0)
    convergence_tol_rad: Pos = 1e-3
    chattering_cutoff_hz: Pos = 50.0

    @model_validator(mode="after")
    def _check(self) -> MetricsSection:
        expected = rmse_window_problem(self.rmse_window_s)
        if expected:
            raise _Problems([(("rmse_window_s",), self.rmse_window_s, expected)])
        return self


class DivergenceSection(_Model):
    """``[divergence]``: a run stops with status "diverged" once |q| or |qd| exceeds these."""

    max_abs_q_rad: Pos = 100.0
    max_abs_qd_rad_s: Pos = s4.MAX_ABS_QD_RAD_S


_PAPER_DESCRIPTION = (
    "Section 4 of the paper: 3-DOF SAMSUNG FARA AT2 (docs/model.md) tracking "
    "X = 0.43 + 0.02 sin t, Y = 0.1 sin t, Z = 0.26 + 0.1 cos 0.5t for 20 s at 1 ms, "
    "with viscous + Coulomb friction, sinusoidal disturbance, 0.85-scaled nominal model "
    "for the baselines and torque limits +-[35, 55, 30] N·m."
)


