"""Errors that the command line turns into one clear line and an exit code."""

from __future__ import annotations


class ManholescanError(Exception):
    """Base class of the errors manholescan raises on purpose."""


class InputError(ManholescanError):
    """Bad input: an unreadable file, too few points, no road plane. The CLI exits with code 2."""

    def __init__(self, message: str, *, path: object | None = None) -> None:
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class ConfigError(InputError):
    """A configuration file or option that cannot be used."""
