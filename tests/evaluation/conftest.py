"""Evaluation fixtures: marker images rendered through a known camera at known poses."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.model.camera import CameraIntrinsics


@dataclass(frozen=True)
class PlacedMarker:
    marker_id: int
    R: np.ndarray  # camera ← marker rotation
    t: np.ndarray  # marker centre in the camera frame, metres
    side_m: float = 0.095

    @property
    def depth_mm(self) -> float:
        return float(self.t[2] * 1000.0)

    def corners_3d(self) -> np.ndarray:
        h = self.side_m / 2
        obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=float)
        return obj @ self.R.T + self.t

    def tag_box_center(self, camera: CameraIntrinsics) -> tuple[float, float]:
        px = camera.project(self.corners_3d())
        return (float((px[:, 0].min() + px[:, 0].max()) / 2), float((px[:, 1].min() + px[:, 1].max()) / 2))


def rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def rot_z(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def facing_camera(extra: np.ndarray | None = None) -> np.ndarray:
    """Marker z towards the camera (camera looks along +z), marker y up in the image."""
    base = np.diag([1.0, -1.0, -1.0])
    return base if extra is None else base @ extra


def render_markers(
    camera: CameraIntrinsics, markers: Sequence[PlacedMarker], supersample: int = 4, background: int = 120
) -> np.ndarray:
    """An RGB image of white cards with DICT_6X6_250 markers, rendered at ``supersample``× and area-averaged."""
    s = supersample
    W, H = camera.width * s, camera.height * s  # noqa: N806
    K = np.array([[camera.fx * s, 0, (camera.cx + 0.5) * s - 0.5], [0, camera.fy * s, (camera.cy + 0.5) * s - 0.5], [0, 0, 1]])  # noqa: N806
    img = np.full((H, W), background, np.uint8)
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250)
    n = 320  # marker pixels on the card
    pad = n // 4
    for m in sorted(markers, key=lambda m: -m.t[2]):  # far first
        marker = cv2.aruco.generateImageMarker(dictionary, m.marker_id, n, borderBits=1)
        card = np.full((n + 2 * pad, n + 2 * pad), 255, np.uint8)
        card[pad : pad + n, pad : pad + n] = marker
        a = m.side_m / n
        # card pixel (u, v) → marker-plane (x, y, 1); pixel edges at -0.5 so the marker spans [pad-0.5, pad+n-0.5].
        A = np.array([[a, 0, -a * (pad - 0.5 + n / 2)], [0, -a, a * (pad - 0.5 + n / 2)], [0, 0, 1]])  # noqa: N806
        Hm = K @ np.column_stack([m.R[:, 0], m.R[:, 1], m.t]) @ A  # noqa: N806
        warped = cv2.warpPerspective(card, Hm, (W, H), flags=cv2.INTER_LINEAR, borderValue=0)
        cover = cv2.warpPerspective(np.full_like(card, 255), Hm, (W, H), flags=cv2.INTER_NEAREST, borderValue=0) > 0
        img[cover] = warped[cover]
    small = cv2.resize(img, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    return np.repeat(small[:, :, None], 3, axis=2)


@pytest.fixture
def camera() -> CameraIntrinsics:
    return CameraIntrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=319.5, cy=239.5)


@pytest.fixture
def marker_image() -> Callable[..., np.ndarray]:
    return render_markers


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two noiseless synthetic frames at 768x432 with 6 cm markers (rendered once per session)."""
    from plantorv.cli.app import run

    out = tmp_path_factory.mktemp("evaluation") / "ds"
    code = run(["sim", "render", "--scenes", "2", "--seed", "3", "--out", str(out), "--scale", "0.4",
                "--marker-side", "0.06", "--no-noise"])
    assert code == 0
    return out
