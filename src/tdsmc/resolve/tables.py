"""The compiled loop's inputs that come from the scenario alone (not from the controller): the
robot kind and its plant, the initial state, the friction and disturbance coefficients, the
torque limits, the divergence bounds and the sensor / actuator tables.

:func:`tdsmc.sim.prepare` adds what the controller decides (its packed gains, its state, the
nominal model it is given) and the per-run work arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..plant import true_plant
from ..reference import Reference, initial_state
from ..scenario import Scenario
from ..sensors import per_joint, sensing_for

__all__ = ["LoopTables", "change_step", "loop_tables"]


@dataclass(frozen=True)
class LoopTables:
    """What a run of a scenario integrates, controller aside.

    ``robot_kind`` is ``"fara_at2"`` (the paper's robot with the plant as described: its closed
    form, ``fara_rp`` its packed parameters) or ``"tree"`` (every other case: ``robot`` as
    :func:`tdsmc.load_robot` gives it and ``plant_rbd`` the true plant,
    :func:`tdsmc.plant.true_plant`: payload, link scales, armature; the ``[uncertainty]``
    damping is added to ``viscous``).

    A payload added mid-run (``uncertainty.payload_added_at_s > 0``, always on the tree):
    ``plant_rbd`` is the plant with it, ``plant_rbd_before`` without it, and the loop steps
    ``plant_rbd_before`` over the samples ``k < change_step`` (:func:`change_step`). With no
    change ``plant_rbd_before`` is None and ``change_step`` 0."""

    robot_kind: str
    fara_rp: np.ndarray | None
    robot: object
    plant_rbd: object
    q0: np.ndarray
    qd0: np.ndarray
    K: float
    tau_max: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    d_joint: np.ndarray
    d_amp: np.ndarray
    d_omega: np.ndarray
    d_phase: np.ndarray
    max_q: float
    max_qd: float
    #: the sensor and actuator arrays (:func:`tdsmc.sensors.sensing_for`), None when all off
    sensing: object
    #: the random disturbance: ``(seed, std per joint, bandwidth_hz)``, None when off
    random_disturbance: tuple | None
    #: the plant before a payload added mid-run (None: no change)
    plant_rbd_before: object = None
    #: the first sample stepped with the payload (0: from the start)
    change_step: int = 0


def change_step(t_change: float, K: float) -> int:
    """The first sample ``k`` with ``t_k = k K >= t_change`` (to 1e-9 of a sample: a time on the
    grid is its own sample), 0 for ``t_change = 0``: the plant is stepped with the payload from
    the interval ``[t_k, t_(k+1))`` on."""
    if t_change <= 0.0:
        return 0
    return int(math.ceil(t_change / K - 1e-9))


def loop_tables(scenario: Scenario, ref: Reference) -> LoopTables:
    """The :class:`LoopTables` of ``scenario`` on its reference ``ref`` (fresh arrays)."""
    n = scenario.n_dof
    viscous, coulomb = scenario.friction_arrays()
    d_joint, d_amp, d_omega, d_phase = scenario.disturbance_arrays()
    q0, qd0 = initial_state(scenario, ref)
    random_dist = None
    dsec = scenario.disturbance
    if np.any(np.asarray(dsec.random_std_nm, dtype=np.float64)):
        random_dist = (int(scenario.seed), per_joint(dsec.random_std_nm, n),
                       float(dsec.random_bandwidth_hz))  # fmt: skip
    unc = scenario.uncertainty
    fara_rp = robot = plant_rbd = plant_before = None
    k_change = 0
    if scenario.robot.model == "fara_at2" and not scenario.robot.locked_joints and (
        unc.plant_is_nominal
    ):
        robot_kind = "fara_at2"
        fara_rp = scenario.robot_model().rp
    else:
        robot_kind = "tree"
        robot = scenario.robot_info()
        plant_rbd = true_plant(robot, unc)
        if unc.payload_changes:
            plant_before = true_plant(robot, unc.without_payload())
            k_change = change_step(float(unc.payload_added_at_s),
                                   float(scenario.time.sample_time_s))  # fmt: skip
        viscous = viscous + np.asarray(unc.damping, dtype=np.float64)
    return LoopTables(
        robot_kind=robot_kind,
        fara_rp=fara_rp,
        robot=robot,
        plant_rbd=plant_rbd,
        q0=q0,
        qd0=qd0,
        K=float(scenario.time.sample_time_s),
        tau_max=scenario.tau_max_array(),
        viscous=viscous,
        coulomb=coulomb,
        d_joint=d_joint,
        d_amp=d_amp,
        d_omega=d_omega,
        d_phase=d_phase,
        max_q=float(scenario.divergence.max_abs_q_rad),
        max_qd=float(scenario.divergence.max_abs_qd_rad_s),
        sensing=sensing_for(scenario, n_steps=ref.q.shape[0]),
        random_disturbance=random_dist,
        plant_rbd_before=plant_before,
        change_step=k_change,
    )
