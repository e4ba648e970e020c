"""tdsmc: time-delay nonsingular fast terminal sliding mode control for robot manipulators."""

__version__ = "0.1.0"
