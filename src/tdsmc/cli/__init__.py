"""The ``tdsmc`` command line (``tdsmc.cli:app``).

Exit codes: 0 success; 1 a run that failed or diverged (its outputs are still written), or
that could not be written (a full disk); 2 bad input or usage (every problem is printed as one
``error:`` block before any work; no traceback); 130 interrupted (Ctrl-C), with one message.
A reader that closes the pipe early (``tdsmc check f.toml | head -1``) ends the command
quietly, with 141 (128 + SIGPIPE, as ``cat`` would).

One job a module: :mod:`~tdsmc.cli.app` (the app, exit codes, the error block, shared helpers),
:mod:`~tdsmc.cli.run` (simulate, animate, reproduce, bounds), :mod:`~tdsmc.cli.export`
(export, export-c, rt-bench), :mod:`~tdsmc.cli.check`, :mod:`~tdsmc.cli.study` (tune, study).
Importing them registers their commands, in the order ``tdsmc --help`` lists them.
"""

# isort: off
# importing a module registers its commands; this order is the order of `tdsmc --help`
from . import run  # noqa: F401  (simulate, animate, reproduce, bounds)
from . import export  # noqa: F401  (export, export-c, rt-bench)
from . import check  # noqa: F401
from . import study  # noqa: F401  (tune, study)
# isort: on
from .app import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED, app

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_RUN_FAILED", "app"]
