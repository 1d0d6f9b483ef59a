"""The run configuration (TOML): backend choices, endpoints, rig, robot, speeds, workspace.

Precedence: built-in defaults < config file (``--config FILE`` or ``$PLANTORV_CONFIG``) < command-line flags.
API keys are never read from the file: only the *name* of the environment variable that holds one
(``api_key_env``), so a config file can be shared and logged safely.

Example::

    [perception]
    segmenter = "geometric"
    annotator = "openai"
    endpoint = "http://127.0.0.1:8000/v1"
    model = "qwen3-vl"
    api_key_env = "OPENAI_API_KEY"

    [perception.options]      # backend-specific settings, passed through as BackendOptions.extra
    crop = "masked"

    [planning]
    planner = "auto"
    timeout_s = 30

    [robot]
    backend = "sim"            # sim | mock | ur3://192.168.1.10
    speed = 0.1                # m/s
    acceleration = 0.3         # m/s^2

    [robot.workspace]          # base frame, metres
    min = [-0.55, -0.55, 0.0]
    max = [0.55, 0.55, 0.60]

    [run]
    max_replans = 2
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from plantorv.errors import ConfigError
from plantorv.io.validation import from_validation


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PerceptionConfig(_Section):
    segmenter: str = "geometric"
    annotator: str = "heuristic"
    depth_source: str = "sensor"
    depth_method: Literal["mask-median", "bbox-center"] = "mask-median"
    labels: str | None = None  # path to a label file
    endpoint: str | None = None
    model: str | None = None
    api_key_env: str | None = None
    model_dir: str | None = None
    timeout_s: float = Field(default=60.0, gt=0)
    cache_dir: str | None = None
    min_depth_confidence: float = Field(default=0.5, ge=0, le=1)
    options: dict[str, str] = Field(default_factory=dict)  # backend-specific keys (BackendOptions.extra)


class KnowledgeConfig(_Section):
    parser: str = "grammar"
    endpoint: str | None = None
    model: str | None = None
    api_key_env: str | None = None


class PlanningConfig(_Section):
    planner: str = "auto"
    timeout_s: float = Field(default=60.0, gt=0)
    domain: str | None = None
    arms: int = Field(default=1, ge=1, le=4)


class Workspace(_Section):
    min: tuple[float, float, float] = (-0.55, -0.55, 0.0)
    max: tuple[float, float, float] = (0.55, 0.55, 0.60)


class RobotConfig(_Section):
    backend: str = "sim"
    speed: float = Field(default=0.1, gt=0, le=1.0)  # clamped to the safety limit (0.25 m/s)
    acceleration: float = Field(default=0.5, gt=0, le=3.0)
    connect_timeout_s: float = Field(default=5.0, gt=0, le=60)
    workspace: Workspace = Workspace()


class RunConfig(_Section):
    max_replans: int = Field(default=2, ge=0, le=20)
    out_dir: str | None = None


class Config(_Section):
    rig: str | None = None
    perception: PerceptionConfig = PerceptionConfig()
    knowledge: KnowledgeConfig = KnowledgeConfig()
    planning: PlanningConfig = PlanningConfig()
    robot: RobotConfig = RobotConfig()
    run: RunConfig = RunConfig()

    @field_validator("rig")
    @classmethod
    def _rig(cls, v: str | None) -> str | None:
        return v or None

    def redacted(self) -> dict[str, Any]:
        """The config as plain data for run records (holds no secrets by construction)."""
        return self.model_dump(mode="json")


def load_config(path: str | Path | None = None) -> Config:
    """Read a TOML config; ``None`` uses ``$PLANTORV_CONFIG`` when set, else the defaults."""
    if path is None:
        env = os.environ.get("PLANTORV_CONFIG")
        if not env:
            return Config()
        path = env
    p = Path(path)
    if not p.is_file():
        raise ConfigError("config file not found", source=p)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file: {exc}", source=p) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", source=p) from exc
    for section in ("perception", "knowledge", "robot"):
        if isinstance(data.get(section), dict) and any(k in data[section] for k in ("api_key", "key", "token")):
            raise ConfigError(
                "API keys do not belong in config files; set api_key_env to the name of an environment variable",
                source=p, field=section,
            )
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise from_validation(exc, p, ConfigError) from exc
