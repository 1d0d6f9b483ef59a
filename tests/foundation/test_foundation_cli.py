"""CLI skeleton: version, schema, backends, error handling (one line, exit 2, no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable

from plantorv import __version__, registry
from plantorv.registry import BackendSpec
from tests.conftest import CliResult, assert_one_line_error


def test_version(cli: Callable[..., CliResult]) -> None:
    r = cli("--version")
    assert r.code == 0 and r.out.strip() == f"plantorv {__version__}"


def test_schema_is_valid_json_schema(cli: Callable[..., CliResult]) -> None:
    r = cli("schema")
    assert r.code == 0
    schema = json.loads(r.out)
    assert schema["type"] == "object" and "objects" in schema["properties"]
    obj = schema["$defs"]["SceneObject"]["properties"]
    for key in ("id", "tag", "bbox", "centroid_px", "depth_mm", "depth_method", "position_base_m", "mask"):
        assert key in obj
    try:
        import jsonschema  # type: ignore[import-untyped]
    except ImportError:
        return
    jsonschema.Draft202012Validator.check_schema(schema)


def test_backends_lists_and_explains_unavailable(cli: Callable[..., CliResult]) -> None:
    registry.register(BackendSpec("robot", "test-broken", "plantorv.no_such_module", "X", "a broken backend"))
    try:
        r = cli("backends")
    finally:
        registry._EXTRA.pop(("robot", "test-broken"))
    assert r.code == 0
    assert "test-broken" in r.out and "unavailable" in r.out and "no_such_module" in r.out


def test_unknown_kind_is_one_line_error(cli: Callable[..., CliResult]) -> None:
    assert_one_line_error(cli("backends", "--kind", "teleporter"), "unknown backend kind", "teleporter")


def test_unknown_command_is_usage_error(cli: Callable[..., CliResult]) -> None:
    r = cli("frobnicate")
    assert r.code == 2 and "Traceback" not in r.err


def test_console_script_runs_in_a_fresh_process() -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import sys; from plantorv.cli.app import main; sys.argv=['plantorv','--version']; main()"],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 0 and __version__ in out.stdout


def test_registry_unknown_names_list_choices() -> None:
    import pytest

    from plantorv.errors import UnknownBackendError

    registry.register(BackendSpec("segmenter", "zz-test", "plantorv.model", "Scene", "test"))
    try:
        with pytest.raises(UnknownBackendError, match="choose one of: .*zz-test"):
            registry.get_spec("segmenter", "nope")
        assert registry.load("segmenter", "zz-test").__name__ == "Scene"
    finally:
        registry._EXTRA.pop(("segmenter", "zz-test"))
