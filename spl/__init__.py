"""Shared package: field geometry, bus conventions, typed records and the `spl` command."""

__version__ = "0.1.0"
