"""The package version, at the bottom of the import graph so any module can stamp its outputs with it."""

__version__ = "0.1.0"
