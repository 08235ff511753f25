"""The models a deployment serves: read from ``UNIGRASP_MODELS_DIR`` (manifest.json + ONNX files).

Until the network ships, a deployment has no manifest and serves the analytic baseline only; asking
for ``method=pssn`` then answers 409. The rankers the service can use are listed in ``methods``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unigrasp.errors import MethodUnavailableError
from unigrasp.inference.hands import HandEmbedder
from unigrasp.inference.predictor import BaselineRanker, Ranker


@dataclass
class Models:
    """The manifest (or None), the rankers by method name, and the gripper encoder (or None)."""

    manifest: dict[str, Any] | None
    rankers: dict[str, Ranker]
    embedder: HandEmbedder | None = None
    problems: list[str] = field(default_factory=list)
    loaded: list[str] = field(default_factory=list)  # names of the model files loaded (none until the network ships)

    @property
    def default_method(self) -> str:
        return "pssn" if "pssn" in self.rankers else "baseline"

    def ranker(self, method: str | None) -> Ranker:
        method = method or self.default_method
        if method not in self.rankers:
            raise MethodUnavailableError(
                f"method {method!r} is not available in this deployment: it has no PSSN model "
                f"(no manifest.json in UNIGRASP_MODELS_DIR); use method 'baseline' or omit it. "
                f"Available: {', '.join(sorted(self.rankers))}")
        return self.rankers[method]

    def describe(self) -> dict[str, Any]:
        """The /v1/models body."""
        return {"manifest": self.manifest, "methods": sorted(self.rankers), "default_method": self.default_method,
                "baseline": {"name": BaselineRanker().name, "version": BaselineRanker().version}}


def load_models(models_dir: Path | None) -> Models:
    """The deployment's models; a missing folder or manifest means the baseline only."""
    rankers: dict[str, Ranker] = {"baseline": BaselineRanker()}
    if models_dir is None:
        return Models(None, rankers)
    manifest_path = Path(models_dir) / "manifest.json"
    if not manifest_path.is_file():
        return Models(None, rankers, problems=[f"no manifest.json in {models_dir}"])
    manifest = json.loads(manifest_path.read_text())
    # The network's rankers and the gripper encoder plug in here once they are exported (unigrasp.inference).
    return Models(manifest, rankers, problems=["the manifest lists models this version cannot load yet"])
