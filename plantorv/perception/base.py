"""Backend interfaces of the perception pipeline (segmenter, annotator, depth source).

The pipeline (:mod:`plantorv.perception.pipeline`) registers the depth into the colour image, builds a
:class:`FrameContext`, asks the segmenter for :class:`Segment` masks, runs the mask filters, asks the
annotator for one :class:`Annotation` per kept mask, then grounds every mask in metric depth.

Backends are chosen by name from :mod:`plantorv.registry` (kinds ``segmenter``, ``annotator``,
``depth``). Construct ≠ connect: ``__init__`` only stores options; ``setup()`` opens files, sessions or
HTTP clients, and ``close()`` releases them. Options reach a backend as keyword arguments taken from
:class:`BackendOptions`: the pipeline constructs every backend as ``cls(options=BackendOptions(...))``.

Optional hooks the pipeline looks for (class attributes / methods, duck-typed):

* ``default_filters`` on a segmenter: the :class:`plantorv.perception.filters.FilterConfig` its masks
  need (the paper's area band suits SAM masks; the geometric segmenter declares its own).
* ``replaces_segmentation = True`` on an annotator (``vlm-only``): the pipeline then skips segmenter,
  filters, annotator and grounding and calls ``perceive_frame(ctx) -> list[SceneObject]`` instead;
  ``ctx`` carries the registered depth and point cloud but no support plane.
* ``check_available()`` classmethod (see :mod:`plantorv.registry`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from plantorv.model.frame import RGBDFrame
from plantorv.model.scene import Plane
from plantorv.perception.surfaces import Surface
from plantorv.perception.table import TableModel


@dataclass(frozen=True, slots=True)
class BackendOptions:
    """Options any backend may read; each uses only those it needs."""

    model_dir: Path | None = None  # ONNX files (sam-onnx, onnx-mono)
    endpoint: str | None = None  # base URL of an HTTP service (VLM, concept segmentation server)
    model: str | None = None  # model name at that endpoint
    api_key_env: str | None = None  # name of the environment variable holding the API key
    timeout_s: float = 60.0
    max_retries: int = 4
    concurrency: int = 4
    cache_dir: Path | None = None
    extra: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class FrameContext:
    """A frame after registration, as every backend sees it.

    ``depth_m``: (H, W) float32 metres in the colour image, NaN where invalid.
    ``points_camera``: (H, W, 3) float32 colour-camera points in metres (NaN where invalid).
    ``support_plane``: the table plane in the colour-camera frame, when already estimated.
    ``table``: the table's noise and extent (:class:`plantorv.perception.table.TableModel`), when known:
    only points over it can be objects; ``over_table``: (H, W) the pixel's point lies over it.
    ``surface``: normals of the cloud (:class:`plantorv.perception.surfaces.Surface`), when computed.
    """

    frame: RGBDFrame
    depth_m: np.ndarray
    points_camera: np.ndarray
    labels: tuple[str, ...] | None = None
    support_plane: Plane | None = None
    table: TableModel | None = None
    over_table: np.ndarray | None = None
    surface: Surface | None = None

    @property
    def rgb(self) -> np.ndarray:
        return self.frame.rgb

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.depth_m.shape[0]), int(self.depth_m.shape[1]))


@dataclass(frozen=True, slots=True)
class Segment:
    """One object mask in the colour image, with what the segmenter knows about it."""

    mask: np.ndarray  # (H, W) bool
    score: float = 1.0
    label_hint: str | None = None  # e.g. the concept phrase that produced it
    kind_hint: str | None = None  # e.g. "tray" when the geometry says hollow and low


@dataclass(frozen=True, slots=True)
class Annotation:
    tag: str
    description: str = ""
    color: str | None = None
    shape: str | None = None
    size_class: str | None = None
    confidence: float = 1.0


@runtime_checkable
class Segmenter(Protocol):
    name: str

    def setup(self) -> None: ...

    def segment(self, ctx: FrameContext) -> list[Segment]: ...

    def close(self) -> None: ...


@runtime_checkable
class Annotator(Protocol):
    name: str

    def setup(self) -> None: ...

    def annotate(self, ctx: FrameContext, segments: list[Segment]) -> list[Annotation]: ...

    def close(self) -> None: ...


@runtime_checkable
class DepthSource(Protocol):
    """Gives metric depth in the colour image: (H, W) float32 metres, NaN invalid."""

    name: str

    def setup(self) -> None: ...

    def depth(self, frame: RGBDFrame) -> np.ndarray: ...

    def close(self) -> None: ...


UNKNOWN_TAG = "Unknown object"
