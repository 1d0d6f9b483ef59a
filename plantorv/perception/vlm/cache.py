"""Content-hash disk cache of parsed VLM answers, so a rerun does not pay twice.

Key: SHA-256 over a canonical JSON of (cache format, provider, model, prompt, SHA-256 of every image's
bytes, labels, any extra request knobs). The endpoint URL and the API key are never part of the key
or the value: the same question to the same model has the same answer wherever it is served, and a
cache directory can be shared without leaking credentials.

Value: one small JSON file per answer, ``<dir>/<key[:2]>/<key>.json``, written atomically (temp file +
rename) the moment the answer arrives, so a crash mid-batch loses nothing already answered and never
leaves a half-written entry. An unreadable entry counts as a miss.

Directory: ``BackendOptions.cache_dir``, else ``$PLANTORV_CACHE_DIR``, else ``~/.cache/plantorv/vlm``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from plantorv.io.atomic import write_text_atomic
from plantorv.logs import get_logger

log = get_logger("perception")

CACHE_FORMAT = "plantorv.vlm-cache/1"


def default_cache_dir(explicit: Path | None = None) -> Path:
    if explicit is not None:
        return Path(explicit)
    env = os.environ.get("PLANTORV_CACHE_DIR")
    if env:
        return Path(env)
    return Path.home() / ".cache" / "plantorv" / "vlm"


def cache_key(
    *,
    provider: str,
    model: str,
    prompt: str,
    images: Sequence[bytes],
    labels: Sequence[str] | None,
    extra: dict[str, Any] | None = None,
) -> str:
    doc = {
        "format": CACHE_FORMAT,
        "provider": provider,
        "model": model,
        "prompt": prompt,
        "images": [hashlib.sha256(b).hexdigest() for b in images],
        "labels": list(labels) if labels is not None else None,
        "extra": extra or {},
    }
    canonical = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


class AnswerCache:
    """Parsed answers by key; ``enabled=False`` turns it into a no-op."""

    def __init__(self, directory: Path, *, enabled: bool = True) -> None:
        self.directory = Path(directory)
        self.enabled = enabled
        self.hits = 0
        self.misses = 0

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> Any | None:
        if not self.enabled:
            return None
        path = self._path(key)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            self.misses += 1
            return None
        except (OSError, ValueError) as exc:
            log.warning(f"VLM cache entry {path} is unreadable ({exc}); asking again")
            self.misses += 1
            return None
        if not isinstance(doc, dict) or doc.get("format") != CACHE_FORMAT or "answer" not in doc:
            self.misses += 1
            return None
        self.hits += 1
        return doc["answer"]

    def put(self, key: str, answer: Any, *, provider: str, model: str) -> None:
        if not self.enabled:
            return
        doc = {"format": CACHE_FORMAT, "provider": provider, "model": model, "answer": answer}
        try:
            write_text_atomic(self._path(key), json.dumps(doc, ensure_ascii=False, sort_keys=True))
        except OSError as exc:  # a read-only cache must not fail the run
            log.warning(f"VLM cache {self.directory} is not writable ({exc}); answer not cached")
