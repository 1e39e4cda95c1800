"""Typed errors raised by library code; only the CLI turns them into messages and exit codes."""

from __future__ import annotations


class SurveyorError(Exception):
    """Base class of every error surveyor raises on purpose."""


class InputError(SurveyorError):
    """A file or record cannot be read. Carries where, so the CLI can print one line."""

    def __init__(self, path: str, what: str, record: int | str | None = None) -> None:
        self.path = str(path)
        self.record = record
        self.what = what
        where = f"{self.path}" if record is None else f"{self.path}: record {record}"
        super().__init__(f"{where}: {what}")


class ConfigError(SurveyorError):
    """A configuration value or override is invalid."""


class TransformError(SurveyorError):
    """A transform lookup cannot be answered (unknown frame, no path, time out of range)."""


class MissingDependencyError(SurveyorError):
    """An optional package a component needs is not installed (named, with how to get it)."""
