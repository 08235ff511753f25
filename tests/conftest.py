"""Fixtures shared across test folders."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def untrained_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A models folder exported from random weights (2 and 3 fingers, K = 64): about 100 s on one core, so
    one export serves the export tests and the service's pssn tests. Read it only: tests that change files
    work on a copy."""
    pytest.importorskip("torch", reason="exporting the test models needs the train extra")
    pytest.importorskip("onnxscript")
    from model_export.bundle import export_models

    out = tmp_path_factory.mktemp("models")
    export_models(out, untrained=[2, 3], ks=[64])
    return out
