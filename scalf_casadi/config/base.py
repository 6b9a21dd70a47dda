"""The config's building blocks: the error type and the documented, range-checked field."""

from __future__ import annotations

from dataclasses import field
from typing import Any


class ConfigError(ValueError):
    """A configuration value is wrong; the message names the key and what is allowed."""


def spec(default: Any, doc: str, *, ge: float | None = None, gt: float | None = None,
         le: float | None = None, lt: float | None = None, length: int | None = None,
         choices: tuple | None = None) -> Any:
    """Dataclass field with documentation and range checks.

    Args:
        default: default value (tuples for vectors).
        doc: meaning, unit and frame of the value.
        ge, gt, le, lt: bounds applied to the number or to every element of a vector.
        length: required length of a vector.
        choices: allowed values.
    """
    meta = dict(doc=doc, ge=ge, gt=gt, le=le, lt=lt, length=length, choices=choices)
    return field(default=default, metadata=meta)


def section(cls: type) -> Any:
    """Nested config section with its defaults."""
    return field(default_factory=cls)
