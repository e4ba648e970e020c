"""The package version, in one small module that every layer may import (``tdsmc.__version__``
re-exports it; the installed distribution's metadata says the same, ``pyproject.toml``)."""

__version__ = "0.1.0"
