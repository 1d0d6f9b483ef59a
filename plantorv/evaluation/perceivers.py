"""Build the perception pipeline of one run configuration (the only module here that imports perception).

The returned factory is called lazily by the runner, so a run served entirely from its cache never
imports a backend, opens a model or touches an endpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from plantorv.evaluation.runconfig import RunConfig
from plantorv.evaluation.runs import Perceiver
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import Scene

_PATH_OPTIONS = ("model_dir", "cache_dir")
_FLOAT_OPTIONS = ("timeout_s",)
_INT_OPTIONS = ("max_retries", "concurrency")


def backend_options(options: dict[str, str]) -> Any:
    """``BackendOptions`` from the run's recorded string options (unknown keys go to ``extra``)."""
    from plantorv.perception.base import BackendOptions

    known: dict[str, Any] = {}
    extra: dict[str, str] = {}
    for k, v in options.items():
        if k in _PATH_OPTIONS:
            known[k] = Path(v)
        elif k in _FLOAT_OPTIONS:
            known[k] = float(v)
        elif k in _INT_OPTIONS:
            known[k] = int(v)
        elif k in ("endpoint", "model", "api_key_env"):
            known[k] = v
        else:
            extra[k] = v
    return BackendOptions(**known, extra=extra)


def pipeline_perceiver(config: RunConfig, rig: RGBDRig) -> Callable[[], Perceiver]:
    """The real pipeline (:func:`plantorv.perception.pipeline.perceive`) with this run's backends."""

    def build() -> Perceiver:
        from plantorv.perception import pipeline

        options = backend_options(config.options)
        if config.baseline:
            # vlm-only replaces segmentation and grounding; the pipeline still reads the sensor depth
            # for its frame context, and its segmenter argument is not used.
            segmenter, depth_source, method = "geometric", "sensor", "mask-median"
        else:
            segmenter, depth_source, method = config.segmenter, config.depth_source, config.depth_method

        def perceive(frame: RGBDFrame) -> Scene:
            scene: Scene = pipeline.perceive(
                frame,
                segmenter=segmenter,
                annotator=config.annotator,
                depth_source=depth_source,
                depth_method=method,
                labels=config.labels,
                options=options,
                source=f"{config.dataset}:{frame.name}",
            )
            return scene

        return perceive

    return build
