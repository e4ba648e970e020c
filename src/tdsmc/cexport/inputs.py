"""Scenario -> what a C export needs: the ONE place that resolves a scenario, a robot and a
controller for :mod:`tdsmc.cexport`, through the resolve stage as ``tdsmc simulate`` does
(:func:`tdsmc.preflight`, then :func:`tdsmc.resolve.controller_for`: a controller name gets the
robot's default gains and J_bar, a given J_bar is checked against the TDE condition).

Everything else in the package reads the :class:`ExportInputs` returned here.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: controllers the exporter can write, and the robots each one can run on
MODEL_FREE = ("proposed", "adaptive_tde", "adaptive_s", "adaptive_gain", "ppc")
#: doubles per joint of each law's C state after tdsmc's state layout (a cache of the last
#: sample's work; docs/deployment.md)
CACHE_PER_JOINT = {name: 2 for name in MODEL_FREE}
#: the model-based laws: their nominal model J0, V0, G0 is exported for the FARA AT2's closed
#: form only (the compiled dynamics of other arms are not)
MODEL_BASED: tuple[str, ...] = ("ntsmc", "nftsmc", "gntsmc", "ctc")


@dataclass(frozen=True)
class ExportInputs:
    """Everything a C export is generated from (all resolved and checked)."""

    #: the scenario as resolved (:class:`tdsmc.Scenario`)
    scenario: object
    #: the controller with the gains a run of ``scenario`` uses (robot defaults, J_bar)
    controller: object
    n_dof: int
    #: the control period K (s), also the TDE delay
    sample_time: float
    #: actuator limits of eq. (33), N·m, shape (n_dof,)
    tau_max: np.ndarray
    #: the packed parameter vector the compiled kernel reads (``controller.pack``)
    packed: np.ndarray
    state_size: int
    #: the scenario's robot model name (``fara_at2``, ``panda``, ``ur5``, ``urdf``...)
    robot: str
    #: True when the robot is the FARA AT2 on its closed form (the C plant can be exported)
    closed_form: bool
    #: sha256 of the scenario's TOML (``Scenario.to_toml()``)
    scenario_sha256: str
    scenario_toml: str
    #: the C plant's data (FARA AT2 closed form, sensors and random disturbance off), else None
    plant: PlantInputs | None = None
    #: why there is no plant (``plant`` None), for the error message
    no_plant_reason: str = ""

    @property
    def c_state_size(self) -> int:
        """Doubles in the C state struct: tdsmc's ``state_size`` followed by the law's cache."""
        return self.state_size + self.n_dof * CACHE_PER_JOINT.get(self.controller.name, 0)


@dataclass(frozen=True)
class PlantInputs:
    """What the exported FARA AT2 plant and reference need (:mod:`tdsmc.cexport.plant`)."""

    rp: tuple[float, ...]  # the closed form's parameters, tdsmc.robots.fara_at2.PARAM_NAMES order
    elbow: float
    substeps: int
    n_steps: int
    duration_s: float
    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    #: disturbance terms (joint, amplitude, omega, phase), in the scenario's order
    disturbance: tuple[tuple[int, float, float, float], ...]
    ref_offset: tuple[float, ...]
    ref_amplitude: tuple[float, ...]
    ref_omega: tuple[float, ...]
    ref_phase: tuple[float, ...]
    q_offset: tuple[float, ...]
    qd0: tuple[float, ...]
    rmse_window: tuple[float, float]
    det_tol: float
    max_abs_q: float
    max_abs_qd: float


def export_inputs(scenario="paper", controller=None, *, robot=None, params=None) -> ExportInputs:
    """Resolve ``scenario`` (a name, a TOML path or a :class:`tdsmc.Scenario`) or ``robot`` (a
    bundled name or a URDF/MJCF path: its default scenario), and ``controller`` (a name, a
    parameter object, or None: ``params``' controller, else ``"proposed"``) or ``params`` (a
    parameter TOML file, as ``tdsmc simulate --params``), the way ``tdsmc simulate`` does.

    Raises one :class:`ScenarioError` listing every problem (scenario, controller,
    parameter file, a law that cannot be exported), before anything is written.
    """
    from ..controllers import ControllerError, ControllerParams, resolve
    from ..params import load_params
    from ..resolve import controller_for, preflight  # the robot's default gains, J_bar
    from ..scenario import Scenario, ScenarioError, load_scenario

    problems: list[str] = []

    def collect(fn, *args):
        try:
            return fn(*args)
        except (ScenarioError, ControllerError, ValueError, TypeError, OSError) as e:
            lines = getattr(e, "problems", None) or str(e).splitlines()
            problems.extend(str(x) for x in lines)
            return None

    sc = None
    if robot is not None:
        if not (isinstance(scenario, str) and scenario == "paper"):
            problems.append("robot: give either a scenario or a robot (its default task), not both")
        else:
            sc = collect(Scenario.for_robot, robot)
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = collect(load_scenario, scenario)
    ctrl = None
    given = False
    if params is not None:
        ctrl = collect(load_params, params)
        given = True
        if ctrl is not None and controller is not None:
            name = controller if isinstance(controller, str) else getattr(controller, "name", "?")
            if name != ctrl.name:
                problems.append(f"controller: got {name!r}, but params {params} is for "
                                f"{ctrl.name!r}; expected the same controller or none")  # fmt: skip
                ctrl = None
    elif isinstance(controller, ControllerParams):
        ctrl, given = controller, True
    else:
        ctrl = collect(resolve, "proposed" if controller is None else controller)
    if ctrl is not None and ctrl.name not in MODEL_FREE + MODEL_BASED:
        why = (" (it needs the inertia matrix at every sample and its coupled saturation, "
               "which the C step does not have yet; docs/deployment.md)"
               if getattr(ctrl, "model_terms", "") == "inertia" else "")  # fmt: skip
        problems.append(
            f"controller: got {ctrl.name!r}{why}; the C export covers {', '.join(MODEL_FREE)} "
            f"(any arm) and {', '.join(MODEL_BASED)} (the FARA AT2's closed form)"
        )
        ctrl = None
    if sc is not None and ctrl is not None:
        pf = collect(lambda: preflight(sc, ctrl))
        if pf is not None:
            sc = pf.scenario
            ctrl = collect(controller_for, sc, ctrl if given else ctrl.name)
    if sc is None or ctrl is None or problems:
        raise ScenarioError(problems or ["export: nothing to export"])
    n = int(sc.n_dof)
    K = float(sc.time.sample_time_s)
    tau_max = np.asarray(sc.tau_max_array(), dtype=np.float64)
    packed = collect(ctrl.pack, n, K, tau_max)
    if packed is None:
        src = f"{params}: " if params is not None else ""
        raise ScenarioError([f"{src}{p}" for p in problems])
    closed_form = (sc.robot.model == "fara_at2" and not sc.robot.locked_joints
                   and bool(sc.uncertainty.plant_is_nominal))  # fmt: skip
    if ctrl.name in MODEL_BASED and not closed_form:
        what = ("a modified FARA AT2 (locked joints or a perturbed plant)"
                if sc.robot.model == "fara_at2" else f"robot {sc.robot.model!r}")  # fmt: skip
        raise ScenarioError([
            f"controller: {ctrl.name!r} is model-based and its nominal model J0, V0, G0 is "
            f"exported for the FARA AT2's closed form only; the scenario has {what}; expected "
            f"the FARA AT2 as described, or a model-free law ({', '.join(MODEL_FREE)})"])
    toml = sc.to_toml()
    plant, why = _plant_inputs(sc, closed_form)
    return ExportInputs(
        scenario=sc,
        controller=ctrl,
        n_dof=n,
        sample_time=K,
        tau_max=tau_max,
        packed=np.asarray(packed, dtype=np.float64),
        state_size=int(ctrl.state_size(n)),
        robot=_robot_name(sc),
        closed_form=closed_form,
        scenario_sha256=hashlib.sha256(toml.encode("utf-8")).hexdigest(),
        scenario_toml=toml,
        plant=plant,
        no_plant_reason=why,
    )


def _plant_inputs(sc, closed_form: bool):
    """The C plant's data of scenario ``sc``, or (None, why not)."""
    if not closed_form:
        what = "a modified plant" if sc.robot.model == "fara_at2" else f"robot {sc.robot.model!r}"
        return None, f"the scenario has {what}; expected the FARA AT2 as described"
    from ..reference import SINGULAR_DET_TOL
    from ..sensors import sensing_for

    if sensing_for(sc, n_steps=sc.n_steps) is not None:
        return None, "the scenario's [sensors] or [actuator] models are on; expected them off"
    if np.any(np.asarray(sc.disturbance.random_std_nm, dtype=np.float64)):
        return None, "the scenario's random disturbance is on; expected random_std_nm = 0"
    if sc.joint_reference is not None:
        return None, "the scenario has a [joint_reference] task; expected a Cartesian path"
    viscous, coulomb = sc.friction_arrays()
    d_joint, d_amp, d_omega, d_phase = sc.disturbance_arrays()
    ref = sc.reference
    fl = lambda xs: tuple(float(x) for x in xs)  # noqa: E731
    return PlantInputs(
        rp=fl(sc.robot_model().rp),
        elbow=float(sc.robot.elbow),
        substeps=int(sc.time.substeps),
        n_steps=int(sc.n_steps),
        duration_s=float(sc.time.duration_s),
        viscous=fl(viscous),
        coulomb=fl(coulomb),
        disturbance=tuple((int(j), float(a), float(w), float(p))
                          for j, a, w, p in zip(d_joint, d_amp, d_omega, d_phase, strict=True)),  # equivalent: the four arrays of disturbance_arrays() have one length  # pragma: no mutate
        ref_offset=fl(ref.offset_m),
        ref_amplitude=fl(ref.amplitude_m),
        ref_omega=fl(ref.omega_rad_s),
        ref_phase=fl(ref.phase_rad),
        q_offset=fl(sc.initial.q_offset_rad),
        qd0=fl(sc.initial.qd_rad_s),
        rmse_window=(float(sc.metrics.rmse_window_s[0]), float(sc.metrics.rmse_window_s[1])),
        det_tol=float(SINGULAR_DET_TOL),
        max_abs_q=float(sc.divergence.max_abs_q_rad),
        max_abs_qd=float(sc.divergence.max_abs_qd_rad_s),
    ), ""


def _robot_name(sc) -> str:
    """The robot as the scenario names it: a bundled model's name, else its file's name."""
    r = sc.robot
    if r.model is not None:
        return str(r.model)
    return Path(str(r.urdf or r.mjcf)).name


def describe_source(scenario, robot, params) -> str:
    """A short description of what was exported from, for the header comment."""
    if robot is not None:
        return f"robot {Path(str(robot)).name if isinstance(robot, Path) else robot}"
    if isinstance(scenario, (str, Path)):
        return f"scenario {scenario}"
    return f"scenario {getattr(scenario, 'name', '?')}"
