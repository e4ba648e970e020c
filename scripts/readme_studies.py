"""Write the README's "What the paper does not tell you" section from the shipped studies' stores.

    python scripts/readme_studies.py [--dir build/studies] [--run] [--check]

The studies are ``studies/sampling.toml`` (the sampling period K), ``studies/model_error.toml``
(payload and link masses of the true plant) and ``studies/sensors.toml`` (encoder, noise,
delay). Their stores are ``DIR/<name>/study.db`` (``--run`` runs, or resumes, each study
first: ``tdsmc study run studies/<name>.toml --out DIR/<name>``). Every number written comes
from those rows: per controller, the median over the completed runs of each run's worst-joint
RMSE (and its time in saturation), per value (or range) of the study's main factor.

Each study's text replaces what is between its ``<!-- studies-<name>:begin -->`` /
``<!-- studies-<name>:end -->`` markers in README.md; a study without a complete store is left
as it is (and said so). ``--check`` writes nothing and exits 1 when README.md differs from what
the stores give.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
STUDIES = ("sampling", "model_error", "sensors")
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

from _readme import check_or_write, replace_section  # noqa: E402

from tdsmc.report.study import LABELS, load_study_data  # noqa: E402


def _e(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.1e}"


def _pct(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{100 * x:.0f} %"


def _median(data, sel, metric="rmse") -> float:
    v = data.summary[metric][sel & data.ok]
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else float("nan")


def _failed(data, sel) -> float:
    done = sel & data.done
    return float((done & ~data.ok).sum() / done.sum()) if done.sum() else float("nan")


def _table(data, factor: str, groups, label) -> tuple[list[str], dict]:
    """Rows ``| label | median RMSE per controller |`` for each group (a boolean mask over the
    runs), and the medians ``{controller: [per group]}``."""
    cs = data.controllers
    lines = [f"| {label} | " + " | ".join(LABELS.get(c, c) for c in cs) + " |",
             "|---|" + "---:|" * len(cs)]  # fmt: skip
    med = {c: [] for c in cs}
    for name, mask in groups:
        cells = []
        for c in cs:
            sel = mask & (data.controller == c)
            m = _median(data, sel)
            med[c].append(m)
            f = _failed(data, sel)
            cells.append(_e(m) + (f" ({_pct(f)} failed)" if np.isfinite(f) and f > 0 else ""))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines, med


def render_sampling(data) -> str:
    f = "time.sample_time_s"
    x = data.factors[f]
    values = sorted(set(x[np.isfinite(x)].tolist()))
    groups = [(f"{1e3 * v:g} ms", x == v) for v in values]
    lines, med = _table(data, f, groups, "K")
    p = med.get("proposed", [])
    k1 = values.index(0.001) if 0.001 in values else 0
    text = [
        f"**Sampling period** (`studies/sampling.toml`: {data.n_runs} runs, K from "
        f"{1e3 * values[0]:g} to {1e3 * values[-1]:g} ms, the paper's gains at every K, the "
        "plant integrated at K/10). Median over the completed runs of each run's worst-joint "
        "RMSE (rad):",
        "",
        *lines,
        "",
    ]
    if p:
        ratio = p[-1] / p[0] if p[0] > 0 else float("nan")
        others = [c for c in data.controllers if c != "proposed"]
        best_other_1ms = min(med[c][k1] for c in others) if others else float("nan")
        sel10 = (x == values[-1]) & (data.controller == "proposed")
        worse = [LABELS.get(c, c) for c in others if med[c][-1] < p[-1]]
        grows = ratio > 10
        text.append(
            (f"The proposed law's accuracy follows K, its TDE delay: its median RMSE grows by a "
             f"factor of {ratio:.1g} from {1e3 * values[0]:g} to {1e3 * values[-1]:g} ms "
             if grows else
             f"The proposed law's median RMSE changes by a factor of {ratio:.2g} from "
             f"{1e3 * values[0]:g} to {1e3 * values[-1]:g} ms ")
            + f"({_e(p[0])} to {_e(p[-1])} rad); at the paper's 1 ms it is {_e(p[k1])} rad "
            f"against {_e(best_other_1ms)} for the best baseline. At {1e3 * values[-1]:g} ms "
            + (f"it is worse than {', '.join(worse)}, and " if worse else "")
            + f"its median time in saturation is "
            f"{_pct(_median(data, sel10, 'saturation_share'))} (worst joint)."
        )  # fmt: skip
    return "\n".join(text).rstrip() + "\n"


def render_model_error(data) -> str:
    pay = data.factors["uncertainty.payload_kg"]
    scale = data.factors["uncertainty.link_mass_scale"]
    hi = float(np.nanmax(pay))
    edges = np.linspace(0.0, hi, 5)
    edges[-1] = np.inf
    groups = [(f"{edges[k]:.1f}-{min(edges[k + 1], hi):.1f} kg",
               (pay >= edges[k]) & (pay < edges[k + 1])) for k in range(4)]  # fmt: skip
    lines, med = _table(data, "uncertainty.payload_kg", groups, "payload")
    groups2 = [("links lighter (scale < 1)", scale < 1.0), ("links heavier (scale > 1)", scale >= 1.0)]
    lines2, med2 = _table(data, "uncertainty.link_mass_scale", groups2, "link masses")
    text = [
        f"**Model error** (`studies/model_error.toml`: {data.n_runs} runs on the FARA AT2, a "
        f"payload of 0 to {hi:.1f} kg at the flange and every link's mass scaled by "
        f"{np.nanmin(scale):.2f} to {np.nanmax(scale):.2f}; the baselines keep the paper's "
        "nominal model, the proposed law its constant J̄). Median worst-joint RMSE (rad):",
        "",
        *lines,
        "",
        *lines2,
        "",
    ]
    if "proposed" in med:
        p = med["proposed"]
        others = [c for c in data.controllers if c != "proposed"]
        spread = {c: (max(med[c]) / min(med[c]) if min(med[c]) > 0 else float("nan"))
                  for c in data.controllers}  # fmt: skip
        sp = spread["proposed"]
        text.append(
            ("The model-free law hardly notices: " if sp < 2 else "The model-free law: ")
            + f"its median RMSE varies by a factor of {sp:.2g} across the payload ranges "
            f"({_e(min(p))} to {_e(max(p))} rad); the model-based baselines' by "
            + ", ".join(f"{spread[c]:.2g} ({LABELS.get(c, c)})" for c in others)
            + "; with heavier than modelled links their median RMSE is "
            + ", ".join(f"{_e(med2[c][1])} ({LABELS.get(c, c)})" for c in others)
            + f" rad, against {_e(med2['proposed'][1])} for the proposed law."
        )
    return "\n".join(text).rstrip() + "\n"


def render_sensors(data) -> str:
    """Three slices of the full grid, each factor with the others held fixed: the encoder's
    resolution (no delay, no noise), the measurement delay (finest encoder, no noise) and the
    position noise (finest encoder, no delay)."""
    enc = data.factors["sensors.encoder_counts_per_rev"]
    dly = data.factors["sensors.delay_samples"]
    noi = data.factors["sensors.position_noise_std_rad"]
    counts = sorted(set(enc[np.isfinite(enc)].tolist()))
    delays = sorted(set(dly[np.isfinite(dly)].tolist()))
    noises = sorted(set(noi[np.isfinite(noi)].tolist()))
    finest, exact_t, clean = counts[-1], delays[0], noises[0]
    g_enc = [(f"2^{int(round(np.log2(v)))}", (enc == v) & (dly == exact_t) & (noi == clean))
             for v in counts]  # fmt: skip
    g_dly = [(f"{int(v)} sample{'s' if v != 1 else ''}", (enc == finest) & (dly == v) & (noi == clean))
             for v in delays]  # fmt: skip
    g_noi = [(f"{v:g} rad", (enc == finest) & (dly == exact_t) & (noi == v)) for v in noises]
    lines_e, med_e = _table(data, "sensors.encoder_counts_per_rev", g_enc, "encoder counts/rev")
    lines_d, med_d = _table(data, "sensors.delay_samples", g_dly, "delay")
    lines_n, med_n = _table(data, "sensors.position_noise_std_rad", g_noi, "position noise")
    fin = f"2^{int(round(np.log2(finest)))}"
    text = [
        f"**Sensing** (`studies/sensors.toml`: {data.n_runs} runs at 1 ms, a full grid of a "
        f"quantising encoder of 2^12 to {fin} counts per revolution, a measurement delay of "
        f"{int(delays[0])} to {int(delays[-1])} samples and white position noise of "
        + " or ".join(f"{v:g}" for v in noises)
        + " rad; velocity from finite differences of the measured position, as drives compute "
        "it). Median worst-joint RMSE (rad), each factor with the others held fixed. Encoder "
        "resolution, no delay, no noise:",
        "",
        *lines_e,
        "",
        f"Measurement delay, {fin} counts, no noise:",
        "",
        *lines_d,
        "",
        f"Position noise, {fin} counts, no delay:",
        "",
        *lines_n,
        "",
    ]
    if "proposed" in med_e:
        others = [c for c in data.controllers if c != "proposed"]
        pe, pd, pn = med_e["proposed"], med_d["proposed"], med_n["proposed"]

        def best_other(med, k):
            vals = [(med[c][k], LABELS.get(c, c)) for c in others if np.isfinite(med[c][k])]
            return min(vals) if vals else (float("nan"), "none")

        b_coarse, b_fine = best_other(med_e, 0), best_other(med_e, -1)
        b_delay = best_other(med_d, -1)
        wins_coarse = pe[0] < b_coarse[0]
        text.append(
            f"With no delay and no noise the proposed law's median RMSE follows the encoder's "
            f"resolution, from {_e(pe[0])} rad at 2^12 counts to {_e(pe[-1])} rad at {fin} (exact "
            f"measurements, as in the paper, give about 1e-8); at 2^12 counts it is "
            + ("below" if wins_coarse else "above")
            + f" the best baseline's ({b_coarse[1]}, {_e(b_coarse[0])}), at {fin} "
            + ("below" if pe[-1] < b_fine[0] else "above")
            + f" it ({b_fine[1]}, {_e(b_fine[0])}). A measurement delay moves the floor more than "
            f"the encoder does once it is fine: with {int(delays[-1])} samples of delay its "
            f"median RMSE is {_e(pd[-1])} rad ({pd[-1] / pd[0]:.2g}x the undelayed run), "
            + ("below" if pd[-1] < b_delay[0] else "above")
            + f" the best baseline's {_e(b_delay[0])} ({b_delay[1]}); its TDE reads the "
            f"acceleration from the last samples, which a delay makes stale. White position noise "
            f"of {noises[-1]:g} rad gives {_e(pn[-1])} rad ({pn[-1] / pn[0]:.2g}x the noise-free run)."
        )  # fmt: skip
    return "\n".join(text).rstrip() + "\n"


RENDER = {"sampling": render_sampling, "model_error": render_model_error, "sensors": render_sensors}


def replace(text: str, name: str, body: str) -> str:
    return replace_section(text, f"studies-{name}", body)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", type=Path, default=ROOT / "build" / "studies")
    ap.add_argument("--readme", type=Path, default=README)
    ap.add_argument("--run", action="store_true", help="run (or resume) each study first")
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md differs")
    args = ap.parse_args(argv)
    text = args.readme.read_text()
    new = text
    for name in STUDIES:
        store = args.dir / name
        if args.run and not args.check:
            cmd = [sys.executable, "-m", "tdsmc", "study", "run", str(ROOT / "studies" / f"{name}.toml"),
                   "--out", str(store), "-q"]  # fmt: skip
            r = subprocess.run(cmd, env={**__import__("os").environ,
                                         "PYTHONPATH": str(ROOT / "src")})  # fmt: skip
            if r.returncode == 2:
                print(f"{name}: the study could not start (see above): left as it is",
                      file=sys.stderr)  # fmt: skip
                continue
        if not (store / "study.db").is_file():
            print(f"{name}: no store in {store}: left as it is", file=sys.stderr)
            continue
        data = load_study_data(store)
        if not data.done.all():
            print(f"{name}: {int((~data.done).sum())} runs without a result in {store}: left as "
                  "it is (run the study to the end)", file=sys.stderr)  # fmt: skip
            continue
        new = replace(new, name, RENDER[name](data))
    return check_or_write(args.readme, text, new, args.check, "the studies' stores")


if __name__ == "__main__":
    sys.exit(main())
