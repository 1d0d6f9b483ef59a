"""Turn a pydantic ValidationError into a one-line InputError that names the file and the field."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from plantorv.errors import InputError


def field_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def from_validation(
    exc: ValidationError, source: str | Path, error_cls: type[InputError] = InputError, prefix: str = ""
) -> InputError:
    first = exc.errors()[0]
    loc = field_path(tuple(first.get("loc", ())))
    msg = str(first.get("msg", "invalid value")).removeprefix("Value error, ")
    if first.get("type") == "missing":
        msg = "required field is missing"
    extra = exc.error_count() - 1
    if extra > 0:
        msg += f" (and {extra} more problem{'s' if extra > 1 else ''})"
    field = f"{prefix}{'.' if prefix and loc else ''}{loc}" or None
    return error_cls(msg, source=source, field=field)
