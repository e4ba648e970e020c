"""The corpus target of docs/adaptive.md: on every arm of the robot corpus (tests/_corpus.py:
example-robot-data's arms and the MJCF arms of tests/data/mjcf/) where ``ctc`` tracks to 2e-2 rad,
does an extended law with its default settings track to 1e-3 rad?

    python scripts/adaptive_corpus.py [--json out.json]

Each arm is taken as the corpus takes it (``Scenario.for_robot(arm)`` with nothing else, the
corpus's 2 s default task, RMSE over 1-2 s, the compiled plant); ``ctc`` first, then, where its
worst-joint RMSE is <= 2e-2 rad, the proposed law and the four extended ones. Prints one
Markdown row per arm (worst-joint RMSE, or the status of a run that did not complete); an arm
that is refused (load, scenario, pre-flight) is listed with the stage. Needs example-robot-data
for its arms (the MJCF arms are in the repository).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))
# the doc's table, its rule and its laws: one source (scripts/adaptive_doc.py)
from adaptive_doc import ACC_LAWS as LAWS  # noqa: E402
from adaptive_doc import CTC_TOL, corpus_block  # noqa: E402


def measure(arm) -> dict:
    import tdsmc
    from _corpus import DURATION_S, WINDOW_S, _locks
    from tdsmc.controllers import ControllerError
    from tdsmc.robots import RobotError
    from tdsmc.scenario import Scenario, ScenarioError

    out = {"arm": arm.name, "what": arm.what, "runs": {}}
    try:
        locks = _locks(arm.source, arm.keep)
        sc = Scenario.for_robot(arm.source, locked_joints=locks, time__duration_s=DURATION_S,
                                metrics__rmse_window_s=list(WINDOW_S))  # fmt: skip
        for c in ("ctc",) + LAWS:
            r = tdsmc.simulate(sc, c)
            out["runs"][c] = float(max(r.rmse)) if r.ok else r.status
            if c == "ctc" and not (r.ok and max(r.rmse) <= CTC_TOL):
                break
    except (RobotError, ScenarioError, ControllerError) as exc:
        out["refused"] = str(exc).splitlines()[0]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="also write the outcomes as JSON here")
    args = ap.parse_args(argv)
    from _corpus import ARMS

    rows = [measure(a) for a in ARMS]
    print(corpus_block(rows), end="")  # the table docs/adaptive.md shows, and its verdict
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, allow_nan=False, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
