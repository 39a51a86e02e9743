"""The client's version (kept with the project's)."""

__version__ = "0.1.0"
