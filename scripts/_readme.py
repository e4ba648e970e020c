"""What the scripts that write README sections share: replace the text between a section's
markers, then write the README or, with ``--check``, only say whether it differs.

A section is ``<!-- KEY:begin ... -->`` (the rest of that line is a comment) up to
``<!-- KEY:end -->``; used by ``readme_numbers.py``, ``readme_studies.py`` and
``fair_comparison.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path


def replace_section(text: str, key: str, body: str) -> str:
    """``text`` with the lines between the markers of ``key`` replaced by ``body`` (which ends
    with a newline)."""
    begin, end = f"<!-- {key}:begin", f"<!-- {key}:end -->"
    a = text.index(begin)
    a = text.index("\n", a) + 1
    b = text.index(end, a)
    return text[:a] + body + text[b:]


def check_or_write(readme: Path, old: str, new: str, check: bool, what: str) -> int:
    """With ``check``: 1 (and a message naming ``what``) if ``new`` differs from ``old``, else 0.
    Without: write ``new`` to ``readme`` when it differs; 0."""
    if check:
        if new != old:
            print(f"{readme.name} differs from {what}", file=sys.stderr)
            return 1
        return 0
    if new != old:
        readme.write_text(new)
        print(f"{readme} updated")
    return 0


def wrap_words(text: str, width: int = 96) -> list[str]:
    """``text`` broken at spaces into lines of at most ``width`` characters (a word longer than
    that stands on its own line); never breaks inside a word or a Markdown link."""
    lines, cur = [], ""
    for w in text.split(" "):
        if cur and len(cur) + 1 + len(w) > width:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(cur)
    return lines
