"""The TOML run configuration: defaults, sections, and refusals that name the file and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from plantorv.cli.config import Config, load_config
from plantorv.errors import ConfigError


def test_defaults_without_file(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PLANTORV_CONFIG", raising=False)
    cfg = load_config(None)
    assert cfg == Config()
    assert cfg.perception.segmenter == "geometric" and cfg.robot.backend == "sim"


def test_sections_are_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "plantorv.toml"
    p.write_text(
        'rig = "femto-mega"\n[perception]\nannotator = "openai"\napi_key_env = "MY_KEY"\n'
        '[planning]\nplanner = "lpg"\ntimeout_s = 5\n[robot]\nbackend = "mock"\n'
        "[robot.workspace]\nmin = [-0.3, -0.3, 0.0]\nmax = [0.3, 0.3, 0.3]\n[run]\nmax_replans = 4\n"
    )
    monkeypatch.setenv("PLANTORV_CONFIG", str(p))
    cfg = load_config(None)
    assert cfg.rig == "femto-mega" and cfg.perception.annotator == "openai"
    assert cfg.planning.timeout_s == 5 and cfg.robot.workspace.max == (0.3, 0.3, 0.3)
    assert cfg.run.max_replans == 4
    assert "MY_KEY" in str(cfg.redacted())


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[planning\n", "not valid TOML"),
        ("[robot]\nspeed = -1\n", "robot.speed"),
        ("[robot]\nteleport = true\n", "robot.teleport"),
        ('[perception]\napi_key = "sk-secret"\n', "API keys do not belong"),
    ],
)
def test_bad_config_files(tmp_path: Path, text: str, needle: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(p)
    assert "bad.toml" in str(info.value) and needle in str(info.value)
    assert "sk-secret" not in str(info.value)


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "none.toml")
