"""The package's version: defined here only (pyproject.toml reads it, ``phs_blocks.__version__`` is it)."""

__version__ = "0.1.0"
