"""Measure the robot corpus (tests/_corpus.py) and write its table into docs/robots.md.

    python scripts/robots_corpus.py            # measures every arm, rewrites the table
    python scripts/robots_corpus.py --print    # prints it instead

Every serial arm of example-robot-data (install the test extra), the arms of its larger robots
(the other joints locked) and the MJCF arms of tests/data/mjcf, each as a user takes it:
``Scenario.for_robot(file or name)`` on a 2 s default task, ``ctc`` and ``proposed`` on both
plants. tests/test_corpus.py measures the same and fails when the table differs.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import _corpus  # noqa: E402

DOC = ROOT / "docs" / "robots.md"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--print", action="store_true", help="print the table, do not write it")
    args = ap.parse_args()
    outcomes = []
    for arm in _corpus.ARMS:
        o = _corpus.measure(arm)
        print(f"{arm.name}: {o.status}", file=sys.stderr)
        outcomes.append(o)
    table = "\n".join(_corpus.table_lines(outcomes)) + "\n"
    if args.print:
        print(table)
        return 0
    text = DOC.read_text(encoding="utf-8")
    new, n = re.subn(r"(<!-- corpus:begin -->\n).*?(<!-- corpus:end -->)",
                     lambda m: m.group(1) + table + m.group(2), text, flags=re.S)  # fmt: skip
    if n != 1:
        print("docs/robots.md: no <!-- corpus:begin --> ... <!-- corpus:end --> markers",
              file=sys.stderr)  # fmt: skip
        return 1
    DOC.write_text(new, encoding="utf-8")
    print(f"wrote the corpus table of {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
