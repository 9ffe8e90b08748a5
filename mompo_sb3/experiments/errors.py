"""The experiment layer's error (its own module, so that every other module can import it one way)."""

from __future__ import annotations


class ConfigError(ValueError):
    """An experiment config that cannot run (raised before any trial starts)."""


__all__ = ["ConfigError"]
