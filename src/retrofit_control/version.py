"""The package version (one place; the CLI and the report writers read it here)."""

__version__ = "0.1.0"
