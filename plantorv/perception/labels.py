"""Closed label lists: one label per line; blank lines and ``#`` comments are ignored."""

from __future__ import annotations

from pathlib import Path

from plantorv.errors import InputError


def read_labels(path: str | Path) -> list[str]:
    p = Path(path)
    if not p.is_file():
        raise InputError("label file not found", source=path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read label file: {exc}", source=path) from exc
    labels: list[str] = []
    for line in text.splitlines():
        stripped = line.split("#", 1)[0].strip()
        if stripped and stripped not in labels:
            labels.append(stripped)
    if not labels:
        raise InputError("label file is empty; give one label per line", source=path)
    return labels
