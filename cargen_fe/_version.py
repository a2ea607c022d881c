"""The package version (one place; read by the CLI, the writer and provenance)."""

__version__ = "0.1.0"
