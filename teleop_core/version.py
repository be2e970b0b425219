"""The package's version, in one place (``teleop_core.__version__``; a recording names it)."""

__version__ = "0.1.0"
