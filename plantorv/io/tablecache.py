"""Per-rig tables kept on disk, so that a new process does not pay for them again.

The undistorted ray of every pixel of a 1920×1080 camera costs ~0.4 s to compute (a fixed-point inversion
of the lens model over two million pixels) and is the same for every frame of that camera (perception's
registration and deprojection, the simulator's ray caster). It is kept in
memory for the process (``functools.lru_cache`` where it is computed) and here, in a small file per table,
named by a hash of everything it depends on: a changed calibration is a new name, never a stale table.

Folder: ``$PLANTORV_TABLE_CACHE``, else ``~/.cache/plantorv/tables``; ``PLANTORV_TABLE_CACHE=off`` keeps
nothing. A table that cannot be read (missing, truncated, another shape) is computed again and rewritten;
one that cannot be written (a read-only home) is only computed. Neither is an error.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from plantorv.logs import get_logger

log = get_logger("io")

ENV = "PLANTORV_TABLE_CACHE"
VERSION = "1"  # bump when the way a table is computed changes


def cache_dir() -> Path | None:
    """Where tables are kept (None: not kept)."""
    env = os.environ.get(ENV, "").strip()
    if env.lower() in ("off", "0", "none"):
        return None
    return Path(env) if env else Path.home() / ".cache" / "plantorv" / "tables"


def table_path(kind: str, key: str) -> Path | None:
    root = cache_dir()
    if root is None:
        return None
    digest = hashlib.sha256(f"{kind}\n{VERSION}\n{key}".encode()).hexdigest()[:32]
    return root / f"{kind}-{digest}.npz"


def cached_arrays(kind: str, key: str, names: tuple[str, ...], shape: tuple[int, ...],
                  compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays ``names`` (each of ``shape``) of table ``kind`` for ``key``: read from disk, else
    computed by ``compute`` and written there."""
    path = table_path(kind, key)
    if path is not None and path.is_file():
        try:
            with np.load(path, allow_pickle=False) as data:
                out = {n: np.array(data[n]) for n in names}
            if all(a.shape == shape for a in out.values()):
                return out
            log.info("table %s has another shape; computing it again", path)
        except (OSError, ValueError, KeyError) as exc:
            log.info("table %s unreadable (%s); computing it again", path, exc)
    out = compute()
    if path is not None:
        _write(path, out)
    return out


def _write(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write atomically (a reader never sees half a file); a failure only costs the next process time."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)  # type: ignore[arg-type]
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        log.info("table %s not kept: %s", path, exc)
