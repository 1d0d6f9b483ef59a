"""One backend lifecycle (issue #16): the embedded defaults build on plantorv.backend.Backend, so
construct ≠ connect, setup()/close() are idempotent and `with` works, without no-op copies of their own."""

from __future__ import annotations

import pytest

from plantorv import registry
from plantorv.backend import Backend


@pytest.mark.parametrize("kind", ["segmenter", "annotator", "depth", "goal-parser"])
def test_the_embedded_default_of_each_kind_has_the_one_lifecycle(kind: str) -> None:
    cls = registry.load(kind, registry.default_name(kind))
    assert issubclass(cls, Backend)
    assert "setup" not in vars(cls) and "close" not in vars(cls)  # the base's, not a copied no-op
    assert cls.check_available() is None
    with cls() as backend:
        backend.setup()  # idempotent
    backend.close()
