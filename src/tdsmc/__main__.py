"""``python -m tdsmc``: the same command line as the ``tdsmc`` script."""

from tdsmc.cli import app

app(prog_name="tdsmc")
