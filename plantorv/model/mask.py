"""Object masks as compact run-length encodings.

Runs are counted over the mask in row-major order, starting with a run of zeros (possibly empty),
then alternating ones and zeros. JSON: ``{"size": [height, width], "counts": [...]}``.
"""

from __future__ import annotations

import numpy as np
from pydantic import model_validator

from plantorv.model.base import Frozen


class RLEMask(Frozen):
    size: tuple[int, int]  # (height, width)
    counts: tuple[int, ...]

    @model_validator(mode="after")
    def _consistent(self) -> RLEMask:
        h, w = self.size
        if h <= 0 or w <= 0:
            raise ValueError(f"mask size must be positive, got {self.size}")
        if any(c < 0 for c in self.counts):
            raise ValueError("mask run lengths must be non-negative")
        if sum(self.counts) != h * w:
            raise ValueError(f"mask runs add up to {sum(self.counts)} pixels, expected {h}x{w}={h * w}")
        return self

    @classmethod
    def encode(cls, mask: np.ndarray) -> RLEMask:
        """Encode a 2-D boolean (or 0/1) array."""
        m = np.asarray(mask)
        if m.ndim != 2:
            raise ValueError(f"a mask must be 2-D, got shape {m.shape}")
        flat = m.ravel().astype(bool)
        # Positions where the value changes, bracketed by start and end, give the run lengths directly.
        change = np.flatnonzero(flat[1:] != flat[:-1]) + 1
        edges = np.concatenate(([0], change, [flat.size]))
        runs = np.diff(edges).tolist()
        if flat.size and flat[0]:
            runs = [0, *runs]
        return cls(size=(int(m.shape[0]), int(m.shape[1])), counts=tuple(int(r) for r in runs))

    def decode(self) -> np.ndarray:
        """The mask as a (height, width) bool array."""
        h, w = self.size
        values = np.zeros(len(self.counts), dtype=bool)
        values[1::2] = True
        return np.repeat(values, self.counts).reshape(h, w)

    @property
    def area(self) -> int:
        return int(sum(self.counts[1::2]))

    def bbox(self) -> tuple[int, int, int, int] | None:
        """[x, y, w, h] of the set pixels, or None when empty."""
        m = self.decode()
        ys, xs = np.nonzero(m)
        if xs.size == 0:
            return None
        return (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))
