"""The campaign's errors: a spec the user can fix, a results directory that does not fit."""

from __future__ import annotations

from tdc_control.params import ConfigError


class SpecError(ConfigError):
    """A campaign spec refused before any run starts: one line naming the file, the key
    (``grid.m_bar``, ``random.payload.uniform``) and the value."""

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path, self.key = path, key
        super().__init__(f'{path}: {key}: {message}')


class ResultsError(ConfigError):
    """A results directory the command cannot use (not a campaign's, no such run)."""
