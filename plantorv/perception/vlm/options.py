"""Backends accept ``BackendOptions`` as one argument or as its fields as keyword arguments."""

from __future__ import annotations

import dataclasses
from typing import Any

from plantorv.errors import ConfigError
from plantorv.perception.base import BackendOptions

_FIELDS = frozenset(f.name for f in dataclasses.fields(BackendOptions))


def options_from(options: BackendOptions | None, fields: dict[str, Any], backend: str) -> BackendOptions:
    """``options`` updated with ``fields``; an unknown field is a one-line error naming the backend."""
    unknown = sorted(set(fields) - _FIELDS)
    if unknown:
        raise ConfigError(f"{backend}: unknown option(s) {', '.join(unknown)}; known: {', '.join(sorted(_FIELDS))}")
    base = options if options is not None else BackendOptions()
    return dataclasses.replace(base, **fields) if fields else base


def extra_float(options: BackendOptions, key: str, default: float, backend: str) -> float:
    if key not in options.extra:
        return default
    try:
        return float(options.extra[key])
    except ValueError:
        raise ConfigError(f"{backend}: option {key} must be a number, got {options.extra[key]!r}") from None


def extra_int(options: BackendOptions, key: str, default: int, backend: str) -> int:
    value = extra_float(options, key, float(default), backend)
    if value != int(value):
        raise ConfigError(f"{backend}: option {key} must be a whole number, got {options.extra[key]!r}")
    return int(value)
