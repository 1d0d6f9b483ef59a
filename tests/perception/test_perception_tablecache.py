"""Per-rig tables on disk (io.tablecache): computed once, read by a new process, never stale,
and never an error when the folder is unusable."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plantorv.io import tablecache
from plantorv.model.camera import CameraIntrinsics
from plantorv.perception import registration
from plantorv.sim.rig import default_rig


def _camera(k1: float = 0.05) -> CameraIntrinsics:
    cam = default_rig(0.1).depth
    return cam.model_copy(update={"k1": k1}) if "k1" in type(cam).model_fields else cam


def _fresh(monkeypatch: pytest.MonkeyPatch, folder: str) -> None:
    monkeypatch.setenv(tablecache.ENV, folder)
    registration.ray_grid.cache_clear()  # a new process: nothing in memory


def test_ray_grids_are_read_back_by_a_new_process_and_keyed_by_the_calibration(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _fresh(monkeypatch, str(tmp_path))
    cam = _camera()
    first = registration.ray_grid(cam)
    files = sorted(tmp_path.glob("raygrid-*.npz"))
    assert len(files) == 1
    _fresh(monkeypatch, str(tmp_path))

    def no_compute(*_: object) -> np.ndarray:
        raise AssertionError("recomputed although the table is on disk")

    monkeypatch.setattr(CameraIntrinsics, "pixel_to_normalized", no_compute)
    again = registration.ray_grid(cam)
    for a, b in ((first.x, again.x), (first.y, again.y), (first.dx, again.dx), (first.dy, again.dy)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7, equal_nan=True)
    monkeypatch.undo()
    _fresh(monkeypatch, str(tmp_path))
    other = cam.model_copy(update={"fx": cam.fx * 1.01})
    registration.ray_grid(other)  # another calibration: another table, not the first one read back
    assert len(list(tmp_path.glob("raygrid-*.npz"))) == 2


def test_a_damaged_table_is_computed_again_and_an_unusable_folder_is_no_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _fresh(monkeypatch, str(tmp_path))
    cam = _camera()
    good = registration.ray_grid(cam)
    (path,) = tmp_path.glob("raygrid-*.npz")
    path.write_bytes(b"not a table")
    _fresh(monkeypatch, str(tmp_path))
    np.testing.assert_allclose(registration.ray_grid(cam).x, good.x, atol=1e-7, equal_nan=True)
    assert path.stat().st_size > 100  # rewritten
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _fresh(monkeypatch, str(blocker / "sub"))  # a folder that cannot be made
    np.testing.assert_allclose(registration.ray_grid(cam).x, good.x, atol=1e-7, equal_nan=True)
    _fresh(monkeypatch, "off")
    assert tablecache.cache_dir() is None
    np.testing.assert_allclose(registration.ray_grid(cam).x, good.x, atol=1e-7, equal_nan=True)
    registration.ray_grid.cache_clear()
