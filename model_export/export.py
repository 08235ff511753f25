"""torch -> ONNX: the gripper encoder and, per finger count, object encoder + PSSN, with dynamic batch and L.

Opset 18 through the torch.export-based exporter, without its onnxscript graph optimiser: measured here it
doubled the export time (89 s against 41 s for a 3-finger PSSN) for no ONNX Runtime latency change
(ORT optimises the graph itself when it loads it). Example inputs use a batch of 2 and C = 3 clouds: a size
of 1 would be specialised into the graph and lose the dynamic axis.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path
from typing import Any

import torch

from model_export.graphs import PSSNGraph
from training.models.autoencoder import GripperEncoder, HandFeatureModel
from training.models.config import HAND_FEATURE_DIM
from training.models.pssn import PSSN
from unigrasp.inference.network_io import ENCODER_INPUT, ENCODER_OUTPUT, OUTPUTS, input_names, sample_centres

OPSET = 18


def _export(module: torch.nn.Module, args: tuple[torch.Tensor, ...], path: Path, inputs: list[str],
            outputs: list[str], dynamic: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    logging.getLogger("torch.onnx").setLevel(logging.ERROR)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(module.eval(), args, str(path), input_names=inputs, output_names=outputs,
                          dynamic_shapes=dynamic, opset_version=OPSET, dynamo=True, external_data=False,
                          optimize=False, verbose=False)
    return path


def export_gripper_encoder(encoder: GripperEncoder, path: Path, n_points: int = 2048) -> Path:
    """clouds (C, L, 3) float32 -> feature (768,): the encoder and the mean/max/min pooling in one graph."""
    C, L = torch.export.Dim("configurations", min=2), torch.export.Dim("points", min=16)
    x = torch.randn(3, n_points, 3) * 0.05
    return _export(HandFeatureModel(encoder), (x,), path, [ENCODER_INPUT], [ENCODER_OUTPUT],
                   {"clouds": {0: C, 1: L}})


def example_inputs(model: PSSN, points: torch.Tensor, batch: int = 2) -> tuple[torch.Tensor, ...]:
    """(points, hand, [normals], centres...) for one cloud (L, 3) repeated ``batch`` times, with a seeded
    hand feature (and seeded unit normals for a network that takes normals)."""
    g = torch.Generator().manual_seed(0)
    hand = torch.randn(batch, HAND_FEATURE_DIM, generator=g)
    centres = [torch.from_numpy(c).unsqueeze(0).repeat(batch, 1)
               for c in sample_centres(points.numpy(), model.cfg.encoder.npoints)]
    normals = torch.nn.functional.normalize(torch.randn(batch, *points.shape, generator=g), dim=-1)
    extra = [normals] if model.cfg.normals_input else []
    return (points.unsqueeze(0).repeat(batch, 1, 1), hand, *extra, *centres)


def export_pssn(model: PSSN, path: Path, points: torch.Tensor) -> Path:
    """Object encoder + PSSN of ``model`` to ``path``; points : (L, 3) an example cloud with L >= K1."""
    levels = len(model.cfg.encoder.npoints)
    names = input_names(levels, model.cfg.normals_input)
    B = torch.export.Dim("batch", min=2)  # min 2: sizes 0 and 1 are special to torch.export
    L = torch.export.Dim("points", min=max(model.cfg.ks[0], model.cfg.encoder.nsample))
    # positional form: (points, hand, rest), the varargs rest ([normals], centres) as one tuple
    rest = ([{0: B, 1: L}] if model.cfg.normals_input else []) + [{0: B} for _ in range(levels)]
    dynamic = ({0: B, 1: L}, {0: B}, tuple(rest))
    return _export(PSSNGraph(model), example_inputs(model, points), path, names, list(OUTPUTS), dynamic)
