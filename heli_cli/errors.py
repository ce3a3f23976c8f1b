"""The error every bad input becomes: a message naming the key and what is allowed.

The CLI prints it as one line and exits with code 2. Light on purpose (no
imports): the commands that only parse arguments import it too.
"""

from __future__ import annotations


class KeyedError(ValueError):
    """A bad value; ``key`` is the config key, option or field it belongs to."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


class ConfigError(KeyedError):
    """A config value out of its allowed range; ``key`` is its dotted path."""
