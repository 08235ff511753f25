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

import numpy as np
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


#: Weight storage in the ONNX files: float32, or float16 (half the bytes; computed in float32 all the same).
WEIGHT_DTYPES = ("float32", "float16")
HALF_MIN_SIZE = 1024  # initialisers smaller than this stay float32 (their bytes are not worth a node)


def round_to_half(module: torch.nn.Module) -> torch.nn.Module:
    """Round every parameter of ``module`` to the nearest float16 value, in place (kept as float32): the
    network that a float16-stored graph computes. Refuses weights float16 cannot hold."""
    with torch.no_grad():
        for name, p in module.named_parameters():
            if p.is_floating_point() and p.numel():
                if p.abs().max() > torch.finfo(torch.float16).max:
                    raise ValueError(f"{name} holds values beyond float16's range ({p.abs().max():.3g})")
                p.copy_(p.half().float())
    return module


def store_half(path: Path, min_size: int = HALF_MIN_SIZE) -> int:
    """Store the float32 initialisers of the ONNX file ``path`` that float16 holds exactly (every weight of a
    network passed through :func:`round_to_half` before export) as float16, each behind a Cast to float32:
    the graph computes what it computed, from half the bytes (ONNX Runtime folds the casts when it loads the
    file). Initialisers keep their names (``model.recover`` reads them as before). -> bytes saved."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    model = onnx.load(str(path))
    g = model.graph
    if any(a.type in (onnx.AttributeProto.GRAPH, onnx.AttributeProto.GRAPHS) for n in g.node for a in n.attribute):
        raise ValueError(f"{path.name}: a graph with subgraphs is not rewritten")
    uses: dict[str, str] = {}
    saved = 0
    for init in g.initializer:
        if init.data_type != TensorProto.FLOAT:
            continue
        a = numpy_helper.to_array(init)
        h = a.astype(np.float16)
        if a.size < min_size or not np.array_equal(h.astype(np.float32), a):
            continue
        init.CopyFrom(numpy_helper.from_array(h, init.name))
        uses[init.name] = f"{init.name}::float32"
        saved += a.nbytes - h.nbytes
    for node in g.node:
        for i, name in enumerate(node.input):
            if name in uses:
                node.input[i] = uses[name]
    casts = [helper.make_node("Cast", [name], [cast], to=TensorProto.FLOAT, name=f"{name}::cast")
             for name, cast in uses.items()]
    nodes = casts + list(g.node)
    del g.node[:]
    g.node.extend(nodes)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return saved
