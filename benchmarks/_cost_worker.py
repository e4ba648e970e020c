"""One process of ``bench_controller_cost.py --baseline-tree``: the replayed cost per sample of
the named controllers, with the tdsmc of a given source tree.

    python benchmarks/_cost_worker.py SRC LAWS ROUNDS

``SRC`` is a tdsmc source folder (``<checkout>/src``) put first on ``sys.path``; ``LAWS`` a
comma-separated list of registered controllers (those the tree does not have are skipped);
``ROUNDS`` the replays per law. Prints one line of JSON: per robot of
``bench_adaptive.accuracy_cases`` (ideal sensing), per law, the best seconds per sample, whether
the replay equalled the run bit for bit, and the run's worst-joint RMSE (which identifies the
law's behaviour in that tree). Uses only what the harness of ``_replay.py`` needs
(``tdsmc.sim.inputs.prepare``, ``tdsmc.sim.loop.control_sample_into_for``,
``tdsmc.resolve.controller_for``), so an older tree runs too.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main() -> None:
    src, laws, rounds = sys.argv[1], sys.argv[2].split(","), int(sys.argv[3])
    sys.path.insert(0, str(Path(src).resolve()))
    sys.path.insert(1, str(Path(__file__).resolve().parent))
    import numpy as np

    import tdsmc
    from _replay import Replay
    from bench_adaptive import accuracy_cases
    from tdsmc.controllers import REGISTRY
    from tdsmc.resolve import controller_for

    out: dict = {"tdsmc": str(Path(tdsmc.__file__).resolve().parent)}
    for robot, tag, sc in accuracy_cases():
        if tag != "ideal":
            continue
        replays = {}
        for name in (n for n in laws if n in REGISTRY):
            c = controller_for(sc, name)
            r = tdsmc.simulate(sc, c)
            if r.ok:
                replays[name] = (Replay(sc, c, r), float(np.max(r.rmse)))
                replays[name][0].run()  # compiles
        times: dict = {name: [] for name in replays}
        for _ in range(rounds):
            for name, (rp, _rmse) in replays.items():
                times[name].append(rp.run())
        out[robot] = {name: {"best_s": float(min(times[name])), "equal": rp.equal,
                             "rmse_worst": rmse}
                      for name, (rp, rmse) in replays.items()}  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
