"""The FARA AT2 closed-form plant and reference path as C (``export_c(..., plant=True)``)."""

from __future__ import annotations


def render_plant(inp, prefix: str = "tdsmc_plant") -> dict[str, str]:
    """``{file name: text}`` of ``<prefix>.h`` and ``<prefix>.c`` for ``inp``
    (:class:`~tdsmc.cexport.inputs.ExportInputs` with a ``plant``)."""
    from ..robots.fara_at2 import PARAM_NAMES
    from .templating import _comment_safe, _env, _version, c_literal

    pl = inp.plant
    if pl is None:
        raise ValueError(f"plant: {inp.no_plant_reason}")
    lit = lambda xs: [c_literal(x) for x in xs]  # noqa: E731
    ctx = {
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "guard": f"{prefix.upper()}_H",
        "K": inp.sample_time,
        "pl": pl,
        "version": _version(),
        "scenario_name": _comment_safe(str(inp.scenario.name)),
        "scenario_sha256": inp.scenario_sha256,
        "rp": [(f"RP_{name.upper()}", c_literal(v)) for name, v in zip(PARAM_NAMES, pl.rp,
                                                                       strict=True)],
        "viscous": lit(pl.viscous),
        "coulomb": lit(pl.coulomb),
        "dist": [(str(j), c_literal(a), c_literal(w), c_literal(p)) for j, a, w, p in
                 pl.disturbance],
        "ref_offset": lit(pl.ref_offset),
        "ref_amp": lit(pl.ref_amplitude),
        "ref_omega": lit(pl.ref_omega),
        "ref_phase": lit(pl.ref_phase),
        "q_offset": lit(pl.q_offset),
        "qd0": lit(pl.qd0),
    }
    env = _env()
    out = {}
    for fname, tpl, what in ((f"{prefix}.h", "plant.h.j2", "the simulated plant's interface"),
                             (f"{prefix}.c", "plant.c.j2", "the simulated plant")):  # fmt: skip
        out[fname] = env.get_template(tpl).render(filename=fname, what=what, **ctx)
    return out
