"""ArUco reference extraction: marker-augmented image → :class:`FrameReference`.

Markers are found with OpenCV's ``ArucoDetector`` and each is posed by ``solvePnP`` with
``SOLVEPNP_IPPE_SQUARE`` on a square of the configured side centred on the marker origin, so the pose is
that of the marker centre. The world frame is the pose of the world marker; ``T_world_object =
inv(T_camera_world) · T_camera_tag`` (the paper's object↔tag offset is the identity). As in the paper the
reference pixel is the centre of the box around the four detected corners and the reference depth is the
axial Z of the marker centre in millimetres; the projected marker centre is stored beside it.

Unlike the reference implementation this never opens a window, names its output by frame id, and reports
unknown or repeated marker ids in the frame's notes instead of silently dropping them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plantorv.errors import ReferenceFileError
from plantorv.evaluation.edges import refine_corners
from plantorv.evaluation.markers import MarkerConfig
from plantorv.evaluation.reference import FrameReference, ReferenceObject, RobotReference
from plantorv.logs import get_logger
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.scene import ImageSize
from plantorv.model.transform import Transform

log = get_logger("evaluation")


@dataclass(frozen=True, slots=True)
class MarkerDetection:
    marker_id: int
    corners: np.ndarray  # (4, 2) float64 pixels, OpenCV order: marker's top-left, top-right, bottom-right, bottom-left


@dataclass(frozen=True, slots=True)
class MarkerPose:
    T_camera_tag: Transform  # noqa: N815
    center_px: tuple[float, float]
    reprojection_px: float


def _refinement_flag(name: str) -> int:
    import cv2

    return {
        "none": cv2.aruco.CORNER_REFINE_NONE,
        "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
        "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
        "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
        "edges": cv2.aruco.CORNER_REFINE_SUBPIX,  # then refined from the outer edges
    }[name]


class MarkerDetector:
    """Holds one ``cv2.aruco.ArucoDetector`` for a marker map (cheap to build, reused across frames)."""

    def __init__(self, config: MarkerConfig) -> None:
        import cv2

        self.config = config
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = _refinement_flag(config.corner_refinement)
        dictionary = cv2.aruco.getPredefinedDictionary(config.dictionary_id())
        self._modules = int(dictionary.markerSize) + 2  # data bits plus the one-bit black border
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)

    def detect(self, image: np.ndarray) -> list[MarkerDetection]:
        """Markers in an RGB (H, W, 3) or grey (H, W) uint8 image, sorted by id."""
        import cv2

        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _rejected = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        out = [
            MarkerDetection(int(i), np.asarray(c, dtype=np.float64).reshape(4, 2))
            for c, i in zip(corners, np.asarray(ids).ravel(), strict=True)
        ]
        if self.config.corner_refinement == "edges":
            modules = self._modules
            out = [MarkerDetection(d.marker_id, refine_corners(gray, d.corners, modules)) for d in out]
        return sorted(out, key=lambda d: d.marker_id)


def square_object_points(side_m: float) -> np.ndarray:
    """The 4 marker corners in the marker frame, in the order ``SOLVEPNP_IPPE_SQUARE`` requires."""
    h = side_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]], dtype=np.float64)


def pose_marker(corners: np.ndarray, camera: CameraIntrinsics, side_m: float) -> MarkerPose:
    """Pose of the marker centre in the camera frame from its 4 corner pixels."""
    import cv2

    obj = square_object_points(side_m)
    img = np.asarray(corners, dtype=np.float64).reshape(4, 1, 2)
    K, dist = camera.K(), camera.dist_coeffs()  # noqa: N806
    # OpenCV 5.1's IPPE_SQUARE returns NaN for an exactly mirror-symmetric quad (a marker tilted about one
    # image axis through the optical centre, common in rendered images); general IPPE solves the same
    # planar problem there, and the iterative solver is the last resort.
    for flag in (cv2.SOLVEPNP_IPPE_SQUARE, cv2.SOLVEPNP_IPPE, cv2.SOLVEPNP_ITERATIVE):
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=flag)
        if ok and np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec)):
            break
        log.debug("solvePnP flag %d gave no finite pose; trying the next method", flag)
    else:
        raise ReferenceFileError("solvePnP found no finite pose for a marker")
    rot, _ = cv2.Rodrigues(rvec)
    proj, _ = cv2.projectPoints(np.vstack([np.zeros((1, 3)), obj]), rvec, tvec, K, dist)
    proj = proj.reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum((proj[1:] - img.reshape(4, 2)) ** 2, axis=1))))
    return MarkerPose(
        T_camera_tag=Transform.from_rt(rot, tvec.reshape(3)),
        center_px=(float(proj[0, 0]), float(proj[0, 1])),
        reprojection_px=rms,
    )


def tag_box(corners: np.ndarray) -> tuple[float, float, float, float]:
    """[x_min, y_min, w, h] of the corner pixels (the paper's ``bbox_from_tag_px``)."""
    c = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    x0, y0 = c.min(axis=0)
    x1, y1 = c.max(axis=0)
    return (float(x0), float(y0), float(x1 - x0), float(y1 - y0))


def _inverse(t: Transform) -> Transform:
    r = t.R
    return Transform.from_rt(r.T, -r.T @ np.asarray(t.translation_m))


def _compose(a: Transform, b: Transform) -> Transform:
    ra, rb = a.R, b.R
    return Transform.from_rt(ra @ rb, ra @ np.asarray(b.translation_m) + np.asarray(a.translation_m))


def extract_reference(
    image: np.ndarray,
    camera: CameraIntrinsics,
    config: MarkerConfig,
    frame_id: int,
    image_name: str = "",
    detector: MarkerDetector | None = None,
) -> FrameReference:
    """Detect and pose every marker of one marker image; raise when the frame cannot be a reference."""
    h, w = image.shape[:2]
    source = image_name or f"frame {frame_id}"
    if (w, h) != (camera.width, camera.height):
        raise ReferenceFileError(
            f"marker image is {w}x{h} but the camera is {camera.width}x{camera.height}; "
            "give the rig (or the marker map's camera) the marker image was taken with",
            source=source,
        )
    det = detector or MarkerDetector(config)
    detections = det.detect(image)
    notes: list[str] = []
    counts: dict[int, int] = {}
    for d in detections:
        counts[d.marker_id] = counts.get(d.marker_id, 0) + 1
    for mid, n in sorted(counts.items()):
        if n > 1:
            notes.append(f"marker id {mid} detected {n} times; every detection kept")
    world = [d for d in detections if d.marker_id == config.world_id]
    if not world:
        seen = ", ".join(str(i) for i in sorted(counts)) or "none"
        raise ReferenceFileError(
            f"no world marker (id {config.world_id}) detected (markers seen: {seen}); "
            "the frame has no world frame and cannot be a reference",
            source=source,
        )
    T_camera_world = pose_marker(world[0].corners, camera, config.side_of(config.world_id)).T_camera_tag  # noqa: N806
    T_world_camera = _inverse(T_camera_world)  # noqa: N806
    robot: RobotReference | None = None
    objects: list[ReferenceObject] = []
    for d in detections:
        if d.marker_id == config.world_id:
            continue
        is_base = config.base_id is not None and d.marker_id == config.base_id
        name = config.name_of(d.marker_id)
        if name is None and not is_base:
            notes.append(f"marker id {d.marker_id} is not in the marker map ({config.source}); ignored")
            continue
        pose = pose_marker(d.corners, camera, config.side_of(d.marker_id))
        T_world_tag = _compose(T_world_camera, pose.T_camera_tag)  # noqa: N806
        if is_base and robot is None:
            robot = RobotReference(
                marker_id=d.marker_id,
                frame_name=config.base_name,
                T_camera_robot=pose.T_camera_tag,
                T_world_robot=T_world_tag,
            )
        if name is None:
            continue
        x, y, bw, bh = tag_box(d.corners)
        objects.append(
            ReferenceObject(
                name=name,
                marker_id=d.marker_id,
                ref_px=(x + bw / 2.0, y + bh / 2.0),
                depth_mm=abs(pose.T_camera_tag.translation_m[2]) * 1000.0,
                center_px=pose.center_px,
                bbox_from_tag_px=(x, y, bw, bh),
                tag_corners_px=tuple((float(u), float(v)) for u, v in d.corners),  # type: ignore[arg-type]
                T_camera_object=pose.T_camera_tag,
                T_world_object=T_world_tag,
                reprojection_px=pose.reprojection_px,
            )
        )
    for note in notes:
        log.info("%s: %s", source, note)
    return FrameReference(
        frame_id=frame_id,
        kind="aruco",
        image=image_name,
        image_size=ImageSize(width=w, height=h),
        camera=camera,
        world_marker_id=config.world_id,
        T_camera_world=T_camera_world,
        robot=robot,
        objects=tuple(objects),
        notes=tuple(notes),
    )


def extract_reference_file(
    path: str | Path, camera: CameraIntrinsics, config: MarkerConfig, frame_id: int, detector: MarkerDetector | None = None
) -> FrameReference:
    from plantorv.io.images import read_rgb

    image = read_rgb(path)
    return extract_reference(image, camera, config, frame_id, image_name=str(path), detector=detector)
