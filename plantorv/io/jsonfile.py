"""Read a JSON file with one-line errors that name the file (missing, unreadable, not JSON)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from plantorv.errors import InputError


def read_json(path: str | Path, *, what: str, missing: str | None = None,
              error: type[InputError] = InputError) -> Any:
    """The parsed content of ``path``; ``what`` names the kind of file in messages ("scene file"),
    ``missing`` replaces the default "<what> not found" message."""
    p = Path(path)
    if not p.is_file():
        raise error(missing or f"{what} not found", source=path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what}: {exc}", source=path) from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})", source=path) from exc
