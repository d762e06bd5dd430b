"""The package version (single source)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
