"""The result object of a simulation (python-control style): arrays, internals, status, metrics."""

from __future__ import annotations

import io as _io
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from . import metrics as _m
from .io import atomic_write_bytes, dumps_strict, loads_strict


def _has_missing(v) -> bool:
    """True if a metric value (a number or a per-joint array) has a NaN/inf entry."""
    if isinstance(v, np.ndarray):
        return bool(v.size) and not bool(np.isfinite(v).all())
    return isinstance(v, float) and not np.isfinite(v)


def _finite_or_none(v):
    """Per-joint arrays -> lists, with every NaN/inf entry (and a NaN/inf number) as None."""
    if isinstance(v, np.ndarray):
        return [float(x) if np.isfinite(x) else None for x in v.tolist()]
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    return v


ARRAY_FIELDS = ("t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_cmd", "tau_applied")
#: arrays a run has only with sensor or actuator models on (None otherwise)
OPTIONAL_ARRAY_FIELDS = ("q_measured", "qd_measured", "tau_joint")


@dataclass(eq=False)
class Result:
    """One closed-loop run. Arrays are time-major ``(n_samples, n_dof)`` at the sampling period.

    ``q, qd`` are the plant state at each sample ``t_k``, ``tau_cmd`` the controller's output and
    ``tau_applied`` the saturated torque held over ``[t_k, t_k+1)``. ``internals`` holds the
    controller's own signals (``S``, ``gamma``, ``W_hat``, ``Psi`` for the proposed law; ``s`` for
    the baselines). ``status`` is ``"ok"`` when the run completed; otherwise ``"nonfinite"`` or
    ``"diverged"`` with ``t_stop`` the time it happened, and the arrays end before it.

    From :func:`~tdsmc.simulate`, ``t`` and ``q_ref, qd_ref, qdd_ref`` are read-only views of
    the scenario's cached reference trajectory (shared by every run of that scenario); copy
    them to modify them. The other arrays belong to the result.

    With ``[sensors]`` on, ``q_measured, qd_measured`` are what the controller saw at each
    sample (quantised, noisy, delayed; :mod:`tdsmc.sensors`) while ``q, qd`` (and the errors
    and metrics) stay the true state; with ``[actuator]`` on, ``tau_joint`` is the torque at the
    joint at ``t_k`` (after the actuator's delay and lag) while ``tau_applied`` stays the
    saturated torque the controller sent. Each is None when its models are off.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    internals: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    t_stop: float | None = None
    controller: str = ""
    controller_params: dict = field(default_factory=dict)
    plant: str = "closed-form"
    scenario_toml: str = ""
    wall_time_s: float = float("nan")
    meta: dict = field(default_factory=dict)
    q_measured: np.ndarray | None = None
    qd_measured: np.ndarray | None = None
    tau_joint: np.ndarray | None = None

    # ---------------------------------------------------------------- derived quantities
    @property
    def tau_demand(self) -> np.ndarray:
        """The torque the law asked for before the actuator limits (eq. 33): ``tau_cmd``, or the
        internal ``tau_demand`` of a law that applies the limits itself (its ``tau_cmd`` is
        already within them), which the saturation metric counts."""
        d = self.internals.get("tau_demand")
        return self.tau_cmd if d is None else d

    @property
    def ok(self) -> bool:
        """True when the run completed (``status == "ok"``)."""
        return self.status == "ok"

    @property
    def e(self) -> np.ndarray:
        """Tracking error q - q_ref (rad)."""
        return self.q - self.q_ref

    @property
    def ed(self) -> np.ndarray:
        """Velocity error qd - qd_ref (rad/s)."""
        return self.qd - self.qd_ref

    @cached_property
    def scenario(self):
        """The :class:`~tdsmc.scenario.Scenario` that made this run (from its stored TOML)."""
        import tomllib

        from .scenario import Scenario

        return Scenario.from_dict(tomllib.loads(self.scenario_toml))

    @property
    def rmse_window(self) -> tuple[float, float]:
        """The scenario's RMSE window ``(t0, t1)`` in seconds."""
        w = self.scenario.metrics.rmse_window_s
        return float(w[0]), float(w[1])

    @property
    def rmse(self) -> np.ndarray:
        """RMSE per joint over the scenario's window (the paper's Table 2)."""
        return _m.rmse(self.t, self.e, *self.rmse_window)

    @property
    def convergence_time(self) -> np.ndarray:
        """Per joint, :func:`tdsmc.metrics.convergence_time` with the scenario's tolerance."""
        return _m.convergence_time(self.t, self.e, self.scenario.metrics.convergence_tol_rad)

    def metrics(self) -> dict:
        """Every measure of :mod:`tdsmc.metrics`, per joint, plus status and wall time.

        Strict-JSON ready: a value that does not exist (a run that stopped before the RMSE
        window, an error that never converges, an overflow) is ``None``, never NaN or inf, and
        ``notes`` gives the reason, keyed like the value (``notes["rmse"]``). A run that stopped
        inside the window gets a note saying over which span its measures were taken.
        """
        t0, t1 = self.rmse_window
        sc = self.scenario
        K = sc.time.sample_time_s
        tol = sc.metrics.convergence_tol_rad
        with np.errstate(all="ignore"):
            e = self.e
            out = {
                "status": self.status,
                "message": self.message,
                "t_stop": self.t_stop,
                "controller": self.controller,
                "plant": self.plant,
                "rmse": _m.rmse(self.t, e, t0, t1),
                "rmse_window_s": [t0, t1],
                "max_abs_error": _m.max_abs_error(self.t, e, t0, t1),
                "convergence_time_s": _m.convergence_time(self.t, e, tol),
                "convergence_tol_rad": tol,
                "chattering": _m.chattering(
                    self.t, self.tau_applied, t0, t1, sc.metrics.chattering_cutoff_hz
                ),
                "chattering_cutoff_hz": sc.metrics.chattering_cutoff_hz,
                "total_variation_rate": _m.total_variation_rate(self.t, self.tau_applied, t0, t1),
                "energy": _m.energy(self.t, self.tau_applied, dt=K),
                "saturation_share": _m.saturation_share(self.tau_demand, sc.tau_max_array()),
                "wall_time_s": self.wall_time_s,
            }
            if "rho" in self.internals:  # a funnel (ppc): whether and when e left it
                out["funnel_exit_time_s"] = _m.funnel_exit_time(self.t, e, self.internals["rho"])
                out["funnel_left"] = bool(np.isfinite(out["funnel_exit_time_s"]).any())
        notes = self._metric_notes(out, t0, t1, tol)
        if "funnel_exit_time_s" in out and _has_missing(out["funnel_exit_time_s"]):
            inside = [i for i, v in enumerate(out["funnel_exit_time_s"]) if not np.isfinite(v)]
            notes["funnel_exit_time_s"] = (f"joint(s) {', '.join(map(str, inside))}: |e| stayed "
                                           "inside the funnel rho(t) for the whole run")  # fmt: skip
        clean = {k: _finite_or_none(v) for k, v in out.items()}
        clean["notes"] = notes
        return clean

    def _metric_notes(self, out: dict, t0: float, t1: float, tol: float) -> dict[str, str]:
        """Why a value of :meth:`metrics` is ``None`` (or partial), keyed like the value."""
        n = len(self.t)
        stop = None
        if self.t_stop is not None:
            stop = f"the run stopped ({self.status}) at t = {self.t_stop:g} s"
        last = float(self.t[-1]) if n else None
        notes: dict[str, str] = {}
        windowed = ("rmse", "max_abs_error", "chattering", "total_variation_rate")
        if n == 0:
            reason = f"{stop or 'the run has no samples'}, before its first sample: no data"
            for k in windowed + ("convergence_time_s", "saturation_share"):
                notes[k] = reason
            notes["energy"] = reason + " (0 over an empty run)"
        elif last < t0 - 1e-12:
            reason = f"{stop or f'the run ended at t = {last:g} s'}, before the RMSE window"
            for k in windowed:
                notes[k] = f"{reason} {t0:g}-{t1:g} s"
        elif stop and last < t1 - 1e-12:
            for k in windowed:
                notes[k] = (
                    f"{stop}: measured over {t0:g}-{last:g} s only, not the whole RMSE window "
                    f"{t0:g}-{t1:g} s"
                )
        for k in ("chattering", "total_variation_rate"):
            if k not in notes and _has_missing(out[k]):
                need = 4 if k == "chattering" else 2
                notes[k] = f"fewer than {need} samples in the RMSE window {t0:g}-{t1:g} s"
        if "convergence_time_s" not in notes and _has_missing(out["convergence_time_s"]):
            joints = [i for i, v in enumerate(out["convergence_time_s"]) if not np.isfinite(v)]
            notes["convergence_time_s"] = (
                f"joint(s) {', '.join(map(str, joints))}: |e| does not stay below {tol:g} rad "
                f"until the end of the run{' (' + stop + ')' if stop else ''}"
            )
        for k, v in out.items():
            if k not in notes and _has_missing(v):
                notes[k] = "not measured" if k == "wall_time_s" else "not finite (float64 overflow)"
        return notes

    # ---------------------------------------------------------------- persistence
    def save(self, path) -> Path:
        """Write an ``.npz`` with every array and a JSON ``meta`` record, atomically."""
        arrays = {k: getattr(self, k) for k in ARRAY_FIELDS}
        for k in OPTIONAL_ARRAY_FIELDS:
            if getattr(self, k) is not None:
                arrays[k] = getattr(self, k)
        for k, v in self.internals.items():
            arrays[f"internal_{k}"] = v
        meta = {
            "status": self.status,
            "message": self.message,
            "t_stop": self.t_stop,
            "controller": self.controller,
            "controller_params": self.controller_params,
            "plant": self.plant,
            "scenario_toml": self.scenario_toml,
            "wall_time_s": self.wall_time_s,
            "internals": list(self.internals),
            "meta": self.meta,
        }
        arrays["meta"] = np.array(dumps_strict(meta, indent=None))
        buf = _io.BytesIO()
        np.savez(buf, **arrays)
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path) -> Result:
        """Read a file written by :meth:`save`; anything else raises one ``ValueError`` naming
        the file and what is wrong with it."""
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = loads_strict(str(z["meta"]))
                arrays = {k: z[k] for k in ARRAY_FIELDS}
                arrays.update({k: z[k] for k in OPTIONAL_ARRAY_FIELDS if k in z.files})
                internals = {k: z[f"internal_{k}"] for k in meta.pop("internals")}
            return cls(**arrays, internals=internals, **meta)
        except OSError:
            raise  # a missing or unreadable file: the OS's own message names it
        except Exception as e:  # a truncated zip, a foreign .npz, a missing key, bad metadata
            raise ValueError(
                f"{path}: not a complete tdsmc result file ({type(e).__name__}: {e}); expected "
                "a file written by Result.save"
            ) from None
