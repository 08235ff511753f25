"""Write a models folder: the gripper encoder, one object encoder + PSSN per finger count, manifest.json.

Every file is checked against PyTorch with ONNX Runtime before the manifest names it (a failed parity
raises :class:`ParityError` and writes no manifest).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from model_export.export import (
    OPSET,
    WEIGHT_DTYPES,
    export_gripper_encoder,
    export_pssn,
    round_to_half,
    store_half,
)
from model_export.graphs import model_args
from model_export.manifest import model_entry, write_manifest
from model_export.parity import encoder_parity, fixture_clouds, pssn_parity, session
from model_export.shared import SHARED_FILE, SHARED_ROLE, share_weights
from training.loop import load_checkpoint
from training.models.autoencoder import GripperAutoencoder
from training.models.config import AutoencoderConfig, PSSNConfig
from training.models.pssn import PSSN
from unigrasp.inference.network_io import ENCODER_INPUT, ENCODER_OUTPUT, OUTPUTS, input_names

ENCODER_FILE = "gripper_encoder.onnx"


class ParityError(RuntimeError):
    """ONNX Runtime and PyTorch disagree on an exported model."""


def pssn_file(n: int) -> str:
    return f"pssn_{n}f.onnx"


#: Procedural grippers whose features an untrained PSSN is calibrated on (the first is the parity fixture).
CALIBRATION_GRIPPERS = 8


def _fixture_hand_clouds(count: int = CALIBRATION_GRIPPERS) -> list[np.ndarray]:
    """Surface clouds (C, L, 3) of procedural grippers 0 .. count - 1 at their configurations."""
    from unigrasp.hands.model.loader import load_hand
    from unigrasp.hands.sources.procedural import generate_grippers

    out = []
    for name, urdf in generate_grippers(count):
        hand = load_hand(urdf.encode(), filename=f"{name}.urdf")
        out.append(hand.surface_clouds(hand.configurations()).astype(np.float32))
    return out


def _lstsq_last_layer(head: torch.nn.Sequential, H: torch.Tensor, Y: torch.Tensor) -> torch.Tensor:
    """Set the last Linear of ``head`` to the least-squares map from hidden features H (n, h) to Y (n, d);
    returns the fitted outputs (n, d)."""
    A = torch.cat([H, torch.ones(len(H), 1)], dim=1)
    W = torch.linalg.lstsq(A, Y, driver="gelsd").solution  # (h + 1, d)
    last = head[-1]
    assert isinstance(last, torch.nn.Linear)
    last.weight.copy_(W[:-1].T)
    last.bias.copy_(W[-1])
    return A @ W


@torch.no_grad()
def calibrate_untrained(net: PSSN, clouds: dict[str, tuple[np.ndarray, np.ndarray]],
                        hands: list[np.ndarray]) -> float:
    """Give a random-weight PSSN heads that make its later stages do something (plumbing and parity tests):
    the last layer of the normal head fitted by least squares to the fixtures' true normals, and of the point
    head to a score that prefers a band around each object's mid-height (where opposing and coplanar
    contacts are), over every cloud x hand feature given (hands : (768,) each). The encoder stays random.
    Without it every pair fails the opposing-normals mask and a parity check compares nothing but ties.
    Returns the mean cosine of the fitted normals."""
    from unigrasp.inference.network_io import network_inputs

    H1, H2, Yn, Yp = [], [], [], []
    for (pts, nrm), hand in ((c, h) for c in clouds.values() for h in hands):
        points, centres, hand_t, normals_t = model_args(
            network_inputs(pts, hand, net.cfg.encoder.npoints, nrm if net.cfg.normals_input else None))
        F0 = net.encoder(points, centres, hand_t, normals_t)[0]
        H1.append(net.normal_head[:-1](F0))
        H2.append(net.point_head[:-1](F0))
        z = torch.from_numpy(pts[:, 2])
        Yn.append(torch.from_numpy(nrm))
        Yp.append((-(z - z.mean()).abs() / (z.max() - z.min() + 1e-9)).unsqueeze(1))
    pred = _lstsq_last_layer(net.normal_head, torch.cat(H1), torch.cat(Yn))
    _lstsq_last_layer(net.point_head, torch.cat(H2), torch.cat(Yp))
    return float((torch.nn.functional.normalize(pred, dim=1) * torch.cat(Yn)).sum(1).mean())


def _run_metrics(checkpoint: Path) -> dict[str, Any] | None:
    m = Path(checkpoint).with_name("metrics.json")
    return json.loads(m.read_text()) if m.is_file() else None


def export_models(out: Path, *, autoencoder: Path | None = None, pssn: list[Path] | None = None,
                  untrained: list[int] | None = None, ks: list[int] | None = None,
                  dataset_card: Path | None = None, seed: int = 0, accuracy: Path | None = None,
                  commands: list[str] | None = None, weights: str = "float32") -> Path:
    """Export into ``out`` and return the manifest's path.

    autoencoder : its checkpoint (None: random weights, seeded, marked untrained); pssn : PSSN checkpoints
    (one per finger count); untrained : finger counts exported with random weights (tests, plumbing);
    ks : the K per stage to export with (one value = every stage; default: each checkpoint's own);
    accuracy : a results/accuracy.json of these checkpoints (benchmarks/accuracy.py), recorded as the
    measured accuracy; commands : the commands that produced the checkpoints, recorded as given;
    weights : how the PSSN files store their weights, "float32" or "float16" (the weights rounded to float16
    first, and the parity test run against the rounded network: :func:`model_export.export.store_half`).
    """
    _check_weights(weights)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    models: list[dict[str, Any]] = []
    metrics: dict[str, Any] = {"parity": {}, "ort_latency_ms": {}, "threads": 2, "cpus": len(os.sched_getaffinity(0)),
                               "autoencoder": None, "accuracy": None}
    # gripper encoder
    if autoencoder is not None:
        ck = load_checkpoint(autoencoder, "autoencoder")
        ae = GripperAutoencoder(AutoencoderConfig(**ck.config["model"]))
        ae.load_state_dict(ck.model)
        training, trained = ck.config, True
        metrics["autoencoder"] = _run_metrics(autoencoder)
    else:
        ae, training, trained = GripperAutoencoder(AutoencoderConfig()), None, False
    enc = ae.encoder.eval()
    path = export_gripper_encoder(enc, out / ENCODER_FILE)
    hand_clouds = _fixture_hand_clouds()
    par = encoder_parity(enc, path, hand_clouds[0])
    if not par["ok"]:
        raise ParityError(f"{path.name}: ONNX Runtime differs from PyTorch by {par['max_error']:.3g}")
    metrics["parity"]["gripper_encoder"] = par
    models.append(model_entry(path, "unigrasp-gripper-encoder", "gripper_encoder", trained=trained,
                              inputs={ENCODER_INPUT: ["C", "L", 3]}, outputs={ENCODER_OUTPUT: [768]},
                              config={"autoencoder": ae.cfg.__dict__}, training=training))
    enc_session = session(path)
    hands = [enc_session.run(None, {ENCODER_INPUT: c})[0] for c in hand_clouds]
    hand = hands[0]
    # one PSSN per finger count
    nets = _load_pssn(pssn or [], ks)
    clouds = fixture_clouds()
    for n in untrained or []:
        if n in nets:
            raise ValueError(f"{n} fingers given both as a checkpoint and untrained")
        net = PSSN(PSSNConfig(n_fingers=n, ks=ks or [256], normals_input=True, set_geometry=True,
                          masks="recall")).eval()  # as the shipped
        metrics.setdefault("untrained_normal_cosine", {})[f"pssn_{n}f"] = calibrate_untrained(net, clouds, hands)
        nets[n] = (net, None, None, None)
    for _, (net, training, run, _card_of_entry) in sorted(nets.items()):
        models.append(_export_pssn_entry(out, net, training, run, clouds, hand, metrics, weights=weights))
    card = _card(dataset_card)
    if accuracy is not None:
        metrics["accuracy"] = json.loads(Path(accuracy).read_text())
    return write_manifest(out, shared_entries(out, models), opset=OPSET, dataset_card=card, metrics=metrics,
                          commands=commands)


#: network, training config, run metrics, the dataset card of the entry a recovered checkpoint came from
Loaded = tuple[PSSN, dict[str, Any] | None, dict[str, Any] | None, Any]


def _load_pssn(checkpoints: list[Path], ks: list[int] | None) -> dict[int, Loaded]:
    """PSSN checkpoints by finger count (at most one each), with ``ks`` in place of their own when given."""
    nets: dict[int, Loaded] = {}
    for ckpath in checkpoints:
        ck = load_checkpoint(ckpath, "pssn")
        cfg = PSSNConfig(**{**ck.config["model"], **({"ks": ks} if ks else {})})
        net = PSSN(cfg)
        net.load_state_dict(ck.model)
        if cfg.n_fingers in nets:
            raise ValueError(f"two PSSN checkpoints for {cfg.n_fingers} fingers")
        # a checkpoint recovered from a graph (model_export.recover) carries that entry's metrics and card
        run = _run_metrics(ckpath) or ck.config.get("recovered_metrics")
        training = {k: v for k, v in ck.config.items() if k != "recovered_dataset_card"}
        nets[cfg.n_fingers] = (net, training, run, ck.config.get("recovered_dataset_card"))
    return nets


def _export_pssn_entry(out: Path, net: PSSN, training: dict[str, Any] | None, run: dict[str, Any] | None,
                       clouds: dict[str, tuple[np.ndarray, np.ndarray]], hand: np.ndarray,
                       metrics: dict[str, Any], weights: str = "float32", **facts: Any) -> dict[str, Any]:
    """Export one PSSN, check it against PyTorch (ParityError if it differs), record its parity and latency
    in ``metrics`` and return its manifest entry (with ``facts`` added). ``weights`` "float16": the network's
    weights are rounded to float16 (in place) and stored so; the parity test checks the graph against the
    rounded network, the one it computes."""
    n = net.cfg.n_fingers
    net.eval()
    if weights == "float16":
        round_to_half(net)
    path = export_pssn(net, out / pssn_file(n), torch.from_numpy(clouds["box"][0]))
    if weights == "float16":
        store_half(path)
    par = pssn_parity(net, path, clouds, hand)
    if not par["ok"]:
        raise ParityError(f"{path.name}: max score error {par['max_score_error']:.3g}, normal error "
                          f"{par['max_normal_error']:.3g}, "
                          f"top-10 sets equal up to ties: {par['top10_equal_up_to_ties']}")
    metrics["parity"][f"pssn_{n}f"] = par
    metrics["ort_latency_ms"][f"pssn_{n}f"] = float(np.median(par["ort_ms"]))
    levels = len(net.cfg.encoder.npoints)
    return model_entry(
        path, f"unigrasp-pssn-{n}f", "pssn", trained=training is not None, n_fingers=n, ks=net.cfg.ks,
        npoints=net.cfg.encoder.npoints, inputs=input_names(levels, net.cfg.normals_input), outputs=list(OUTPUTS),
        parameters=sum(p.numel() for p in net.parameters()), config=_plain(net.cfg), training=training,
        training_metrics=run, weights=weights, **facts)


def _check_weights(weights: str) -> None:
    if weights not in WEIGHT_DTYPES:
        raise ValueError(f"weights must be one of {', '.join(WEIGHT_DTYPES)}, got {weights!r}")


def fixture_hand_feature(folder: Path) -> np.ndarray:
    """The parity fixture's hand feature from the exported gripper encoder of ``folder``."""
    return session(Path(folder) / ENCODER_FILE).run(None, {ENCODER_INPUT: _fixture_hand_clouds()[0]})[0]


def _card(dataset_card: Path | None) -> Any:
    if not dataset_card:
        return None
    if str(dataset_card).endswith(".json"):
        return json.loads(Path(dataset_card).read_text())
    return {"path": str(dataset_card), "text": Path(dataset_card).read_text()}


def add_models(out: Path, pssn: list[Path], *, ks: list[int] | None = None, dataset_card: Path | None = None,
               accuracy: Path | None = None, commands: list[str] | None = None, weights: str = "float32") -> Path:
    """Add PSSN models to an exported folder whose gripper encoder stays: a new finger count trained on that
    encoder's features (``unigrasp train pssn --set autoencoder=<out>/gripper_encoder.onnx``), or a
    retrained one in place of the folder's. The folder must pass its own manifest check first; the other
    models and the folder's dataset card are kept, the added models carry their own ``dataset_card``,
    ``commands`` are appended and ``accuracy`` (when given) replaces the recorded one; ``weights`` as for
    :func:`export_models`."""
    from unigrasp.inference.sessions import read_manifest

    _check_weights(weights)
    out = Path(out)
    manifest, _, problems = read_manifest(out)
    if problems:
        raise ValueError(f"{out}: fix the folder before adding to it: {'; '.join(problems)}")
    if not any(m["role"] == "gripper_encoder" for m in manifest["models"]):
        raise ValueError(f"{out}: no gripper encoder to add PSSN models to")
    metrics = manifest["metrics"]
    hand = fixture_hand_feature(out)
    clouds = fixture_clouds()
    nets = _load_pssn(pssn, ks)
    card = _card(dataset_card)
    added = [_export_pssn_entry(out, net, training, run, clouds, hand, metrics, weights=weights,
                                dataset_card=card if card is not None else own)
             for _, (net, training, run, own) in sorted(nets.items())]
    kept = [m for m in manifest["models"] if m["role"] != SHARED_ROLE
            and not (m["role"] == "pssn" and m.get("n_fingers") in nets)]
    if accuracy is not None:
        metrics["accuracy"] = json.loads(Path(accuracy).read_text())
    models = sorted(kept + added, key=lambda m: (m["role"] != "gripper_encoder", m.get("n_fingers", 0)))
    return write_manifest(out, shared_entries(out, models), opset=OPSET, dataset_card=manifest["dataset_card"],
                          metrics=metrics, commands=list(manifest.get("commands", [])) + list(commands or []))


def shared_entries(out: Path, models: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``models`` (manifest entries of ``out``) after the PSSN graphs' common weights are stored once
    (:func:`model_export.shared.share_weights`): each graph's entry with its new sha256, size, version and
    ``external_data``, and an entry for the shared file when there is one (role ``weights``)."""
    pssn = [m for m in models if m["role"] == "pssn"]
    uses = share_weights(out, [m["file"] for m in pssn])
    result = []
    for m in models:
        if m["role"] == SHARED_ROLE:
            continue
        if m["role"] == "pssn":
            facts = {k: v for k, v in m.items()
                     if k not in ("name", "role", "file", "sha256", "bytes", "version", "external_data")}
            m = model_entry(out / m["file"], m["name"], "pssn", external_data=[out / d for d in uses[m["file"]]],
                            **facts)
        result.append(m)
    users = sorted(f for f, data in uses.items() if data)
    if users:
        result.append(model_entry(out / SHARED_FILE, "unigrasp-pssn-shared-weights", SHARED_ROLE, used_by=users))
    return result


def _plain(cfg: PSSNConfig) -> dict[str, Any]:
    import dataclasses

    return dataclasses.asdict(cfg)
