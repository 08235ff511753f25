"""The models a deployment serves: read from ``UNIGRASP_MODELS_DIR`` (manifest.json + ONNX files).

Without a manifest a deployment serves the analytic baseline only; asking for ``method=pssn`` then
answers 409. With one, the gripper encoder embeds hands at registration and the PSSN networks (one per
finger count) serve ``method=pssn``, the default. A file that is missing or does not match its sha256
is not loaded and is listed in ``problems`` (so /readyz says why it is not ready). The rankers the
service can use are listed in ``methods``; ``loaded`` names the model files loaded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unigrasp.errors import MethodUnavailableError
from unigrasp.inference.hands import HandEmbedder
from unigrasp.inference.predictor import BaselineRanker, Ranker

PSSN = "pssn"


@dataclass
class Models:
    """The manifest (or None), the rankers by method name, and the gripper encoder (or None)."""

    manifest: dict[str, Any] | None
    rankers: dict[str, Ranker]
    embedder: HandEmbedder | None = None
    problems: list[str] = field(default_factory=list)
    loaded: list[str] = field(default_factory=list)  # names of the model files loaded

    @property
    def default_method(self) -> str:
        return "pssn" if "pssn" in self.rankers else "baseline"

    def ranker(self, method: str | None, n_fingers: int | None = None) -> Ranker:
        """The ranker of ``method`` (default: pssn when loaded). Given the hand's ``n_fingers``, the default
        falls back to the baseline for finger counts the PSSN models do not cover."""
        if method is None and n_fingers is not None and PSSN in self.rankers:
            covered = getattr(self.rankers[PSSN], "finger_counts", None)
            if covered is not None and n_fingers not in covered:
                method = "baseline"
        method = method or self.default_method
        if method not in self.rankers:
            raise MethodUnavailableError(
                f"method {method!r} is not available in this deployment: it has no PSSN model "
                f"(no manifest.json in UNIGRASP_MODELS_DIR); use method 'baseline' or omit it. "
                f"Available: {', '.join(sorted(self.rankers))}")
        return self.rankers[method]

    def describe(self) -> dict[str, Any]:
        """The /v1/models body."""
        out = {"manifest": self.manifest, "methods": sorted(self.rankers), "default_method": self.default_method,
               "baseline": {"name": BaselineRanker().name, "version": BaselineRanker().version}}
        if PSSN in self.rankers:
            r = self.rankers[PSSN]
            out[PSSN] = {"name": r.name, "version": r.version, "finger_counts": getattr(r, "finger_counts", None)}
        if self.embedder is not None:
            out["gripper_encoder"] = {"name": self.embedder.name, "version": self.embedder.version}
        return out


def load_models(models_dir: Path | None, threads: int | None = None, wide_threads: int | None = None,
                alone: Callable[[], bool] | None = None) -> Models:
    """The deployment's models, each ONNX Runtime session with ``threads`` intra-op threads (default: the CPUs
    of the process's affinity); a missing folder or manifest means the baseline only. With ``wide_threads``
    and ``alone``, each graph is opened a second time with that many, for a request that runs alone
    (:class:`unigrasp.inference.sessions.SessionPair`)."""
    rankers: dict[str, Ranker] = {"baseline": BaselineRanker()}
    if models_dir is None:
        return Models(None, rankers)
    manifest_path = Path(models_dir) / "manifest.json"
    if not manifest_path.is_file():
        return Models(None, rankers, problems=[f"no manifest.json in {models_dir}"])
    from unigrasp.inference.pssn import OnnxHandEmbedder, PSSNNetwork, PSSNRanker
    from unigrasp.inference.sessions import read_manifest

    try:
        manifest, files, problems = read_manifest(Path(models_dir))
    except (OSError, ValueError) as e:  # unreadable or not JSON
        return Models(None, rankers, problems=[f"{manifest_path}: {e}"])
    embedder: HandEmbedder | None = None
    networks: dict[int, PSSNNetwork] = {}
    loaded: list[str] = []
    for f in files:
        try:
            if f.role == "gripper_encoder" and embedder is None:
                embedder = OnnxHandEmbedder.load(f, threads, wide_threads, alone)
            elif f.role == "pssn":
                net = PSSNNetwork.load(f, threads, wide_threads, alone)
                if net.n_fingers in networks:
                    problems.append(f"{f.name}: a second PSSN model for {net.n_fingers} fingers (ignored)")
                    continue
                networks[net.n_fingers] = net
            elif f.role == "weights":  # weights that graphs share (model_export.shared): checked, not opened
                continue
            else:
                problems.append(f"{f.name}: unknown or repeated role {f.role!r} (ignored)")
                continue
        except Exception as e:  # onnxruntime raises its own types on a damaged graph
            problems.append(f"{f.name}: cannot load {f.path.name}: {type(e).__name__}: {e}")
            continue
        loaded.append(f.path.name)
    if networks and embedder is None:
        problems.append("PSSN models without a gripper encoder: hands cannot be embedded, pssn not served")
    elif networks:
        rankers[PSSN] = PSSNRanker(networks, embedder)
    return Models(manifest, rankers, embedder, problems, loaded)
